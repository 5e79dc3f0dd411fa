"""The closed loop as CasADi SX: plant side + controller, one right-hand side and the log.

State ``X = [x (model, absolute), xa (actuators), xc (controller)]``. At every RK4 stage
(evaluation order of ``vfa.controller.runtime.interface``): the measurements
``y = g(x, xa) + w_out + s_out`` (no direct dependence on ``u``: the tracked ``A_z`` is
evaluated on the effective surface deflections, which are states), the scheduling variable
``sched = eta0 + y_eta``, the control ``u = h(xc, y, z_cmd, sched)`` and the derivatives
``(xdot, xa_dot) = f(x, xa, u + w_in + s_in, gust)``, ``xc_dot``.

Logged signals (``log_layout``, those of ``vfa.sim.simulate.SimResult``): the closed-loop
state, the measurements (with noise), the true tracked outputs, the control, the actuator
deflection rates, the effective surface deflections, the scheduling variable and the
envelope quantities ``[V, alpha, q, eta]``, at the start of each logged step.

Examples
--------
>>> cl = closed_loop(plant_model(load_scenario("fig6-1b")), ctrl)  # doctest: +SKIP
>>> cl.rhs.name_in()  # doctest: +SKIP
['X', 'r', 'n', 'p']
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .layout import Layout
from .symbolic_controllers import SymbolicController
from .symbolic_plant import PlantModel


@dataclass(frozen=True)
class ClosedLoopModel:
    """Symbolic closed loop: ``rhs(X, r, n, p) -> Xdot``, ``log(X, r, n, p) -> sig`` and
    ``env(X, p) -> [V, alpha, q, eta]`` (absolute, for the envelope check)."""

    plant: PlantModel
    controller: SymbolicController
    rhs: ca.Function
    log: ca.Function
    env: ca.Function
    state_layout: Layout
    log_layout: Layout

    def layout_json(self) -> dict:
        """JSON-ready description of every vector of the C API."""
        return {"X": self.state_layout.to_json(), "r": self.plant.exo_layout.to_json(),
                "n": self.plant.noise_layout.to_json(),
                "p": self.plant.param_layout.to_json(), "log": self.log_layout.to_json(),
                "xc": [[k, [v.stop - v.start]] for k, v in self.controller.layout.items()]}


def closed_loop(pm: PlantModel, ctrl: SymbolicController) -> ClosedLoopModel:
    """Assemble the closed loop of plant structure ``pm`` and controller ``ctrl``."""
    pl = pm.state_layout
    X_lay = Layout.of([*pl.blocks, ("xc", ctrl.n_xc)])
    X = ca.SX.sym("X", X_lay.size)
    r = ca.SX.sym("r", pm.exo_layout.size)
    n = ca.SX.sym("n", pm.noise_layout.size)
    p = ca.SX.sym("p", pm.param_layout.size)
    Xd = X_lay.split(X)
    exo = pm.exo_layout.split(r)
    noise = pm.noise_layout.split(n)
    par = pm.param_layout.split(p)
    sig = pm.measurements(Xd, exo, noise, par)
    xc_dot, u = ctrl.rhs(Xd["xc"], sig["y"], sig["z_cmd"], sig["sched"])
    xp_dot = pm.plant_rhs(Xd, u, exo, noise, par)
    Xdot = ca.vertcat(xp_dot, xc_dot)
    rate = xp_dot[pl.slice("xa")][: pm.m]
    log_lay = Layout.of([("X", X_lay.size), ("y", len(pm.y_names)), ("z", len(pm.z_names)),
                         ("u", pm.m), ("delta_rate", pm.m), ("surf", pm.m), ("sched", 1),
                         ("env", 4)])
    env_expr = pm.envelope(Xd, par)
    rhs = ca.Function("cl_rhs", [X, r, n, p], [Xdot], ["X", "r", "n", "p"], ["Xdot"])
    log = ca.Function("cl_log", [X, r, n, p],
                      [ca.vertcat(X, sig["y"], sig["z_true"], u, rate, sig["surf"],
                                  sig["sched"], env_expr)],
                      ["X", "r", "n", "p"], ["sig"])
    env = ca.Function("cl_env", [X, p], [env_expr], ["X", "p"], ["env"])
    return ClosedLoopModel(plant=pm, controller=ctrl, rhs=rhs, log=log, env=env,
                           state_layout=X_lay, log_layout=log_lay)
