"""The plant side of the closed loop: true plant + true actuators + true uncertainty.

Two plants, both assembled into CasADi functions evaluated allocation-free in the hot loop:

* ``"nonlinear"``: the nonlinear 3-wing VFA of ``vfa.model`` (thesis variant by default) in
  **absolute** variables ``x = [V, alpha, h, theta, q, eta, etadot]``, started at the
  reference trim (``eta0``, ``etadot0``; V0 = 30 ft/s, h0 = 40,000 ft, spec's trim rules).
  Thrust, centre aileron and outer elevators stay at their trim values; the controller
  channels ``(u_e, u_a)`` drive the model inputs named in ``[plant].surfaces`` (default
  ``d_ao``, ``d_ec``: the thesis' (2.12) columns "delta_e", "delta_a", see the model spec)
  through the true actuators, and the surfaces see the uncertainty of (2.10)/(5.1):
  ``d_surf = d_surf0 + Lambda* (delta + Theta_p*^T (x_p - x_p0))``.
* ``"linear-4.44"``: the chapter-4 pitch-dihedral plant (4.43)/(4.44) in deviation
  variables ``[alpha, q, eta, etadot]`` (the integrated ``A_z`` of (4.43) is a controller
  state, see ``vfa.controller.runtime.interface``) with the 10 rad/s actuator:
  ``xdot = A x + B Lambda* (delta + Theta*^T x)``, ``A_z = C_z x + D_z Lambda* (...)``.

**Trim offsets (decision).** The plant runs in absolute variables; the controller sees
deviations from the *reference trim* (the scenario's initial point ``eta0``, not the
scheduled point): ``y = [q - q0, eta - eta0, A_z]``, ``z = [eta - eta0, A_z]``, and its
output ``u`` is the deviation of the actuator command from the reference trim deflection.
Gain-scheduled controllers get the measured absolute dihedral as ``sched`` and interpolate
their gains only; the integral action absorbs the change of trim deflection between
dihedrals. ``A_z`` is the thesis' linear output at the reference trim, evaluated on the
*effective* surface deviations (``[plant].az_output = "linear"``, (5.3)), or the model's
nonlinear normal acceleration minus its trim value (``"nonlinear"``).

Examples
--------
>>> from vfa.sim.scenario import load_scenario
>>> p = build_plant(load_scenario("fig4-5b"))
>>> p.y_names, p.n_x
(('q', 'Az'), 5)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from .actuators import Actuators, actuators_from_spec
from .fastcall import FastFunction
from .scenario import Scenario
from .uncertainty import Uncertainty

__all__ = ["SimPlant", "build_plant", "ENVELOPE", "ENV_NAMES"]

#: Envelope of the "diverged" check: |alpha| <= 30 deg, |eta| <= 45 deg, |q| <= 1 rad/s,
#: 10 <= V <= 60 ft/s (absolute values).
ENVELOPE = {"alpha": math.radians(30.0), "eta": math.radians(45.0), "q": 1.0,
            "V": (10.0, 60.0)}
ENV_NAMES = ("V", "alpha", "q", "eta")
V0_DEFAULT, H0_DEFAULT = 30.0, 40_000.0


@dataclass(frozen=True, eq=False)
class SimPlant:
    """A plant ready for the simulator.

    Attributes
    ----------
    kind : str
    state_names : tuple of str
        Plant states followed by actuator states.
    x0 : ndarray
        Initial (reference trim) state.
    y_names, z_names, u_names : tuple of str
        Measurements ``y = [y_p; z]`` (controller convention), tracked outputs, commands.
    z_index : tuple of int
        Positions of ``z`` in ``y``.
    output_is_angle : tuple of bool
        Per measurement, angle-valued (noise/sine units).
    eta_ref : float
        Reference dihedral (rad); ``sched = eta_ref + y_eta``.
    eta_y_index : int or None
        Position of the measured ``eta`` in ``y`` (None: use the true dihedral).
    f : casadi.Function
        ``(xdot, delta_rate) = f(x, u, d)``.
    g : casadi.Function
        ``(y, env, surf) = g(x, d)``: noise-free measurements, envelope quantities
        ``ENV_NAMES`` (absolute), effective surface deflections (absolute, rad).
    actuators : Actuators
    uncertainty : Uncertainty
    n_d : int
        Number of model disturbance (gust) inputs.
    disturbance_names : tuple of str
    meta : dict
        Reference trim and plant description (JSON-ready).
    """

    kind: str
    state_names: tuple[str, ...]
    x0: np.ndarray
    y_names: tuple[str, ...]
    z_names: tuple[str, ...]
    u_names: tuple[str, ...]
    z_index: tuple[int, ...]
    output_is_angle: tuple[bool, ...]
    eta_ref: float
    eta_y_index: int | None
    f: ca.Function
    g: ca.Function
    actuators: Actuators
    uncertainty: Uncertainty
    n_d: int = 0
    disturbance_names: tuple[str, ...] = ()
    meta: dict = field(default_factory=dict)

    @property
    def n_x(self) -> int:
        """Number of plant (incl. actuator) states."""
        return len(self.state_names)

    @property
    def m(self) -> int:
        """Number of command channels."""
        return len(self.u_names)

    def fast(self) -> tuple[FastFunction, FastFunction]:
        """Allocation-free evaluators of ``f`` and ``g`` (one pair per run)."""
        return FastFunction(self.f), FastFunction(self.g)

    def index(self, name: str) -> int:
        """Position of state ``name``."""
        return self.state_names.index(name)


def build_plant(scenario: Scenario, model: Any | None = None) -> SimPlant:
    """Assemble the scenario's true plant.

    Parameters
    ----------
    scenario : Scenario
    model : VFAModel, optional
        A prebuilt ``vfa.model`` model (nonlinear plant); built from
        ``[plant].variant`` when omitted.
    """
    if scenario.plant.kind == "linear-4.44":
        return _linear_plant(scenario)
    return _nonlinear_plant(scenario, model)


def _linear_plant(sc: Scenario) -> SimPlant:
    from vfa.controller.plants import thesis_plant_4_43

    P = thesis_plant_4_43()
    names = P.state_names
    keep = [i for i, n in enumerate(names) if n != "V_z"]
    Ap = P.A[np.ix_(keep, keep)]
    Bp = P.B[keep, :]
    Cz = P.Cz[:, keep]
    Dz = P.Dz
    sn = tuple(names[i] for i in keep)
    pn = tuple("eta_dot" if n == "etadot" else n for n in sc.uncertainty.states)
    spec = sc.uncertainty.__class__(Lambda=sc.uncertainty.Lambda, Theta=sc.uncertainty.Theta,
                                    states=tuple(pn))
    unc = Uncertainty.from_spec(spec, m=1, state_names=sn)
    act = actuators_from_spec(sc.actuators, m=1, trim=(0.0,))
    n_p = len(sn)
    x = ca.SX.sym("x", n_p + act.n_states)
    u = ca.SX.sym("u", 1)
    d = ca.SX.sym("d", 0)
    xp, xa = x[:n_p], x[n_p:]
    delta = act.deflection(xa)
    surf = unc.effective(delta, xp)
    xdot_p = ca.mtimes(ca.DM(Ap), xp) + ca.mtimes(ca.DM(Bp), surf)
    xdot = ca.vertcat(xdot_p, act.derivative(xa, u))
    az = ca.mtimes(ca.DM(Cz), xp) + ca.mtimes(ca.DM(Dz), surf)
    iq, ia, ie = sn.index("q"), sn.index("alpha"), sn.index("eta")
    y = ca.vertcat(xp[iq], az)
    eta0 = math.radians(sc.plant.eta0_deg)
    env = ca.vertcat(V0_DEFAULT, math.radians(sc.plant.alpha0_deg) + xp[ia], xp[iq],
                     eta0 + xp[ie])
    f = ca.Function("plant_f", [x, u, d], [xdot, act.rate(xa, u)], ["x", "u", "d"],
                    ["xdot", "delta_rate"])
    g = ca.Function("plant_g", [x, d], [y, env, surf], ["x", "d"], ["y", "env", "surf"])
    return SimPlant(
        kind=sc.plant.kind, state_names=sn + act.state_names, x0=np.zeros(n_p + act.n_states),
        y_names=("q", "Az"), z_names=("Az",), u_names=("delta_e",), z_index=(1,),
        output_is_angle=(True, False), eta_ref=eta0, eta_y_index=None, f=f, g=g,
        actuators=act, uncertainty=unc, n_d=0,
        meta={"plant": P.name + " (V_z row moved into the controller)",
              "A": Ap.tolist(), "B": Bp.tolist(), "Cz": Cz.tolist(), "Dz": Dz.tolist(),
              "uncertainty": unc.as_dict(), "eta0_deg": sc.plant.eta0_deg,
              "alpha0_deg": sc.plant.alpha0_deg},
    )


def reference_trim(model: Any, eta0_deg: float, etadot0_deg_s: float = 0.0):
    """Reference trim and linearization of the nonlinear model (V0 = 30, h0 = 40,000 ft)."""
    from vfa.model import linearize, trim

    tp = trim(model, V0=V0_DEFAULT, h0=H0_DEFAULT, eta0=math.radians(eta0_deg),
              etadot0=math.radians(etadot0_deg_s))
    return tp, linearize(model, tp)


def _nonlinear_plant(sc: Scenario, model: Any | None) -> SimPlant:
    from vfa.model import DISTURBANCE_NAMES, INPUT_NAMES, STATE_NAMES, build_model

    m = model if model is not None else build_model(sc.plant.variant)
    tp, lin = reference_trim(m, sc.plant.eta0_deg, sc.plant.etadot0_deg_s)
    x0 = np.asarray(tp.x0, dtype=float).ravel()
    u0 = np.asarray(tp.u0, dtype=float).ravel()
    for s in sc.plant.surfaces:
        if s not in INPUT_NAMES:
            raise ValueError(f"[plant].surfaces: {s!r} is not a model input {list(INPUT_NAMES)}")
    s_idx = [INPUT_NAMES.index(s) for s in sc.plant.surfaces]
    unc = Uncertainty.from_spec(sc.uncertainty, m=2, state_names=STATE_NAMES)
    act = actuators_from_spec(sc.actuators, m=2, trim=tuple(u0[s_idx]))
    n_p = len(STATE_NAMES)
    n_d = len(DISTURBANCE_NAMES)
    x = ca.SX.sym("x", n_p + act.n_states)
    u = ca.SX.sym("u", 2)
    d = ca.SX.sym("d", n_d)
    xp, xa = x[:n_p], x[n_p:]
    surf_dev = unc.effective(act.deflection(xa), xp - ca.DM(x0))
    u_full = [ca.SX(float(v)) for v in u0]
    for k, i in enumerate(s_idx):
        u_full[i] = u_full[i] + surf_dev[k]
    u_full = ca.vertcat(*u_full)
    xdot = ca.vertcat(m.f(xp, u_full, d), act.derivative(xa, u))
    X = {n: i for i, n in enumerate(STATE_NAMES)}
    if sc.plant.az_output == "linear":
        C = np.asarray(lin.Az_C, dtype=float).reshape(1, n_p)
        D = np.asarray(lin.Az_D, dtype=float).reshape(1, -1)[:, s_idx]
        az = ca.mtimes(ca.DM(C), xp - ca.DM(x0)) + ca.mtimes(ca.DM(D), surf_dev)
    else:
        a0 = float(m.accel(x0, u0, np.zeros(n_d)))
        az = m.accel(xp, u_full, d) - a0
    y = ca.vertcat(xp[X["q"]] - x0[X["q"]], xp[X["eta"]] - x0[X["eta"]], az)
    env = ca.vertcat(xp[X["V"]], xp[X["alpha"]], xp[X["q"]], xp[X["eta"]])
    f = ca.Function("plant_f", [x, u, d], [xdot, act.rate(xa, u)], ["x", "u", "d"],
                    ["xdot", "delta_rate"])
    g = ca.Function("plant_g", [x, d], [y, env, u_full[s_idx]], ["x", "d"],
                    ["y", "env", "surf"])
    return SimPlant(
        kind="nonlinear", state_names=tuple(STATE_NAMES) + act.state_names,
        x0=np.concatenate([x0, np.zeros(act.n_states)]),
        y_names=("q", "eta", "Az"), z_names=("eta", "Az"), u_names=("u_e", "u_a"),
        z_index=(1, 2), output_is_angle=(True, True, False), eta_ref=float(x0[X["eta"]]),
        eta_y_index=1, f=f, g=g, actuators=act, uncertainty=unc, n_d=n_d,
        disturbance_names=tuple(DISTURBANCE_NAMES),
        meta={"plant": f"nonlinear 3-wing VFA, variant {sc.plant.variant!r}",
              "trim_x0": x0.tolist(), "trim_u0": u0.tolist(), "surfaces": list(sc.plant.surfaces),
              "trim_residual": float(tp.residual), "Az_C": np.ravel(lin.Az_C).tolist(),
              "Az_D_surfaces": np.ravel(np.asarray(lin.Az_D)[:, s_idx]).tolist(),
              "az_output": sc.plant.az_output, "uncertainty": unc.as_dict(),
              "eta0_deg": sc.plant.eta0_deg, "etadot0_deg_s": sc.plant.etadot0_deg_s},
    )
