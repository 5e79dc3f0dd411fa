"""Snapshot closed loops (Figs. 4-6b, 5-3, 6-5): freeze the adaptive parameters, linearize.

"If we freeze Theta(t) and Lambda(t) at different moments ... the resulting closed-loop
systems represent the snapshots of the adaptive system" (Section 4.3.1). A snapshot is the
true plant linearized at the reference trim (true actuators and true uncertainty
:math:`\\Lambda^*, \\Theta^*`, h dropped as in (2.12)) in feedback with the controller whose
adaptive-parameter components of ``xc`` are held constant (their derivative set to zero).

* **Which components are parameters**: the controller's ``adaptive_components`` (rd3: the
  first-order parameters and both tuner states) or else ``parameter_components``
  attribute when every name is a state component, else those that
  ``controller.adaptive_parameters(xc)`` depends on (found by perturbing each component).
* **Controller linearization**: with the parameters frozen, the controller is linear in the
  remaining states and in ``y``; its matrices ``(A_k, B_k, C_k, D_k)`` are obtained by
  central differences around the snapshot state (exact up to round-off for a linear map),
  at ``z_cmd = 0`` and ``sched = eta_ref``.
* **Loop broken at the plant input** (negative feedback, ``u = -w``):
  ``L_u(s)`` from ``v`` (plant input) to ``w = -u``, and its return-difference margins
  (``vfa.controller.margins.return_difference_margins``: GM, PM from min singular values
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

from .plant import SimPlant, build_plant
from .scenario import ActuatorSpec, Scenario, UncertaintySpec

__all__ = ["Snapshot", "plant_linearization", "frozen_components", "controller_linearization",
           "frozen_loop", "snapshot_loop", "snapshot_margins", "nominal_scenario",
           "snapshots_of_run"]

#: Nominal (design) actuators per plant kind / actuator order.
NOMINAL_ACTUATORS = {
    ("linear-4.44", 1): ActuatorSpec(order=1, tau=0.1),
    ("nonlinear", 1): ActuatorSpec(order=1, tau=1.0),
    ("nonlinear", 2): ActuatorSpec(order=2, omega_n=1.0, zeta=0.7),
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
    margins : LoopMargins
        Return-difference margins.
    """

    label: str
    loop: Any
    closed_loop_eigs: np.ndarray
    margins: Any

    def summary(self) -> dict[str, Any]:
        """JSON-ready margins and stability of the snapshot."""
        mg = self.margins
        return {
            "label": self.label,
            "stable": bool(np.max(self.closed_loop_eigs.real) < 0),
            "max_real_eig": float(np.max(self.closed_loop_eigs.real)),
            "gm_db": [float(mg.gm_db[0]), float(mg.gm_db[1])],
            "pm_deg": float(mg.pm_deg),
            "r_S": float(mg.r_S),
            "r_T": float(mg.r_T),
        }


def plant_linearization(plant: SimPlant, drop: tuple[str, ...] = ("h",)):
    """``(A, B, C, D)`` of the simulator plant at its reference state (u = 0, d = 0)."""
    x = ca.SX.sym("x", plant.n_x)
    u = ca.SX.sym("u", plant.m)
    d = ca.SX.sym("d", plant.n_d)
    xdot, _ = plant.f(x, u, d)
    y, _, _ = plant.g(x, d)
    J = ca.Function("J", [x, u, d], [ca.jacobian(xdot, x), ca.jacobian(xdot, u),
                                     ca.jacobian(y, x)])
    A, B, C = (np.array(v) for v in J(plant.x0, np.zeros(plant.m), np.zeros(plant.n_d)))
    keep = [i for i, n in enumerate(plant.state_names) if n not in drop]
    return A[np.ix_(keep, keep)], B[keep], C[:, keep], np.zeros((C.shape[0], plant.m))


def frozen_components(controller: Any, xc: np.ndarray) -> list[str]:
    """Layout components that the adaptive parameters depend on (to be frozen)."""
    for attr in ("adaptive_components", "parameter_components"):
        names = getattr(controller, attr, None)
        if names is not None:
            missing = [n for n in names if n not in controller.layout]
            if not missing:
                return list(names)
            if attr == "adaptive_components":
                raise ValueError(f"{type(controller).__name__}.adaptive_components lists "
                                 f"{missing}, not in its state layout {list(controller.layout)}")
    base = np.asarray(controller.adaptive_parameters(xc), dtype=float).ravel()
    out = []
    for name, sl in controller.layout.items():
        if sl.stop <= sl.start:
            continue
        xp = xc.copy()
        xp[sl] += 1e-3 * (1.0 + np.abs(xp[sl]))
        pert = np.asarray(controller.adaptive_parameters(xp), dtype=float).ravel()
        if pert.size != base.size or np.any(pert != base):
            out.append(name)
    return out


def controller_linearization(controller: Any, xc: np.ndarray, p: int, d: int, sched: float,
                             frozen: list[str], h: float = 1e-6):
    """``(A_k, B_k, C_k, D_k)`` of the controller with ``frozen`` components held, and the
    free-state index, by central differences around ``xc`` (``y = 0``, ``z_cmd = 0``)."""
    mask = np.ones(xc.size, dtype=bool)
    for name in frozen:
        mask[controller.layout[name]] = False
    free = np.flatnonzero(mask)
    y0, z0 = np.zeros(p), np.zeros(d)

    def fu(xf, y):
        x = xc.copy()
        x[free] = xf
        return (np.asarray(controller.derivative(0.0, x, y, z0, sched), dtype=float)[free],
                np.asarray(controller.output(0.0, x, y, z0, sched), dtype=float))

    xf0 = xc[free]
    nf = free.size
    f0, u0 = fu(xf0, y0)
    m = u0.size
    Ak, Bk, Ck, Dk = np.zeros((nf, nf)), np.zeros((nf, p)), np.zeros((m, nf)), np.zeros((m, p))
    for j in range(nf):
        e = np.zeros(nf)
        e[j] = h * (1.0 + abs(xf0[j]))
        fp, up = fu(xf0 + e, y0)
        fm, um = fu(xf0 - e, y0)
        Ak[:, j] = (fp - fm) / (2 * e[j])
        Ck[:, j] = (up - um) / (2 * e[j])
    for j in range(p):
        e = np.zeros(p)
        e[j] = h
        fp, up = fu(xf0, e)
        fm, um = fu(xf0, -e)
        Bk[:, j] = (fp - fm) / (2 * h)
        Dk[:, j] = (up - um) / (2 * h)
    return Ak, Bk, Ck, Dk, free


def frozen_loop(Ap: np.ndarray, Bp: np.ndarray, Cp: np.ndarray, controller: Any,
                xc: np.ndarray, d: int, sched: float):
    """Loop gain broken at the plant input of the linear plant ``(Ap, Bp, Cp)`` (measurements
    ``y = Cp x``, ``d`` tracked outputs) in feedback with ``controller`` frozen at ``xc``
    (module docstring); ``A - B C`` of the result is the closed loop."""
    from vfa.controller.margins import LoopGain

    p = Cp.shape[0]
    frozen = frozen_components(controller, xc)
    Ak, Bk, Ck, Dk, _ = controller_linearization(controller, xc, p, d, sched, frozen)
    n, nk = Ap.shape[0], Ak.shape[0]
    A = np.block([[Ap, np.zeros((n, nk))], [Bk @ Cp, Ak]])
    B = np.vstack([Bp, np.zeros((nk, Bp.shape[1]))])
    C = -np.hstack([Dk @ Cp, Ck])
    return LoopGain(A, B, C, np.zeros((C.shape[0], B.shape[1])))


def snapshot_loop(plant: SimPlant, controller: Any, xc: np.ndarray, label: str) -> Snapshot:
    """Snapshot of ``controller`` at state ``xc`` on ``plant`` (module docstring)."""
    from vfa.controller.margins import return_difference_margins

    Ap, Bp, Cp, _ = plant_linearization(plant)
    loop = frozen_loop(Ap, Bp, Cp, controller, np.asarray(xc, dtype=float),
                       len(plant.z_names), plant.eta_ref)
    eigs = np.linalg.eigvals(loop.A - loop.B @ loop.C)  # v = -w closes the loop: u = v
    margins = return_difference_margins(loop)
    return Snapshot(label=label, loop=loop, closed_loop_eigs=eigs, margins=margins)


def nominal_scenario(sc: Scenario) -> Scenario:
    """The scenario on the design plant: no uncertainty, nominal actuators."""
    act = NOMINAL_ACTUATORS[(sc.plant.kind, sc.actuators.order)]
    return sc.replace(uncertainty=UncertaintySpec(states=sc.uncertainty.states),
                      actuators=dataclasses.replace(act))


def snapshot_margins(sc: Scenario, controller: Any, xcs: dict[str, np.ndarray],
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


def snapshots_of_run(res, controller: Any) -> list[Snapshot]:
    """Nominal, ``t = 0`` and end-of-run snapshots of a :class:`SimResult`."""
    return snapshot_margins(res.scenario, controller,
                            {"t=0": res.xc0, f"t={res.t_end:g}": res.xc_final}, plant=res.plant)
