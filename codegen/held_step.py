"""The controller's step as the compiled simulator integrates it, with its inputs held.

``vfa.sim.loop.closed_loop`` advances the controller state inside the closed-loop step: the
law's held components are sampled at the step start (``Law.sample``), then one ETDRK4 step
(:func:`vfa.model.integrate.etdrk4`: exact on the law's exponential groups, e.g. the rd3
tuners (6.80)-(6.86); classical RK4 when the law has none). A co-simulation FMU or a flight
processor sees the measurements, commands and scheduling variable only at the
communication points, so they are held over the step; with that the controller's step is

* ``out(xc, y, zcmd, sched) -> u``: the control at the step start (from the sampled state);
* ``step(xc, y, zcmd, sched, h) -> (xc_next, u)``.

Every generated controller (the embedding library's ``vfa_<kind>_ctrl_step``, the FMU, the
flight-processor builds) runs these two Functions (:class:`vfa.codegen.generate.ControllerUnit`).
For a law without held components or exponential groups (baseline, rd1, rd2) ``step`` is
one classical RK4 step with the inputs held.

**Sampled rd3 (rule of** :func:`check_sampled_law` **).** A law with normalised high-order
tuners (exponential groups: rd3 with ``mu_xi, mu_nu > 0``) is refused as a sampled-data
controller. Its ``u`` contains the tuner output's second derivative
:math:`g^2 (A_h D)_2`; with the time scale ``g`` far above ``1/h`` the tuner deviation ``D``
is quasi-steady and that term is set by how the tuner's forcing varies *inside* the step,
which a step with inputs held at the communication points does not know: in the stiff
limit the tuner differentiates its forcing, and a held ``y`` has no rate. Measured on
fig6-1b (``g`` reaches 4e6 1/s 8 s after the first command): from one state of the
simulator's run, one held step gives ``u`` off by 6-7e-4 (2 % of |u| = 0.038) at the next
point for h = 5, 1 and 0.2 ms alike; with ``y`` extrapolated linearly from the previous
sample (a first-order hold) the error is 8.7e-6, 2.6e-6, 5.8e-7 (with ``y`` interpolated
exactly: 6.9e-6, 9.0e-7, 2.0e-7), so the held ``y`` is the cause. The sampled loop with the
held step diverges 8.4-10.3 s after the first command at every h from 0.1 to 5 ms, where
the simulator's run (controller integrated with the plant, the measurements at the RK4
stages) does not. The held step converges only where ``g h``
is below about 1: at 3 s after the command (``g`` = 1e3) the one-step ``u`` error falls as
h^2 (8.1e-8, 1.3e-8, 8.8e-10 at h = 5, 1, 0.2 ms); with ``g`` = 4e6 that needs
h < 2.5e-7 s, no practical communication step. Without normalisation
(``mu_xi = mu_nu = 0``, ``g = 1``) the held step is not refused, but the law itself fails on
fig6-1b: the simulator's own run diverges at 298.9 s, the sampled one at 298.8 s (5 ms).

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

__all__ = ["held_step_functions", "check_sampled_law", "SampledLawError"]

#: Largest tuner time scale g = 1 + mu |w|^2 (1/s) measured on fig6-1b's rd3 run (joint
#: integration, 5 ms): the held step needs g * h < 1 (module docstring, "Sampled rd3").
G_MEASURED = 4.0e6

_INPUTS = ["xc", "y", "zcmd", "sched"]


class SampledLawError(ValueError):
    """The law cannot run as a sampled-data controller (:func:`check_sampled_law`)."""


def check_sampled_law(law: Law, h: float) -> None:
    """Refuse ``law`` as a sampled-data controller at step ``h`` when it has exponential
    tuner groups (module docstring, "Sampled rd3"): one line naming the bound ``g h < 1``.

    >>> from types import SimpleNamespace
    >>> check_sampled_law(SimpleNamespace(exponential=(), name="rd1"), 0.005)  # allowed
    """
    if not law.exponential:
        return
    mu = {k: law.options[k] for k in ("mu_xi", "mu_nu") if law.options.get(k)}
    raise SampledLawError(
        f"{law.name} with normalised tuners ({', '.join(f'{k} = {v:.3g}' for k, v in mu.items())}"
        f") is unstable as a sampled-data controller at h = {h:g} s: its tuner time scale g "
        f"reaches {G_MEASURED:.0e} 1/s and a held step needs g*h < 1 (h < "
        f"{1.0 / G_MEASURED:.1e} s; vfa.codegen.held_step)")


@sx_locked
def held_step_functions(prefix: str, law: Law) -> tuple[ca.Function, ca.Function]:
    """``(<prefix>_out, <prefix>_step)`` of ``law`` (module docstring), common
    subexpressions merged."""
    rhs = law.rhs
    xc = ca.SX.sym("xc", rhs.size1_in(0))
    y = ca.SX.sym("y", rhs.size1_in(1))
    z = ca.SX.sym("zcmd", rhs.size1_in(2))
    s = ca.SX.sym("sched", rhs.size1_in(3))
    h = ca.SX.sym("h")
    xs = xc if law.sample is None else law.sample(xc)
    groups = [LinearGroup(np.vstack([law.layout.indices([c]) for c in g.components]), g.A,
                          xs[int(law.layout.indices([g.rate])[0])])
              for g in law.exponential]
    u = rhs(xs, y, z, s)[1]
    xn = etdrk4(lambda x: rhs(x, y, z, s)[0], xs, h, groups)
    out = ca.Function(f"{prefix}_out", [xc, y, z, s], [ca.cse(u)], _INPUTS, ["u"])
    step = ca.Function(f"{prefix}_step", [xc, y, z, s, h], [ca.cse(xn), ca.cse(u)],
                       [*_INPUTS, "h"], ["xc_next", "u"])
    return out, step
