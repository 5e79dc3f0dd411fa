"""The controller's step as the compiled simulator integrates it, between communication points.

``vfa.sim.loop.closed_loop`` advances the controller state inside the closed-loop step: the
law's held components are sampled at the step start (``Law.sample``), then one ETDRK4 step
(:func:`vfa.model.integrate.etdrk4`: exact on the law's exponential groups, e.g. the rd3
tuners (6.80)-(6.86); classical RK4 when the law has none). A co-simulation FMU or a flight
processor sees the measurements, commands and scheduling variable only at the
communication points ``t_k = k h``; with that the controller's step is

* ``out(xc, y, zcmd, sched) -> u``: the control at the step start (from the sampled state);
* ``step(xc, y, zcmd, sched, h) -> (xc_next, u)``.

Every generated controller (the embedding library's ``vfa_<kind>_ctrl_step``, the FMU, the
flight-processor builds, the JSBSim loop) runs these two Functions
(:class:`vfa.codegen.generate.ControllerUnit`).

**Hold of the inputs** (:func:`first_order_hold`). A law without exponential groups
(baseline, rd1, rd2) holds ``y``, ``zcmd`` and ``sched`` over the step (zero-order hold);
``step`` is one classical RK4 step and the unit's state is the law's. A law with
exponential tuner groups (rd3 with normalised tuners, ``mu_xi, mu_nu > 0``) holds
``zcmd`` and ``sched`` but extrapolates ``y`` linearly from the previous sample (a
first-order hold), ``y(t_k + tau) = y_k + tau (y_k - y_{k-1}) / h`` at the ETDRK4 stages
``tau = 0, h/2, h``. The unit's state is then ``[xc_law, y_{k-1}, primed]``: the law's
state, the previous sample (``p`` values) and a flag that is 0 before the first step, which
therefore takes ``y_{k-1} = y_k`` (a held step), and 1 after it (``p + 1`` more values;
:func:`unit_state`; the law's state is the first ``law.n_xc`` entries).

Why only those laws: rd3's ``u`` contains the tuner output's second derivative
:math:`g^2 (A_h D)_2`; its time scale ``g = 1 + mu |xi|^2`` reaches 4e6 1/s on fig6-1b 8 s
after the first command, so ``g h >> 1``, the tuner deviation ``D`` is quasi-steady and the
tuner differentiates its forcing (which contains ``y``): a held ``y`` has no rate inside the
step. From one state of the simulator's run (9 s after the command, ``g`` = 3.9e6) one held
step gives ``u`` off by 7.0e-4, 6.1e-4, 6.7e-4 (2 % of |u| = 0.038) at h = 5, 1, 0.2 ms -
independent of ``h`` - and the held-step loop diverges 8.4-10.3 s after the first command
at every h from 0.1 to 5 ms; the first-order hold cuts that error to 8.7e-6, 2.6e-6,
5.8e-7 (``y`` interpolated exactly: 6.9e-6, 9.0e-7, 2.0e-7). For the laws without tuner
groups nothing differentiates ``y`` and the held step converges with ``h``: rd1 as a
held-input sampled controller stays within 6.5e-4 rad of the simulator's compiled run on
fig4-5b over 2990 s (codegen/README.md). There the first-order hold would add state to the
C API and amplify measurement noise (the extrapolator ``2 y_k - y_{k-1}`` at ``tau = h``
has gain 3 at the Nyquist frequency) for no measured gain, so they keep the zero-order
hold, the textbook sampled-data controller.

**Step bound** (:func:`check_sampled_law`). With the first-order hold the rd3 loop flies
fig6-1b as a sampled-data controller up to a step measured on that scenario
(:data:`H_FLIES`, 2 ms): the shipped 2990 s run succeeds at 2 ms (codegen/README.md,
"Sampled rd3"), at 2.5 ms it stays bounded but misses the settling criterion (A_z settled
error 0.035 > 0.05 x 0.5), at 3 ms it diverges at 2635 s; a 60 s window from the first
command flies at 0.5-3 ms and diverges at 4 ms (47 s after the command) and 5 ms (31 s
after). A law with tuner groups is refused at a larger ``h``, and ``vfa codegen --fmu /
--target`` give it :data:`H_FLIES` when the scenario's ``dt`` is larger
(:func:`sampled_step`). The bound is measured, not derived: it depends on how far ``g``
rises, i.e. on the scenario.

Examples
--------
>>> import numpy as np
>>> from vfa.controller.runtime import make_controller, LawMatrices
>>> M = LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.array([[1.0], [0.0]]),
...                 C=np.eye(2), Bz=np.array([[0.0], [-1.0]]), K=np.ones((1, 2)),
...                 L=np.eye(2), d=1)
>>> out, step = held_step_functions("vfa_demo", make_controller("baseline", M))
>>> step.name_in(), step.name_out()
(['xc', 'y', 'zcmd', 'sched', 'h'], ['xc_next', 'u'])
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from vfa.controller.runtime import Law
from vfa.model.integrate import LinearGroup, etdrk4
from vfa.model.sxlock import sx_locked

__all__ = ["held_step_functions", "check_sampled_law", "SampledLawError",
           "first_order_hold", "unit_state", "sampled_step", "H_FLIES"]

#: Largest controller step (s) at which a law with exponential tuner groups (rd3 with
#: normalised tuners, first-order hold of ``y``) is known to fly as a sampled-data
#: controller: measured on fig6-1b's 2990 s run (module docstring, "Step bound"); also the
#: step such a law gets when the scenario's ``dt`` is larger (:func:`sampled_step`).
H_FLIES = 2.0e-3

_INPUTS = ["xc", "y", "zcmd", "sched"]


class SampledLawError(ValueError):
    """The law cannot run as a sampled-data controller (:func:`check_sampled_law`)."""


def first_order_hold(law: Law) -> bool:
    """True when the unit of ``law`` extrapolates ``y`` over the step (the law has
    exponential tuner groups; module docstring, "Hold of the inputs")."""
    return bool(law.exponential)


def unit_state(law: Law, xc_law=None) -> np.ndarray:
    """The unit's state for the law state ``xc_law`` (default ``law.xc0``): with the
    first-order hold, ``p`` zeros for ``y_{k-1}`` and the flag 0 appended (the next step is
    a first step).

    >>> from types import SimpleNamespace
    >>> unit_state(SimpleNamespace(exponential=(), xc0=np.ones(2))).tolist()
    [1.0, 1.0]
    """
    xc = np.array(law.xc0 if xc_law is None else xc_law, dtype=float).ravel()
    if not first_order_hold(law):
        return xc
    return np.concatenate([xc, np.zeros(len(law.y_names) + 1)])


def check_sampled_law(law: Law, h: float) -> None:
    """Refuse ``law`` as a sampled-data controller at step ``h`` when it has exponential
    tuner groups and ``h`` exceeds :data:`H_FLIES` (module docstring, "Step bound"): one
    line naming the bound.

    >>> from types import SimpleNamespace
    >>> check_sampled_law(SimpleNamespace(exponential=(), name="rd1"), 0.005)  # allowed
    """
    if not first_order_hold(law) or h <= H_FLIES:
        return
    mu = {k: law.options[k] for k in ("mu_xi", "mu_nu") if law.options.get(k)}
    raise SampledLawError(
        f"{law.name} with normalised tuners ({', '.join(f'{k} = {v:.3g}' for k, v in mu.items())}"
        f") as a sampled-data controller needs h <= {H_FLIES:g} s, got h = {h:g} s: the "
        "largest step at which it is known to fly (measured on fig6-1b over 2990 s with the "
        "first-order hold of y: 2.5 ms misses the settling criterion, 3 ms diverges; "
        "vfa.codegen.held_step)")


def sampled_step(law: Law, dt: float) -> float:
    """The controller step of ``law`` run as a sampled-data controller when the scenario
    steps at ``dt``: ``dt``, or :data:`H_FLIES` for a law with tuner groups when ``dt``
    exceeds it.

    >>> from types import SimpleNamespace
    >>> sampled_step(SimpleNamespace(exponential=("g",)), 0.005)
    0.002
    """
    return H_FLIES if first_order_hold(law) and dt > H_FLIES else float(dt)


@sx_locked
def held_step_functions(prefix: str, law: Law) -> tuple[ca.Function, ca.Function]:
    """``(<prefix>_out, <prefix>_step)`` of ``law`` (module docstring), common
    subexpressions merged; their ``xc`` is the unit's state (:func:`unit_state`)."""
    rhs = law.rhs
    n, ny = rhs.size1_in(0), rhs.size1_in(1)
    foh = first_order_hold(law)
    xc = ca.SX.sym("xc", n + (ny + 1 if foh else 0))
    y = ca.SX.sym("y", ny)
    z = ca.SX.sym("zcmd", rhs.size1_in(2))
    s = ca.SX.sym("sched", rhs.size1_in(3))
    h = ca.SX.sym("h")
    xl = xc[:n]
    xs = xl if law.sample is None else law.sample(xl)
    groups = [LinearGroup(np.vstack([law.layout.indices([c]) for c in g.components]), g.A,
                          xs[int(law.layout.indices([g.rate])[0])])
              for g in law.exponential]
    u = rhs(xs, y, z, s)[1]
    if foh:  # y(t_k + tau) = y_k + (tau / h) (y_k - y_{k-1}); the first step holds y_k
        dy = xc[n + ny] * (y - xc[n:n + ny])
        xn = etdrk4(lambda x, yy: rhs(x, yy, z, s)[0], xs, h, groups,
                    (y, y + 0.5 * dy, y + dy))
        xn = ca.vertcat(xn, y, ca.SX.ones(1))
    else:
        xn = etdrk4(lambda x: rhs(x, y, z, s)[0], xs, h, groups)
    out = ca.Function(f"{prefix}_out", [xc, y, z, s], [ca.cse(u)], _INPUTS, ["u"])
    step = ca.Function(f"{prefix}_step", [xc, y, z, s, h], [ca.cse(xn), ca.cse(u)],
                       [*_INPUTS, "h"], ["xc_next", "u"])
    return out, step
