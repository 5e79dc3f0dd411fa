"""Baseline observer-based controller (4.7)-(4.8) (also (5.6)/(5.9), (6.51)/(6.52) without
their adaptive terms), gain-scheduled or fixed.

.. math::

    \\dot w_z = z - z_{cmd},\\qquad
    \\dot x_m = A x_m + B u_{bl} + B_z z_{cmd} + L ([y_p; w_z] - C x_m),\\qquad
    u = u_{bl} = -K x_m

``L`` is the record's observer gain (``L_rho`` (4.28) of an rd1 record: the baseline SPR/LTR
controller of Section 4.2.2; ``L`` (5.15)/(6.55) of rd2/rd3 records).

Examples
--------
>>> import numpy as np
>>> from vfa.controller.runtime.gains import LawMatrices
>>> from vfa.controller.runtime.schedule import GainSchedule
>>> M = LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.array([[1.0], [0.0]]),
...                 C=np.eye(2), Bz=np.array([[0.0], [-1.0]]), K=np.array([[1.0, 1.0]]),
...                 L=np.eye(2), d=1)
>>> law = baseline_law(GainSchedule.fixed(M))
>>> law.n_xc, law.layout.slice("x_m")
(3, slice(1, 3, None))
>>> law.derivative(law.initial_state(), [0.0, 1.0], [0.0], 0.0).tolist()
[1.0, 0.0, 0.0]
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from vfa.model.layout import Layout

from .law import GAINS_INPUT, RHS_INPUTS, RHS_OUTPUTS, Law, LawSymbols, LinearPart
from .names import law_names
from .products import product
from .schedule import GainSchedule

__all__ = ["baseline_law", "clairvoyant_law", "observer_rhs_4_8", "observer_linear_part",
           "RUNTIME_GAINS"]

#: The design matrices the clairvoyant takes as run-time gains (every one its law reads).
RUNTIME_GAINS = ("A", "B", "Bz", "C", "K", "L")


def observer_rhs_4_8(M: dict, x_m, u_bl, z_cmd, e_y):
    """:math:`\\dot x_m = A x_m + B u_{bl} + B_z z_{cmd} + L e_y` (4.8)."""
    return (product(M["A"], x_m) + product(M["B"], u_bl) + product(M["Bz"], z_cmd)
            + product(M["L"], e_y))


def observer_linear_part(schedule: GainSchedule, M: dict, sym: LawSymbols):
    """(4.8) split for a fixed-gain law: ``(LinearPart("x_m", A_o), rest)`` with
    :math:`A_o = A - B K - L C` and the rest :math:`B_z z_{cmd} + L [y_p; w_z]` (since
    :math:`u_{bl} = -K x_m` and :math:`e_y = [y_p; w_z] - C x_m`); ``None`` for a scheduled
    law (its ``A_o`` is not constant). ``M``: the law's matrices (``schedule.at(sym.sched)``).

    Examples
    --------
    >>> import numpy as np
    >>> from vfa.controller.runtime.gains import LawMatrices
    >>> M = LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.eye(2)[:, :1],
    ...                 C=np.eye(2), Bz=np.array([[0.0], [-1.0]]), K=np.ones((1, 2)),
    ...                 L=np.eye(2), d=1)
    >>> sym = LawSymbols(Layout.of([("w_z", 1), ("x_m", 2)]), p=2, d=1)
    >>> S = GainSchedule.fixed(M)
    >>> part, rest = observer_linear_part(S, S.at(sym.sched), sym)
    >>> part.A.tolist()
    [[-3.0, -1.0], [1.0, -1.0]]
    """
    if schedule.scheduled:
        return None
    R = schedule.reference
    A_o = np.asarray(R.A) - np.asarray(R.B) @ np.asarray(R.K) - np.asarray(R.L) @ np.asarray(R.C)
    rest = product(M["Bz"], sym.zcmd) + product(M["L"], ca.vertcat(sym.y_p, sym.part("w_z")))
    return LinearPart("x_m", A_o), rest


def baseline_law(schedule: GainSchedule, config=None, names=None) -> Law:
    """The baseline controller of the schedule's design points (no options)."""
    return _observer_law("baseline", schedule, config, names)


def clairvoyant_law(schedule: GainSchedule, config=None, names=None) -> Law:
    """The baseline's law (4.7)-(4.8) under the kind ``clairvoyant``: the reference whose
    design (``vfa.sim.loop.clairvoyant``) knows the run's true plant; not adapted, no options.
    Its design matrices (:data:`RUNTIME_GAINS` at every schedule point) are run-time gains
    (``Law.rhs_of_gains``): one compiled closed loop serves every true plant of one
    structure, and ``rhs`` is that Function at this design's values.

    Examples
    --------
    >>> import numpy as np
    >>> from vfa.controller.runtime.gains import LawMatrices
    >>> M = LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.array([[1.0], [0.0]]),
    ...                 C=np.eye(2), Bz=np.array([[0.0], [-1.0]]), K=np.array([[1.0, 1.0]]),
    ...                 L=np.eye(2), d=1)
    >>> c, b = clairvoyant_law(GainSchedule.fixed(M)), baseline_law(GainSchedule.fixed(M))
    >>> c.gains.size, c.rhs_of_gains.name_in()[-1]
    (18, 'gains')
    >>> x = [0.1, 0.2, 0.3]
    >>> bool(np.all(c.derivative(x, [0.0, 1.0], [0.5], 0.0) == b.derivative(
    ...     x, [0.0, 1.0], [0.5], 0.0)))
    True
    """
    if config is not None:
        raise ValueError("the clairvoyant controller has no configuration")
    ref = schedule.reference
    sym = _symbols(ref)
    gains, M, values = schedule.at_gains(sym.sched, RUNTIME_GAINS)
    rates, u_bl = _observer_rates(M, sym)
    of_gains = ca.Function("clairvoyant_rhs_of_gains", [sym.xc, sym.y, sym.zcmd, sym.sched,
                                                        gains],
                           [sym.layout.join(rates), u_bl], [*RHS_INPUTS, GAINS_INPUT],
                           list(RHS_OUTPUTS))
    rhs = ca.Function("clairvoyant_rhs", [sym.xc, sym.y, sym.zcmd, sym.sched],
                      of_gains(sym.xc, sym.y, sym.zcmd, sym.sched, ca.DM(values)),
                      list(RHS_INPUTS), list(RHS_OUTPUTS))
    return Law(kind="clairvoyant", rhs=rhs, layout=sym.layout,
               xc0=sym.layout.pack({}, fill_zero=True), scheduled=schedule.scheduled,
               schedule_hash=schedule.content_hash(), gains=values, rhs_of_gains=of_gains,
               **_names(ref, names))


def _symbols(ref) -> LawSymbols:
    return LawSymbols(Layout.of([("w_z", ref.d), ("x_m", ref.n)]), ref.p, ref.d)


def _names(ref, names) -> dict:
    kw = law_names(ref, names)
    return {"y_names": tuple(kw["names"]), "z_names": tuple(kw["z_names"]),
            "u_names": tuple(kw["u_names"])}


def _observer_rates(M: dict, sym: LawSymbols) -> tuple[dict, ca.SX]:
    """The rates of ``w_z`` and ``x_m`` and ``u_bl`` of (4.7)-(4.8) with matrices ``M``."""
    x_m, w_z = sym.part("x_m"), sym.part("w_z")
    u_bl = -product(M["K"], x_m)                                               # (4.7)
    e_y = ca.vertcat(sym.y_p, w_z) - product(M["C"], x_m)
    return {"w_z": sym.z - sym.zcmd, "x_m": observer_rhs_4_8(M, x_m, u_bl, sym.zcmd, e_y)}, u_bl


def _observer_law(kind: str, schedule: GainSchedule, config, names) -> Law:
    if config is not None:
        raise ValueError(f"the {kind} controller has no configuration")
    ref = schedule.reference
    sym = _symbols(ref)
    M = schedule.at(sym.sched)
    rates, u_bl = _observer_rates(M, sym)
    return sym.law(kind, rates, u_bl, xc0=sym.layout.pack({}, fill_zero=True),
                   scheduled=schedule.scheduled, schedule_hash=schedule.content_hash(),
                   linear=observer_linear_part(schedule, M, sym), **law_names(ref, names))
