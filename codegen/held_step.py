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

__all__ = ["held_step_functions"]

_INPUTS = ["xc", "y", "zcmd", "sched"]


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
