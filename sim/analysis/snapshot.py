"""Snapshot closed loops (Figs. 4-6b, 5-3, 6-5): freeze the adaptive parameters, linearize.

"If we freeze Theta(t) and Lambda(t) at different moments ... the resulting closed-loop
systems represent the snapshots of the adaptive system" (Section 4.3.1). A snapshot is the
true plant linearized at the reference trim (true actuators and true uncertainty
:math:`\\Lambda^*, \\Theta^*`, h dropped as in (2.12)) in feedback with the controller whose
adaptive-parameter components of ``xc`` are held constant (their derivative set to zero).

* **Which components are parameters**: the law's ``adaptive_components`` (rd3: the
  first-order parameters and both tuner states).
* **Controller linearization**: with the parameters frozen, the controller is linear in the
  remaining states and in ``y``; its matrices ``(A_k, B_k, C_k, D_k)`` are the exact
  Jacobians of the law's ``rhs`` at the snapshot state, ``z_cmd = 0``, ``sched = eta_ref``.
* **Loop broken at the plant input** (negative feedback, ``u = -w``):
  ``L_u(s)`` from ``v`` (plant input) to ``w = -u``, and its return-difference margins
  (``vfa.controller.analysis.margins.return_difference_margins``: GM, PM from min singular values
  of ``I + L_u`` and ``I + L_u^-1``).
* **Nominal**: the same controller at its initial parameters on the *design* plant
  (``Lambda = I``, ``Theta = 0``, nominal actuators: tau = 1 s / (1 rad/s, 0.7) / 10 rad/s).

Examples
--------
>>> import numpy as np
>>> loop_closed_eigs = None  # see tests/sim/test_sim_snapshot.py for a worked case
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from vfa.controller.analysis.closed_loop import ControllerSS
from vfa.controller.analysis.loop_gain import LoopGain
from vfa.controller.analysis.margins import return_difference_margins
from vfa.controller.plants.actuated import NOMINAL_PARAMS, ORDERS
from vfa.controller.plants.sensors import NOMINAL_SENSOR_PARAMS
from vfa.controller.runtime import Law
from vfa.model.sxlock import sx_locked
from vfa.sim.loop.plant import SimPlant, build_plant
from vfa.sim.scenarios.scenario import ActuatorSpec, Scenario, UncertaintySpec

__all__ = ["Snapshot", "plant_linearization", "frozen_components", "controller_linearization",
           "frozen_loop", "snapshot_loop", "snapshot_margins", "nominal_scenario",
           "snapshots_of_run", "snapshot_parts"]

#: Nominal (design) actuators per plant kind / actuator order.
NOMINAL_ACTUATORS = {
    ("linear", 0): ActuatorSpec(order=0),
    ("linear", 1): ActuatorSpec(order=1, tau=0.1),
    # the VFA's design actuators (tables): every order with the nominal constants
    **{("nonlinear", o): ActuatorSpec(order=o, **NOMINAL_PARAMS) for o in ORDERS},
}


@dataclass(frozen=True, eq=False)
class Snapshot:
    """A snapshot closed loop and its margins.

    Attributes
    ----------
    label : str
        ``"nominal"``, ``"t=0"``, ``"t=600"`` ...
    loop : LoopGain
        Input loop gain ``L_u``.
    closed_loop_eigs : ndarray
        Eigenvalues of the snapshot closed loop.
    margins : LoopMargins or None
        Return-difference margins (None when not computed).
    """

    label: str
    loop: Any
    closed_loop_eigs: np.ndarray
    margins: Any

    def summary(self) -> dict[str, Any]:
        """JSON-ready margins and stability of the snapshot."""
        out = {"label": self.label,
               "stable": bool(np.max(self.closed_loop_eigs.real) < 0),
               "max_real_eig": float(np.max(self.closed_loop_eigs.real))}
        mg = self.margins
        if mg is not None:
            out.update(gm_db=[float(mg.gm_db[0]), float(mg.gm_db[1])], pm_deg=float(mg.pm_deg),
                       r_S=float(mg.r_S), r_T=float(mg.r_T))
        return out


@sx_locked
def plant_linearization(plant: SimPlant, drop: tuple[str, ...] = ("h",)):
    """``(A, B, C, D)`` of the simulator plant at its reference state (u = 0, d = 0)."""
    x = ca.SX.sym("x", plant.n_x)
    u = ca.SX.sym("u", plant.m)
    d = ca.SX.sym("d", plant.n_d)
    xdot, _ = plant.f(x, u, d)
    y = plant.g(x, d)[0]
    J = ca.Function("J", [x, u, d], [ca.jacobian(xdot, x), ca.jacobian(xdot, u),
                                     ca.jacobian(y, x)])
    A, B, C = (np.array(v) for v in J(plant.x0, np.zeros(plant.m), np.zeros(plant.n_d)))
    keep = [i for i, n in enumerate(plant.state_names) if n not in drop]
    return A[np.ix_(keep, keep)], B[keep], C[:, keep], np.zeros((C.shape[0], plant.m))


def frozen_components(law: Law) -> list[str]:
    """State components a snapshot holds constant: the law's ``adaptive_components`` and its
    held registers (``held_components``: rd3's tuner time scales, zero rate)."""
    return list(law.adaptive_components) + [h for h in law.held_components
                                            if h not in law.adaptive_components]


@sx_locked
def controller_linearization(law: Law, xc: np.ndarray, sched: float, frozen: list[str]):
    """``(A_k, B_k, C_k, D_k)`` of the law with the ``frozen`` components held, and the
    free-state index: exact Jacobians of its ``rhs`` at ``xc``, ``y = 0``, ``z_cmd = 0``,
    restricted to the states that reach ``u`` (:func:`_reaching_u`)."""
    mask = np.ones(law.n_xc, dtype=bool)
    for name in frozen:
        mask[law.layout.slice(name)] = False
    free = np.flatnonzero(mask)
    xs = ca.SX.sym("xc", law.n_xc)
    ys = ca.SX.sym("y", len(law.y_names))
    xc_dot, u = law.rhs(xs, ys, ca.DM.zeros(len(law.z_names), 1), float(sched))
    xf, fd = xs[free.tolist()], xc_dot[free.tolist()]
    J = ca.Function("J", [xs, ys], [ca.jacobian(fd, xf), ca.jacobian(fd, ys),
                                    ca.jacobian(u, xf), ca.jacobian(u, ys)])
    Ak, Bk, Ck, Dk = (np.array(v) for v in J(np.asarray(xc, dtype=float),
                                            np.zeros(len(law.y_names))))
    keep = _reaching_u(Ak, Ck)
    return (Ak[np.ix_(keep, keep)], Bk[keep], Ck[:, keep], Dk, free[keep])


def _reaching_u(Ak: np.ndarray, Ck: np.ndarray) -> np.ndarray:
    """Indices of the free states with a path to ``u`` (``Ck`` column non-zero, or feeding
    such a state through ``Ak``). The others - rd3's integral ``e_y0`` (6.60), which with the
    parameters frozen feeds only the (frozen) adaptation - are unobservable integrators of
    the snapshot: they change neither its loop gain nor its margins, and their eigenvalue 0
    would make every snapshot "not stable"."""
    reach = np.abs(Ck).sum(axis=0) != 0
    while True:
        more = reach | (np.abs(Ak[reach]).sum(axis=0) != 0)
        if np.array_equal(more, reach):
            return np.flatnonzero(reach)
        reach = more


def frozen_loop(Ap: np.ndarray, Bp: np.ndarray, Cp: np.ndarray, law: Law,
                xc: np.ndarray, sched: float):
    """Loop gain broken at the plant input of the linear plant ``(Ap, Bp, Cp)`` (measurements
    ``y = Cp x``) in feedback with ``law`` frozen at ``xc`` (module docstring); ``A - B C`` of
    the result is the closed loop."""
    Ak, Bk, Ck, Dk, _ = controller_linearization(law, xc, sched, frozen_components(law))
    n, nk = Ap.shape[0], Ak.shape[0]
    A = np.block([[Ap, np.zeros((n, nk))], [Bk @ Cp, Ak]])
    B = np.vstack([Bp, np.zeros((nk, Bp.shape[1]))])
    C = -np.hstack([Dk @ Cp, Ck])
    return LoopGain(A, B, C, np.zeros((C.shape[0], B.shape[1])))


def snapshot_loop(plant: SimPlant, law: Law, xc: np.ndarray, label: str,
                  margins: bool = True) -> Snapshot:
    """Snapshot of ``law`` at state ``xc`` on ``plant`` (module docstring); without
    ``margins`` only the closed-loop eigenvalues are computed."""
    Ap, Bp, Cp, _ = plant_linearization(plant)
    loop = frozen_loop(Ap, Bp, Cp, law, np.asarray(xc, dtype=float), plant.eta_ref)
    eigs = np.linalg.eigvals(loop.A - loop.B @ loop.C)  # v = -w closes the loop: u = v
    mg = return_difference_margins(loop) if margins else None
    return Snapshot(label=label, loop=loop, closed_loop_eigs=eigs, margins=mg)


def nominal_scenario(sc: Scenario) -> Scenario:
    """The scenario on the design plant: no uncertainty, nominal actuators and sensors (a
    random plant: its own actuators, which the designer knows, and ``Lambda* = I``,
    ``Theta* = 0`` instead of the draw's)."""
    if sc.plant.kind == "random":
        m, n = sc.plant.inputs, len(sc.uncertainty.states) or sc.plant.states
        return sc.replace(uncertainty=UncertaintySpec(
            Lambda=tuple(tuple(float(i == j) for j in range(m)) for i in range(m)),
            Theta=tuple((0.0,) * n for _ in range(m)), states=sc.uncertainty.states))
    act = NOMINAL_ACTUATORS[(sc.plant.kind, sc.actuators.order)]
    sen = dataclasses.replace(sc.sensors, tau=NOMINAL_SENSOR_PARAMS["tau"])
    return sc.replace(uncertainty=UncertaintySpec(states=sc.uncertainty.states),
                      actuators=dataclasses.replace(act), sensors=sen)


def snapshot_margins(sc: Scenario, controller: Law, xcs: dict[str, np.ndarray],
                     plant: SimPlant | None = None, nominal: bool = True) -> list[Snapshot]:
    """Snapshots at the given controller states (``{"t=0": xc0, "t=600": xc_end}``) on the
    true plant, preceded by the nominal snapshot (initial parameters, design plant)."""
    true_plant = plant if plant is not None else build_plant(sc)
    out = []
    if nominal:
        nom_plant = build_plant(nominal_scenario(sc))
        out.append(snapshot_loop(nom_plant, controller, np.asarray(controller.initial_state()),
                                 "nominal"))
    for label, xc in xcs.items():
        out.append(snapshot_loop(true_plant, controller, np.asarray(xc, dtype=float), label))
    return out


def snapshots_of_run(res, controller: Law) -> list[Snapshot]:
    """Nominal, ``t = 0`` and end-of-run snapshots of a :class:`SimResult`."""
    return snapshot_margins(res.scenario, controller,
                            {"t=0": res.xc0, f"t={res.t_end:g}": res.xc_final}, plant=res.plant)


def snapshot_parts(plant: SimPlant, law: Law, xc: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, ControllerSS]:
    """``(A_p, B_p, C_p, controller)`` of a snapshot: the true plant linearized at its
    reference state (``y = C_p x``) and ``law`` frozen at ``xc`` as a
    :class:`~vfa.controller.analysis.closed_loop.ControllerSS` (``u = C_k x_k + D_k y``)."""
    Ap, Bp, Cp, _ = plant_linearization(plant)
    Ak, Bk, Ck, Dk, _ = controller_linearization(law, np.asarray(xc, dtype=float),
                                                 plant.eta_ref, frozen_components(law))
    return Ap, Bp, Cp, ControllerSS(Ak, Bk, Ck, Dk)
