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
from vfa.model.layout import Layout

from .law import Law, LawSymbols
from .names import law_names
from .products import product
from .schedule import GainSchedule

__all__ = ["baseline_law", "observer_rhs_4_8"]


def observer_rhs_4_8(M: dict, x_m, u_bl, z_cmd, e_y):
    """:math:`\\dot x_m = A x_m + B u_{bl} + B_z z_{cmd} + L e_y` (4.8)."""
    return (product(M["A"], x_m) + product(M["B"], u_bl) + product(M["Bz"], z_cmd)
            + product(M["L"], e_y))


def baseline_law(schedule: GainSchedule, config=None, names=None) -> Law:
    """The baseline controller of the schedule's design points (no options)."""
    if config is not None:
        raise ValueError("the baseline controller has no configuration")
    ref = schedule.reference
    sym = LawSymbols(Layout.of([("w_z", ref.d), ("x_m", ref.n)]), ref.p, ref.d)
    M = schedule.at(sym.sched)
    x_m, w_z = sym.part("x_m"), sym.part("w_z")
    u_bl = -product(M["K"], x_m)                                               # (4.7)
    e_y = ca.vertcat(sym.y_p, w_z) - product(M["C"], x_m)
    rates = {"w_z": sym.z - sym.zcmd, "x_m": observer_rhs_4_8(M, x_m, u_bl, sym.zcmd, e_y)}
    return sym.law("baseline", rates, u_bl, xc0=sym.layout.pack({}, fill_zero=True),
                   scheduled=schedule.scheduled, schedule_hash=schedule.content_hash(),
                   **law_names(ref, names))
