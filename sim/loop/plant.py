"""The plant side of the closed loop, defined once in CasADi: true plant + actuators +
uncertainty + measurements, with the scenario's numbers as run parameters ``p``.

Two plant kinds (``[plant] kind``):

* ``"nonlinear"``: the nonlinear 3-wing VFA of ``vfa.model`` in **absolute** variables
  ``x = [V, alpha, h, theta, q, eta, etadot]``, started at the reference trim (``eta0``,
  ``etadot0``; V0 = 30 ft/s, h0 = 40,000 ft). Thrust and the other surfaces stay at their trim
  values; the controller channels ``(u_e, u_a)`` drive the model inputs ``[plant].surfaces``
  (default ``d_ao, d_ec``: the thesis' (2.12) columns, see the model spec) through the true
  actuators, and the surfaces see the uncertainty of (2.10)/(5.1):
  ``U_s = U_s0 + Lambda* (delta + Theta*^T (x_p - x_p0))``. Measurements
  ``y = [q - q0, eta - eta0, A_z]`` with ``A_z`` the thesis' linear output at the reference
  trim on the effective surfaces (``az_output = "linear"``, (5.3)) or the model's normal
  acceleration minus its trim value (``"nonlinear"``); the scheduling variable is the
  measured absolute dihedral.
* ``"linear"``: any plant of the class (2.2) from a PLANT.json in the augmented form (4.5)
  (``A, B, C, Bz, Cz, Dz``; the integral errors are the last ``d`` states, which the
  controller integrates): ``x_p' = A_p x_p + B_p s``, ``s = Lambda* (delta + Theta*^T x_p)``,
  ``y = [C_p x_p; z]``, ``z = C_pz x_p + D_pz s``, in deviation variables. (4.44) is the
  shipped file ``controller/plant_data/thesis_4_43.json`` with the scenario's Lambda*, Theta*.
* ``"random"``: a random plant of the class (2.2) (:mod:`.random_plant`), simulated as the
  ``"linear"`` kind: its airframe with the scenario's true actuators in front and the draw's
  true Lambda*, Theta* (unless ``[uncertainty]`` gives them).

Sensors (``[sensors]``, nonlinear VFA; :mod:`vfa.controller.plants.sensors`): order 1 puts a
first-order lag on the named measured outputs; the sensor states ``<y>_s`` are plant-side
states integrated with the plant (after the actuator states), the law sees them (then noise
and sines are added), the tracked ``z`` of the metrics stays the true output.

Everything that varies between scenarios of one structure (trim, Lambda*, Theta*, actuator
constants, the A_z row, envelope limits) is a run parameter, so the compiled backend reuses
one library; what changes the expression graph is the :meth:`PlantModel.structure`.

**Trim offsets (decision).** The controller sees deviations from the *reference trim* (the
scenario's initial point): ``y``, ``z`` and ``u`` are deviations; gain-scheduled laws get the
measured absolute dihedral as ``sched`` and the integral action absorbs the change of trim
deflection between dihedrals.

Examples
--------
>>> from vfa.sim.scenarios.scenario import load_scenario
>>> p = build_plant(load_scenario("fig4-5b"))
>>> p.y_names, p.n_x
(('q', 'Az'), 5)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import casadi as ca
import numpy as np
from vfa.controller.plants.actuated import ActuatorModel
from vfa.controller.plants.plant import Plant, tracked_names
from vfa.controller.plants.plant import load_plant_file as load_plant
from vfa.controller.plants.sensors import SensorModel, sensor_params
from vfa.model import (
    DISTURBANCE_NAMES,
    INPUT_NAMES,
    STATE_NAMES,
    build_model,
    linearize,
    trim,
)
from vfa.model.layout import Layout
from vfa.model.lazy import lazy_property
from vfa.model.sxlock import sx_locked
from vfa.sim.scenarios.actuators import actuator_model, actuator_parameters
from vfa.sim.scenarios.envelope import Envelope, envelope_for
from vfa.sim.scenarios.random_plant import random_plant, true_uncertainty
from vfa.sim.scenarios.scenario import Scenario, ScenarioError

__all__ = ["PlantModel", "VFAPlantModel", "LinearPlantModel", "SimPlant", "build_plant",
           "plant_model", "reference_trim", "load_plant_file", "V0_DEFAULT", "H0_DEFAULT"]

V0_DEFAULT, H0_DEFAULT = 30.0, 40_000.0


@cache
def _model(variant: str):
    return build_model(variant)


class PlantModel:
    """Symbolic plant side (subclasses define the plant equations).

    Subclasses set ``m``, ``y_names``, ``z_names``, ``u_names``, ``plant_states``,
    ``disturbance_names``, ``actuator`` (an :class:`ActuatorModel`), ``theta_states`` and
    implement :meth:`_structure`, :meth:`_plant_params`, :meth:`surfaces`, :meth:`outputs`,
    :meth:`dynamics`, :meth:`schedule` and :meth:`envelope_values`.
    """

    m: int
    y_names: tuple[str, ...]
    z_names: tuple[str, ...]
    u_names: tuple[str, ...]
    plant_states: tuple[str, ...]
    disturbance_names: tuple[str, ...] = ()
    actuator: ActuatorModel
    theta_states: tuple[str, ...]
    envelope: Envelope
    #: The true sensors (:class:`SensorModel`; order 0 = none, the default).
    sensor: SensorModel = SensorModel()

    # -- layouts --------------------------------------------------------------------------
    @property
    def state_names(self) -> tuple[str, ...]:
        """Plant states followed by the actuator states (and the sensor states)."""
        return tuple(self.plant_states) + self.actuator.state_names() + self.sensor.state_names()

    @property
    def state_layout(self) -> Layout:
        """Plant-side states: plant ``x``, actuators ``xa`` (sensors ``xs`` when present)."""
        blocks = [("x", len(self.plant_states)), ("xa", self.actuator.n_states)]
        if self.sensor.n_states:
            blocks.append(("xs", self.sensor.n_states))
        return Layout.of(blocks)

    @property
    def exo_layout(self) -> Layout:
        """Signals sampled at the RK4 stage times."""
        return Layout.of([("z_cmd", len(self.z_names)), ("sine_in", self.m),
                          ("sine_out", len(self.y_names)), ("gust", len(self.disturbance_names))])

    @property
    def noise_layout(self) -> Layout:
        """Signals held over each step (white noise)."""
        return Layout.of([("noise_in", self.m), ("noise_out", len(self.y_names))])

    @lazy_property
    def param_layout(self) -> Layout:
        """Run parameters: the plant's, the uncertainty, the actuators, the envelope."""
        k = len(self.envelope.names)
        return Layout.of([*self._plant_params(), ("Lambda", (self.m, self.m)),
                          ("ThetaT", (self.m, len(self.theta_states))),
                          *self.actuator.param_blocks(), *self.sensor.param_blocks(),
                          ("env_lo", k), ("env_hi", k)])

    def structure(self) -> dict:
        """What is compiled into the expression graph (the codegen cache key; ``sensor``
        only when there are sensor dynamics)."""
        sen = {"sensor": self.sensor.structure()} if self.sensor.order else {}
        return {**self._structure(), "actuator": self.actuator.structure(), **sen,
                "theta_states": list(self.theta_states), "envelope": list(self.envelope.names)}

    # -- the equations ----------------------------------------------------------------------
    def command(self, u, exo: dict, noise: dict):
        """Command reaching the actuators: ``u + w_in + s_in``."""
        return u + noise["noise_in"] + exo["sine_in"]

    def deflection(self, X: dict, u, exo: dict, noise: dict, par: dict):
        """The actuators' deflections ``delta`` (deviations; order 0: the limited command)."""
        return self.actuator.deflection(X["xa"], self.command(u, exo, noise), self.trim(par))

    def effective(self, X: dict, u, exo: dict, noise: dict, par: dict):
        """Effective surface deviations ``Lambda* (delta + Theta*^T dx_p)`` (2.10)/(5.1)."""
        x = X["x"]
        delta = self.deflection(X, u, exo, noise, par)
        dx = ca.vertcat(*[self.deviation(x, par, s) for s in self.theta_states])
        return ca.mtimes(par["Lambda"], delta + ca.mtimes(par["ThetaT"], dx))

    def _sensed(self, X: dict, y_true):
        """What the sensors deliver for the true outputs ``y_true`` (the sensor states on
        the lagged outputs, ``y_true`` elsewhere)."""
        if not self.sensor.n_states:
            return y_true
        rows = {y: k for k, y in enumerate(self.sensor.outputs)}
        out = self.sensor.output(X["xs"], y_true)
        return ca.vertcat(*[out[rows[y]] if y in rows else y_true[i]
                            for i, y in enumerate(self.y_names)])

    def _sensor_input(self, y_true):
        """The true outputs the sensors see (rows ``sensor.outputs`` of ``y_true``)."""
        return ca.vertcat(*[y_true[self.y_names.index(y)] for y in self.sensor.outputs])

    def measurements(self, X: dict, u, exo: dict, noise: dict, par: dict) -> dict:
        """``y`` (measured: through the sensors, then noise and sine), ``y_true``, ``z_true``
        (the true tracked outputs), ``sched``, ``surf`` at one stage."""
        eff = self.effective(X, u, exo, noise, par)
        y_true = self.outputs(X, eff, exo, par)
        y = self._sensed(X, y_true) + noise["noise_out"] + exo["sine_out"]
        iz = [self.y_names.index(z) for z in self.z_names]
        return {"y": y, "y_true": y_true, "z_true": y_true[iz], "sched": self.schedule(y, par),
                "surf": self.surfaces(eff, par)}

    def rhs(self, X: dict, u, exo: dict, noise: dict, par: dict):
        """``d[x; xa]/dt`` and the actuator rates for the controller command ``u``."""
        eff = self.effective(X, u, exo, noise, par)
        u_c = self.command(u, exo, noise)
        xa = X["xa"]
        xdot = ca.vertcat(self.dynamics(X["x"], eff, exo, par),
                          self.actuator.rhs(xa, u_c, self.trim(par), par))
        if self.sensor.n_states:
            y_true = self.outputs(X, eff, exo, par)
            xdot = ca.vertcat(xdot, self.sensor.rhs(X["xs"], self._sensor_input(y_true), par))
        return xdot, self.actuator.rate(xa, u_c, self.trim(par), par)

    def trim(self, par: dict):
        """Absolute trim deflections of the controlled surfaces (magnitude limits)."""
        return ca.DM.zeros(self.m, 1)


@dataclass(frozen=True)
class VFAPlantModel(PlantModel):
    """The nonlinear 3-wing VFA (module docstring)."""

    variant: str
    surfaces_: tuple[str, ...]
    theta_states: tuple[str, ...]
    az_output: str
    actuator: ActuatorModel
    envelope: Envelope
    m: int = 2
    y_names: tuple[str, ...] = ("q", "eta", "Az")
    z_names: tuple[str, ...] = ("eta", "Az")
    u_names: tuple[str, ...] = ("u_e", "u_a")
    plant_states: tuple[str, ...] = tuple(STATE_NAMES)
    disturbance_names: tuple[str, ...] = tuple(DISTURBANCE_NAMES)
    output_is_angle: tuple[bool, ...] = (True, True, False)
    input_is_angle: bool = True
    sensor: SensorModel = SensorModel()

    def _structure(self) -> dict:
        return {"plant": "nonlinear", "variant": self.variant, "surfaces": list(self.surfaces_),
                "az_output": self.az_output}

    def _plant_params(self) -> list:
        return [("x0", len(STATE_NAMES)), ("u0", len(INPUT_NAMES)), ("Az_C", len(STATE_NAMES)),
                ("Az_D", len(INPUT_NAMES)), ("a_z0", 1)]

    def deviation(self, x, par, name: str):
        i = STATE_NAMES.index(name)
        return x[i] - par["x0"][i]

    def trim(self, par: dict):
        return ca.vertcat(*[par["u0"][INPUT_NAMES.index(s)] for s in self.surfaces_])

    def model_input(self, eff, par):
        """Absolute model input ``U`` with the effective surface deviations added."""
        U = [par["u0"][i] for i in range(len(INPUT_NAMES))]
        for j, s in enumerate(self.surfaces_):
            k = INPUT_NAMES.index(s)
            U[k] = U[k] + eff[j]
        return ca.vertcat(*U)

    def outputs(self, X: dict, eff, exo: dict, par: dict):
        x = X["x"]
        U = self.model_input(eff, par)
        if self.az_output == "linear":
            az = ca.dot(par["Az_C"], x - par["x0"]) + ca.dot(par["Az_D"], U - par["u0"])
        else:
            az = _model(self.variant).accel(x, U, exo["gust"]) - par["a_z0"]
        return ca.vertcat(self.deviation(x, par, "q"), self.deviation(x, par, "eta"), az)

    def dynamics(self, x, eff, exo: dict, par: dict):
        return _model(self.variant).f(x, self.model_input(eff, par), exo["gust"])

    def surfaces(self, eff, par: dict):
        """Absolute effective deflections of the controlled surfaces (rad)."""
        return self.trim(par) + eff

    def schedule(self, y, par: dict):
        """Measured absolute dihedral."""
        return par["x0"][STATE_NAMES.index("eta")] + y[self.y_names.index("eta")]

    def envelope_values(self, X: dict, par: dict):
        x = X["x"]
        return ca.vertcat(*[x[STATE_NAMES.index(k)] for k in self.envelope.names])


@dataclass(frozen=True)
class LinearPlantModel(PlantModel):
    """A plant of the class (2.2) from a PLANT.json (module docstring); deviation variables.

    Attributes
    ----------
    A, B, Cy, Cz, Dz : tuple of tuples
        ``A_p, B_p``, measured ``C_p`` (``y_p = C_p x_p``), tracked ``z = C_pz x_p + D_pz s``.
    """

    A: tuple
    B: tuple
    Cy: tuple
    Cz: tuple
    Dz: tuple
    plant_states: tuple[str, ...]
    y_names: tuple[str, ...]
    z_names: tuple[str, ...]
    u_names: tuple[str, ...]
    theta_states: tuple[str, ...]
    actuator: ActuatorModel
    envelope: Envelope
    output_is_angle: tuple[bool, ...] = ()
    input_is_angle: tuple[bool, ...] = ()
    sched_state: str | None = None

    @property
    def m(self) -> int:  # type: ignore[override]
        return len(self.u_names)

    def _structure(self) -> dict:
        return {"plant": "linear", "A": self.A, "B": self.B, "Cy": self.Cy, "Cz": self.Cz,
                "Dz": self.Dz, "states": list(self.plant_states), "sched": self.sched_state}

    def _plant_params(self) -> list:
        return [("offset", len(self.plant_states)), ("sched0", 1)]

    def deviation(self, x, par, name: str):
        return x[self.plant_states.index(name)]

    def outputs(self, X: dict, eff, exo: dict, par: dict):
        x = X["x"]
        z = ca.mtimes(ca.DM(self.Cz), x) + ca.mtimes(ca.DM(self.Dz), eff)
        return ca.vertcat(ca.mtimes(ca.DM(self.Cy), x), z)

    def dynamics(self, x, eff, exo: dict, par: dict):
        return ca.mtimes(ca.DM(self.A), x) + ca.mtimes(ca.DM(self.B), eff)

    def surfaces(self, eff, par: dict):
        return eff

    def schedule(self, y, par: dict):
        """``sched0`` (linear plants are not gain-scheduled: fixed-gain laws ignore it)."""
        return par["sched0"]

    def envelope_values(self, X: dict, par: dict):
        x = X["x"]
        idx = [self.plant_states.index(k) for k in self.envelope.names]
        return ca.vertcat(*[par["offset"][i] + x[i] for i in idx])


# ------------------------------------------------------------------------------ scenario
def reference_trim(model: Any, eta0_deg: float, etadot0_deg_s: float = 0.0):
    """Reference trim and linearization of the nonlinear model (V0 = 30, h0 = 40,000 ft)."""
    tp = trim(model, V0=V0_DEFAULT, h0=H0_DEFAULT, eta0=math.radians(eta0_deg),
              etadot0=math.radians(etadot0_deg_s))
    return tp, linearize(model, tp)


def load_plant_file(sc: Scenario) -> Plant:
    """The linear-plant scenario's PLANT.json (``[plant] file``, read once per process)."""
    return _plant_file(sc.plant.file)


@cache
def _plant_file(path: str) -> Plant:
    return load_plant(path)


def plant_model(sc: Scenario) -> PlantModel:
    """The plant structure of a scenario (module docstring)."""
    if sc.plant.kind == "nonlinear":
        for s in sc.plant.surfaces:
            if s not in INPUT_NAMES:
                raise ScenarioError(f"[plant].surfaces: {s!r} is not a model input "
                                    f"{list(INPUT_NAMES)}")
        return VFAPlantModel(variant=sc.plant.variant, surfaces_=tuple(sc.plant.surfaces),
                             theta_states=tuple(sc.uncertainty.states),
                             az_output=sc.plant.az_output,
                             actuator=actuator_model(sc.actuators, 2),
                             envelope=envelope_for(sc, STATE_NAMES),
                             sensor=SensorModel(sc.sensors.order, tuple(sc.sensors.outputs))
                             if sc.sensors.order else SensorModel())
    P = random_plant(sc).design_plant(order=0) if sc.plant.kind == "random" else \
        load_plant_file(sc)
    return _linear_model(sc, P, actuator_model(sc.actuators, P.m))


def _tup(M) -> tuple:
    return tuple(tuple(float(v) for v in row) for row in np.atleast_2d(np.asarray(M)))


def _linear_model(sc: Scenario, P: Plant, act: ActuatorModel) -> LinearPlantModel:
    """Split an augmented (4.5) plant into the simulated ``x_p`` part (module docstring)."""
    if P.Bz is None or P.Cz is None:
        raise ScenarioError(f"{sc.plant.file}: the PLANT.json must be in the augmented form "
                            "(4.4)/(4.5) with Bz and Cz (the tracked outputs z and their "
                            "integral errors as the last d states)")
    d = P.Cz.shape[0]
    n, p = P.n - d, P.p - d
    Dz = P.Dz if P.Dz is not None else np.zeros((d, P.m))
    if not (np.array_equal(P.A[:, n:], np.zeros((P.n, d)))
            and np.array_equal(P.C[p:, n:], np.eye(d)) and not np.any(P.C[p:, :n])
            and not np.any(P.C[:p, n:])
            and np.array_equal(P.Bz, np.vstack([np.zeros((n, d)), -np.eye(d)]))
            and np.allclose(P.A[n:, :n], P.Cz[:, :n]) and np.allclose(P.B[n:], Dz)
            and not np.any(P.Cz[:, n:])):
        raise ScenarioError(f"{sc.plant.file}: the last d = {d} states must be the integral "
                            "errors w_z = int (z - z_cmd) of (4.4): A = [[A_p, 0], [C_pz, 0]], "
                            "B = [B_p; D_pz], C = [[C_p, 0], [0, I]], Bz = [0; -I], "
                            "Cz = [C_pz, 0], Dz = D_pz")
    states = tuple(P.state_names or [f"x{i}" for i in range(P.n)])[:n]
    outs = tuple(P.output_names or [f"y{i}" for i in range(P.p)])
    z_names = tracked_names(P)
    y_names = outs[:p] + z_names
    theta = tuple(sc.uncertainty.states) if sc.uncertainty.states else states
    missing = [s for s in theta if s not in states]
    if missing:
        raise ScenarioError(f"[uncertainty].Theta_states {missing} are not plant states "
                            f"{list(states)}")
    angle = set(sc.plant.angle_outputs)
    u_names = tuple(P.input_names or [f"u{i}" for i in range(P.m)])
    return LinearPlantModel(
        A=_tup(P.A[:n, :n]), B=_tup(P.B[:n]), Cy=_tup(P.C[:p, :n]), Cz=_tup(P.Cz[:, :n]),
        Dz=_tup(Dz), plant_states=states, y_names=y_names, z_names=z_names,
        u_names=u_names, theta_states=theta,
        actuator=act, envelope=envelope_for(sc, states),
        output_is_angle=tuple(s in angle for s in y_names),
        input_is_angle=tuple(u in sc.plant.angle_inputs for u in u_names))


def plant_parameters(pm: PlantModel, sc: Scenario, tp=None, lin=None) -> np.ndarray:
    """Numeric run-parameter vector ``p`` of scenario ``sc`` for the structure ``pm``
    (``tp, lin``: the reference trim and linearization of a nonlinear plant)."""
    lam, theta = true_uncertainty(sc)
    lam = np.eye(pm.m) if lam is None else lam
    if lam.shape == (1, 1) and pm.m > 1:
        lam = lam[0, 0] * np.eye(pm.m)
    theta = np.zeros((pm.m, len(pm.theta_states))) if theta is None else theta
    sen = ({f"sensor_{k}": v for k, v in
            sensor_params(sc.sensors.order, tau=sc.sensors.tau).items()}
           if pm.sensor.n_states else {})
    vals = {"Lambda": lam, "ThetaT": theta, **actuator_parameters(sc.actuators), **sen,
            "env_lo": pm.envelope.lo, "env_hi": pm.envelope.hi}
    if isinstance(pm, VFAPlantModel):
        vals.update(x0=tp.x0, u0=tp.u0, Az_C=np.ravel(lin.Az_C), Az_D=np.ravel(lin.Az_D),
                    a_z0=float(_model(pm.variant).accel(tp.x0, tp.u0,
                                                        np.zeros(len(DISTURBANCE_NAMES)))))
    else:
        vals.update(offset=[sc.plant.offsets.get(s, 0.0) for s in pm.plant_states],
                    sched0=math.radians(sc.plant.eta0_deg))
    return pm.param_layout.pack(vals)


@dataclass(frozen=True, eq=False)
class SimPlant:
    """A scenario's plant: the symbolic structure with its numbers (numeric view).

    Attributes
    ----------
    model : PlantModel
    p : ndarray
        Run parameters of the scenario.
    x0 : ndarray
        Initial (reference trim) plant + actuator (+ sensor) state.
    meta : dict
        Reference trim and plant description (JSON-ready).
    """

    model: PlantModel
    p: np.ndarray
    x0: np.ndarray
    meta: dict = field(default_factory=dict)

    # -- names and sizes ------------------------------------------------------------------
    @property
    def kind(self) -> str:
        return self.model.structure()["plant"]

    @property
    def state_names(self) -> tuple[str, ...]:
        return self.model.state_names

    @property
    def n_x(self) -> int:
        """Plant + actuator (+ sensor) states."""
        return len(self.model.state_names)

    @property
    def m(self) -> int:
        return self.model.m

    @property
    def n_d(self) -> int:
        return len(self.model.disturbance_names)

    @property
    def y_names(self) -> tuple[str, ...]:
        return self.model.y_names

    @property
    def z_names(self) -> tuple[str, ...]:
        return self.model.z_names

    @property
    def u_names(self) -> tuple[str, ...]:
        return self.model.u_names

    @property
    def z_index(self) -> tuple[int, ...]:
        return tuple(self.model.y_names.index(z) for z in self.model.z_names)

    @property
    def output_is_angle(self) -> tuple[bool, ...]:
        return self.model.output_is_angle

    @property
    def input_is_angle(self) -> tuple[bool, ...]:
        """Per input, whether it is an angle in rad (the VFA's surfaces; a linear plant's
        ``[plant] angle_inputs``)."""
        a = self.model.input_is_angle
        return tuple(a) if isinstance(a, tuple) else (bool(a),) * self.m

    @property
    def disturbance_names(self) -> tuple[str, ...]:
        return self.model.disturbance_names

    def index(self, name: str) -> int:
        """Position of state ``name``."""
        return self.state_names.index(name)

    @property
    def trim_deflections(self) -> np.ndarray:
        """Absolute trim deflections of the controlled surfaces (rad)."""
        par = self.model.param_layout.unpack(self.p)
        return np.array(ca.DM(self.model.trim({k: ca.DM(v) for k, v in par.items()}))).ravel()

    @property
    def eta_ref(self) -> float:
        """Scheduling variable at the reference point."""
        return float(self.g(self.x0, np.zeros(self.n_d))[3])

    # -- numeric functions of the one symbolic definition -----------------------------------
    @lazy_property
    @sx_locked
    def _functions(self):
        pm = self.model
        X = ca.SX.sym("x", self.n_x)
        u = ca.SX.sym("u", pm.m)
        d = ca.SX.sym("d", self.n_d)
        Xd = pm.state_layout.split(X)
        par = {k: ca.DM(v) if np.ndim(v) < 2 else ca.DM(v)
               for k, v in pm.param_layout.unpack(self.p).items()}
        zero = {k: ca.DM.zeros(*s) if len(s) == 2 else ca.DM.zeros(s[0] if s else 1, 1)
                for k, s in pm.exo_layout.shapes.items()}
        exo = {**zero, "gust": d}
        noise = {k: ca.DM.zeros(s[0], 1) for k, s in pm.noise_layout.shapes.items()}
        xdot, rate = pm.rhs(Xd, u, exo, noise, par)
        sig = pm.measurements(Xd, u, exo, noise, par)
        f = ca.Function("plant_f", [X, u, d], [xdot, rate], ["x", "u", "d"],
                        ["xdot", "delta_rate"])
        u0 = ca.DM.zeros(pm.m, 1)
        sig0 = pm.measurements(Xd, u0, exo, noise, par)
        g = ca.Function("plant_g", [X, d], [sig0["y"], pm.envelope_values(Xd, par),
                                            sig0["surf"], sig0["sched"]],
                        ["x", "d"], ["y", "env", "surf", "sched"])
        del sig
        return f, g

    @property
    def f(self) -> ca.Function:
        """``(xdot, delta_rate) = f(x, u, d)`` (no noise, no sinusoid)."""
        return self._functions[0]

    @property
    def g(self) -> ca.Function:
        """``(y, env, surf, sched) = g(x, d)`` at ``u = 0`` (measurements without a direct
        input dependence - the case of every plant with actuator states)."""
        return self._functions[1]


def build_plant(sc: Scenario, model: Any | None = None) -> SimPlant:
    """The scenario's plant (``model``: a prebuilt ``vfa.model`` model, nonlinear plant)."""
    pm = plant_model(sc)
    if isinstance(pm, VFAPlantModel):
        m = model if model is not None else _model(sc.plant.variant)
        tp, lin = reference_trim(m, sc.plant.eta0_deg, sc.plant.etadot0_deg_s)
        x0 = np.asarray(tp.x0, dtype=float).ravel()
        s_idx = [INPUT_NAMES.index(s) for s in sc.plant.surfaces]
        meta = {"plant": f"nonlinear 3-wing VFA, variant {sc.plant.variant!r}",
                "trim_x0": x0.tolist(), "trim_u0": np.ravel(tp.u0).tolist(),
                "surfaces": list(sc.plant.surfaces), "trim_residual": float(tp.residual),
                "Az_C": np.ravel(lin.Az_C).tolist(),
                "Az_D_surfaces": np.ravel(np.asarray(lin.Az_D)[:, s_idx]).tolist(),
                "az_output": sc.plant.az_output}
        p = plant_parameters(pm, sc, tp, lin)
    else:
        x0 = np.zeros(len(pm.plant_states))
        meta = {"plant": f"linear plant {sc.plant.file}", "A": pm.A, "B": pm.B, "Cy": pm.Cy,
                "Cz": pm.Cz, "Dz": pm.Dz}
        if sc.plant.kind == "random":
            meta.update(plant=f"random plant of the class (2.2), seed {sc.plant.seed}",
                        random_plant=random_plant(sc).to_dict())
        p = plant_parameters(pm, sc)
    meta.update(structure=pm.structure(), eta0_deg=sc.plant.eta0_deg,
                uncertainty={"Lambda": sc.uncertainty.Lambda, "Theta": sc.uncertainty.Theta,
                             "states": list(pm.theta_states)})
    return SimPlant(model=pm, p=p, x0=np.concatenate([x0, np.zeros(pm.actuator.n_states),
                                                      np.zeros(pm.sensor.n_states)]),
                    meta=meta)
