"""The simulated plant as CasADi SX: nonlinear VFA + true actuators + uncertainty + signals.

An independent symbolic formulation of the simulator's plant side (``vfa.sim``), written
from the equations, for code generation:

* model: ``xdot = f(x, U, d)`` of :func:`vfa.model.build_model` (Gibson 45-46, the
  scenario's variant), ``x = [V, alpha, h, theta, q, eta, etadot]`` absolute;
* true actuators on the two design channels ``(u_e, u_a)`` (deviations ``delta`` from the
  trim deflection): first order ``delta_dot = sat_r((sat_m(u_c) - delta) / tau)`` or second
  order ``delta_dot = sat_r(v)``, ``v_dot = omega_n^2 (sat_m(u_c) - delta) - 2 zeta omega_n v``,
  with ``sat_m`` acting on the absolute deflection ``delta_0 + u_c``; ``u_c = u + w_in + s_in``
  (controller command plus input noise and input sinusoid);
* uncertainty (2.10)/(5.1): the model's surfaces ``surfaces`` are driven by
  ``U_s = U_0,s + Lambda* (delta + Theta*^T (x_p - x_p0))`` on the named ``Theta`` states;
* commands: exogenous signals ``z_cmd(t)`` in controller units (``[eta_cmd - eta0 (rad),
  A_z,cmd]``), sampled at the RK4 stage times by the caller (the shaped steps of
  ``vfa.sim.reference`` are closed-form functions of ``t``);
* measurements ``y = [q - q0, eta - eta0, A_z] + w_out + s_out`` (deviations from the
  reference trim), with ``A_z`` the thesis' linear output ``Az_C (x - x0) + Az_D (U - U0)``
  at the reference trim (``U - U0`` is the effective surface deviation) or the nonlinear
  normal acceleration minus its trim value; the scheduling variable is the measured absolute
  dihedral ``eta0 + y_eta``.

Numbers that vary between scenarios of one structure (trim, ``Lambda*``, ``Theta*``, actuator
constants, the ``A_z`` row) are run parameters ``p``; what changes
the expression graph (plant kind, variant, actuator order, limits, output kind, surfaces,
Theta states) is the *structure* (:meth:`PlantModel.structure`), which keys the build cache.

Examples
--------
>>> from vfa.sim.scenario import load_scenario  # doctest: +SKIP
>>> pm = plant_model(load_scenario("fig6-1b"))  # doctest: +SKIP
>>> pm.state_layout.names  # doctest: +SKIP
('x', 'xa')
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np
from vfa.model import DISTURBANCE_NAMES, INPUT_NAMES, STATE_NAMES, build_model

from .layout import Layout

#: Measured outputs (deviations) and the command channels the controller sees.
Y_NAMES: tuple[str, ...] = ("q", "eta", "Az")
Z_NAMES: tuple[str, ...] = ("eta", "Az")
#: Scenario command channels, same order as ``Z_NAMES``.
COMMAND_CHANNELS: tuple[str, ...] = ("eta_deg", "az")
#: Envelope limits in ``p["env"]`` (order of the C driver's check).
ENVELOPE_LIMITS: tuple[str, ...] = ("alpha_max", "eta_max", "q_max", "V_min", "V_max")
#: Which measured outputs are angle-valued (for the deg -> rad scaling of noise/sines).
Y_IS_ANGLE: tuple[bool, ...] = (True, True, False)


@cache
def _model(variant: str):
    return build_model(variant)


@dataclass(frozen=True)
class PlantModel:
    """Structure of the simulated plant and its symbolic pieces (see module docstring)."""

    variant: str
    order: int
    surfaces: tuple[str, ...]
    theta_states: tuple[str, ...]
    az_output: str
    max_deflection: float
    max_rate: float

    @property
    def m(self) -> int:
        """Number of design inputs (u_e, u_a)."""
        return len(self.surfaces)

    def structure(self) -> dict:
        """The scenario structure compiled into the expression graph (cache key)."""
        return {"plant": "nonlinear", "variant": self.variant, "order": self.order,
                "surfaces": list(self.surfaces), "theta_states": list(self.theta_states),
                "az_output": self.az_output, "max_deflection": _num(self.max_deflection),
                "max_rate": _num(self.max_rate)}

    @property
    def state_layout(self) -> Layout:
        """Plant-side states: model (absolute), actuators (deviations)."""
        return Layout.of([("x", len(STATE_NAMES)), ("xa", self.m * self.order)])

    @property
    def exo_layout(self) -> Layout:
        """Signals sampled at the RK4 stage times."""
        return Layout.of([("z_cmd", len(Z_NAMES)), ("sine_in", self.m),
                          ("sine_out", len(Y_NAMES)), ("gust", len(DISTURBANCE_NAMES))])

    @property
    def noise_layout(self) -> Layout:
        """Signals held over each step (white noise)."""
        return Layout.of([("noise_in", self.m), ("noise_out", len(Y_NAMES))])

    @property
    def param_layout(self) -> Layout:
        """Run parameters."""
        act = [("tau", 1)] if self.order == 1 else [("omega_n", 1), ("zeta", 1)]
        return Layout.of([
            ("x0", len(STATE_NAMES)), ("u0", len(INPUT_NAMES)), ("Lambda", (self.m, self.m)),
            ("ThetaT", (self.m, len(self.theta_states))), *act,
            ("Az_C", len(STATE_NAMES)), ("Az_D", len(INPUT_NAMES)), ("a_z0", 1),
            ("env", len(ENVELOPE_LIMITS)),
        ])

    # ------------------------------------------------------------------ symbolic pieces
    def surface_input(self, x, xa, par) -> ca.SX:
        """Model input ``U`` (absolute) with the uncertainty injected."""
        delta = xa[: self.m]
        idx = [STATE_NAMES.index(s) for s in self.theta_states]
        dx = ca.vertcat(*[x[i] - par["x0"][i] for i in idx])
        eff = ca.mtimes(par["Lambda"], delta + ca.mtimes(par["ThetaT"], dx))
        U = [par["u0"][i] for i in range(len(INPUT_NAMES))]
        for j, s in enumerate(self.surfaces):
            k = INPUT_NAMES.index(s)
            U[k] = U[k] + eff[j]
        return ca.vertcat(*U)

    def actuator_rhs(self, xa, u_c, par) -> ca.SX:
        """True actuator dynamics for the (noisy) command deviation ``u_c``."""
        trim = ca.vertcat(*[par["u0"][INPUT_NAMES.index(s)] for s in self.surfaces])
        return actuator_rhs(self, xa, u_c, trim, par)

    def measurements(self, X: dict, exo: dict, noise: dict, par: dict) -> dict:
        """Plant-side signals at one stage (see module docstring).

        Returns a dict with ``y`` (measured), ``y_true`` (noise-free), ``sched``, ``z_cmd``
        and ``U`` (absolute model input with the uncertainty injected).
        """
        x, xa = X["x"], X["xa"]
        U = self.surface_input(x, xa, par)
        d = exo["gust"]
        if self.az_output == "linear":
            az = ca.dot(par["Az_C"], x - par["x0"]) + ca.dot(par["Az_D"], U - par["u0"])
        else:
            az = _model(self.variant).accel(x, U, d) - par["a_z0"]
        ie, iq = STATE_NAMES.index("eta"), STATE_NAMES.index("q")
        y_clean = ca.vertcat(x[iq] - par["x0"][iq], x[ie] - par["x0"][ie], az)
        y = y_clean + noise["noise_out"] + exo["sine_out"]
        sched = par["x0"][ie] + y[Y_NAMES.index("eta")]
        surf = ca.vertcat(*[U[INPUT_NAMES.index(s)] for s in self.surfaces])
        z_true = y_clean[[Y_NAMES.index(z) for z in Z_NAMES]]
        return {"y": y, "y_true": y_clean, "z_true": z_true, "sched": sched,
                "z_cmd": exo["z_cmd"], "U": U, "surf": surf}

    def envelope(self, X: dict, par: dict) -> ca.SX:
        """``[V, alpha, q, eta]`` (absolute) for the simulator's envelope check."""
        x = X["x"]
        return ca.vertcat(*[x[STATE_NAMES.index(k)] for k in ("V", "alpha", "q", "eta")])

    @property
    def y_names(self) -> tuple[str, ...]:
        """Measured outputs."""
        return Y_NAMES

    @property
    def z_names(self) -> tuple[str, ...]:
        """Tracked outputs / commands."""
        return Z_NAMES

    def plant_rhs(self, X: dict, u, exo: dict, noise: dict, par: dict) -> ca.SX:
        """Plant-side state derivative for controller command ``u`` (deviation)."""
        x, xa = X["x"], X["xa"]
        U = self.surface_input(x, xa, par)
        xdot = _model(self.variant).f(x, U, exo["gust"])
        return ca.vertcat(xdot, self.actuator_rhs(xa, self.applied(u, exo, noise), par))

    def applied(self, u, exo: dict, noise: dict):
        """Command reaching the actuators: ``u + w_in + s_in``."""
        return u + noise["noise_in"] + exo["sine_in"]


def actuator_rhs(pm, xa, u_c, trim, par) -> ca.SX:
    """True actuators: first order ``sat_r((sat_m(u_c) - delta) / tau)`` or second order
    ``delta_dot = sat_r(v)``, ``v_dot = omega_n^2 (sat_m(u_c) - delta) - 2 zeta omega_n v``;
    ``sat_m`` limits the absolute deflection ``trim + u_c``."""
    if math.isfinite(pm.max_deflection):
        lim = pm.max_deflection
        u_c = ca.fmin(ca.fmax(u_c + trim, -lim), lim) - trim
    m = pm.m
    delta = xa[:m]

    def sat_rate(r):
        if not math.isfinite(pm.max_rate):
            return r
        return ca.fmin(ca.fmax(r, -pm.max_rate), pm.max_rate)

    if pm.order == 1:
        return sat_rate((u_c - delta) / par["tau"])
    v = xa[m:]
    w = par["omega_n"]
    return ca.vertcat(sat_rate(v), w * w * (u_c - delta) - 2.0 * par["zeta"] * w * v)


@dataclass(frozen=True)
class LinearPlantModel:
    """The chapter-4 linear plant (4.43)/(4.44) without its ``V_z`` row (the controller
    integrates ``A_z``), in deviation variables ``x_p = [alpha, q, eta, eta_dot]``:
    ``x_p_dot = A_p x_p + B_p s``, ``A_z = C_z x_p + D_z s`` with the effective surface
    ``s = Lambda* (delta + Theta*^T x_p)`` and the true actuator ``delta``; measurements
    ``y = [q, A_z]``; the envelope sees ``[V0, alpha0 + alpha, q, eta0 + eta]`` and the
    schedule the true dihedral ``eta0 + eta``."""

    A: tuple[tuple[float, ...], ...]
    B: tuple[tuple[float, ...], ...]
    Cz: tuple[tuple[float, ...], ...]
    Dz: tuple[tuple[float, ...], ...]
    state_names: tuple[str, ...]
    order: int
    theta_states: tuple[str, ...]
    max_deflection: float
    max_rate: float

    m: int = 1
    y_names: tuple[str, ...] = ("q", "Az")
    z_names: tuple[str, ...] = ("Az",)

    def structure(self) -> dict:
        """The scenario structure compiled into the expression graph (cache key)."""
        return {"plant": "linear-4.44", "A": self.A, "B": self.B, "Cz": self.Cz,
                "Dz": self.Dz, "states": list(self.state_names), "order": self.order,
                "theta_states": list(self.theta_states),
                "max_deflection": _num(self.max_deflection), "max_rate": _num(self.max_rate)}

    @property
    def state_layout(self) -> Layout:
        """Plant states (deviations), actuator states."""
        return Layout.of([("x", len(self.state_names)), ("xa", self.m * self.order)])

    @property
    def exo_layout(self) -> Layout:
        """Signals sampled at the RK4 stage times."""
        return Layout.of([("z_cmd", len(self.z_names)), ("sine_in", self.m),
                          ("sine_out", len(self.y_names)), ("gust", 0)])

    @property
    def noise_layout(self) -> Layout:
        """Signals held over each step."""
        return Layout.of([("noise_in", self.m), ("noise_out", len(self.y_names))])

    @property
    def param_layout(self) -> Layout:
        """Run parameters."""
        act = [("tau", 1)] if self.order == 1 else [("omega_n", 1), ("zeta", 1)]
        return Layout.of([("Lambda", (self.m, self.m)),
                          ("ThetaT", (self.m, len(self.theta_states))), *act,
                          ("ref", 4), ("env", len(ENVELOPE_LIMITS))])

    def _surf(self, x, xa, par):
        idx = [self.state_names.index(s) for s in self.theta_states]
        dx = ca.vertcat(*[x[i] for i in idx])
        return ca.mtimes(par["Lambda"], xa[: self.m] + ca.mtimes(par["ThetaT"], dx))

    def measurements(self, X: dict, exo: dict, noise: dict, par: dict) -> dict:
        """Plant-side signals at one stage (same keys as :meth:`PlantModel.measurements`)."""
        x, xa = X["x"], X["xa"]
        surf = self._surf(x, xa, par)
        az = ca.mtimes(ca.DM(self.Cz), x) + ca.mtimes(ca.DM(self.Dz), surf)
        y_clean = ca.vertcat(x[self.state_names.index("q")], az)
        y = y_clean + noise["noise_out"] + exo["sine_out"]
        eta_ref = par["ref"][3]
        sched = eta_ref + (self.envelope(X, par)[3] - eta_ref)
        return {"y": y, "y_true": y_clean, "z_true": az, "sched": sched,
                "z_cmd": exo["z_cmd"], "surf": surf}

    def envelope(self, X: dict, par: dict) -> ca.SX:
        """``[V0, alpha0 + alpha, q, eta0 + eta]``."""
        x, ref = X["x"], par["ref"]
        ix = self.state_names.index
        return ca.vertcat(ref[0], ref[1] + x[ix("alpha")], x[ix("q")], ref[2] + x[ix("eta")])

    def plant_rhs(self, X: dict, u, exo: dict, noise: dict, par: dict) -> ca.SX:
        """Plant-side state derivative for controller command ``u`` (deviation)."""
        x, xa = X["x"], X["xa"]
        xdot = ca.mtimes(ca.DM(self.A), x) + ca.mtimes(ca.DM(self.B), self._surf(x, xa, par))
        u_c = u + noise["noise_in"] + exo["sine_in"]
        return ca.vertcat(xdot, actuator_rhs(self, xa, u_c, ca.DM.zeros(self.m), par))


def _num(v: float):
    return v if math.isfinite(v) else None


def plant_model(scenario) -> PlantModel | LinearPlantModel:
    """The plant structure of a ``vfa.sim`` scenario (nonlinear or linear-4.44 plant).

    Raises
    ------
    ValueError
        For plant kinds the generated code does not cover.
    """
    pl = scenario.plant
    a = scenario.actuators
    lims = dict(
        max_deflection=math.radians(a.max_deflection_deg) if a.max_deflection_deg else math.inf,
        max_rate=math.radians(a.max_rate_deg_s) if a.max_rate_deg_s else math.inf)
    if pl.kind == "linear-4.44":
        return _linear_plant_model(scenario, lims)
    if pl.kind != "nonlinear":
        raise ValueError(f"the compiled backend has no formulation of plant kind {pl.kind!r} "
                         f"(scenario {scenario.name!r})")
    return PlantModel(
        variant=pl.variant, order=a.order, surfaces=tuple(pl.surfaces),
        theta_states=tuple(scenario.uncertainty.states), az_output=pl.az_output, **lims)


def _linear_plant_model(scenario, lims: dict) -> LinearPlantModel:
    from vfa.controller.plants import thesis_plant_4_43

    P = thesis_plant_4_43()
    keep = [i for i, n in enumerate(P.state_names) if n != "V_z"]
    names = tuple(P.state_names[i] for i in keep)
    theta = tuple("eta_dot" if n == "etadot" else n for n in scenario.uncertainty.states)
    missing = [n for n in theta if n not in names]
    if missing:
        raise ValueError(f"[uncertainty].Theta_states {missing} are not states {list(names)}")

    def tup(M):
        return tuple(tuple(float(v) for v in row) for row in np.atleast_2d(M))

    return LinearPlantModel(
        A=tup(P.A[np.ix_(keep, keep)]), B=tup(P.B[keep, :]), Cz=tup(P.Cz[:, keep]),
        Dz=tup(P.Dz), state_names=names, order=scenario.actuators.order, theta_states=theta,
        **lims)


#: Trim airspeed of the linear plant's envelope check (ft/s), as ``vfa.sim.plant``.
V0_LINEAR = 30.0


def plant_parameters(pm, scenario, trim_point, lin, envelope) -> np.ndarray:
    """Numeric run-parameter vector ``p`` for a scenario, its reference trim and
    linearization (nonlinear plant; ``None`` for the linear plant), and the envelope limits
    (values in the order of ``ENVELOPE_LIMITS``)."""
    if isinstance(pm, LinearPlantModel):
        u, a = scenario.uncertainty, scenario.actuators
        lam = np.eye(1) if u.Lambda is None else np.array(u.Lambda, dtype=float)
        theta = (np.zeros((1, len(pm.theta_states))) if u.Theta is None
                 else np.array(u.Theta, dtype=float))
        act = {"tau": a.tau} if pm.order == 1 else {"omega_n": a.omega_n, "zeta": a.zeta}
        eta0 = math.radians(scenario.plant.eta0_deg)
        return pm.param_layout.pack({
            "Lambda": lam, "ThetaT": theta, **act, "env": envelope,
            "ref": [V0_LINEAR, math.radians(scenario.plant.alpha0_deg), eta0, eta0]})
    u = scenario.uncertainty
    lam = np.eye(pm.m) if u.Lambda is None else np.array(u.Lambda, dtype=float)
    if lam.shape == (1, 1) and pm.m > 1:
        lam = lam[0, 0] * np.eye(pm.m)
    theta = (np.zeros((pm.m, len(pm.theta_states))) if u.Theta is None
             else np.array(u.Theta, dtype=float))
    a = scenario.actuators
    act = {"tau": a.tau} if pm.order == 1 else {"omega_n": a.omega_n, "zeta": a.zeta}
    return pm.param_layout.pack({
        "x0": trim_point.x0, "u0": trim_point.u0, "Lambda": lam, "ThetaT": theta, **act,
        "Az_C": np.ravel(lin.Az_C), "Az_D": np.ravel(lin.Az_D),
        "a_z0": float(_model(pm.variant).accel(trim_point.x0, trim_point.u0,
                                               np.zeros(len(DISTURBANCE_NAMES)))),
        "env": envelope,
    })
