"""Trim and linearize a JSBSim aircraft's bare airframe into the plant record (4.5).

The linear model is the central-difference Jacobian of JSBSim's own state derivatives at the
trim: for every perturbed state or surface deflection, the flight state is written into
JSBSim's initial conditions and ``run_ic()`` evaluates every model without a time step (the
FCS, engine and other hidden states are held at trim); the derivatives are JSBSim's
``accelerations/{u,v,w}dot``, ``accelerations/{p,q,r}dot``, ``velocities/{phi,theta}dot``, the
outputs any JSBSim property. States and inputs are JSBSim properties (body velocities and
rates, Euler angles; the surface positions ``fcs/*-pos-rad`` of :mod:`.fdm`), every signal is
a deviation from the trim. An axis selects states, inputs and the default measured and
tracked outputs (:data:`AXES`); tracked outputs may have a direct term (``accelerations/Nz``
on the elevator), measured ones may not (the class (2.2): ``y = C x``). The tracked outputs'
integral errors are appended (form (4.5),
:func:`vfa.controller.plants.plant.augment_integral_error`, or
:func:`vfa.controller.plants.actuated.actuated_plant` with a stated actuator order in front).

Examples
--------
>>> lin = linearize("f16", 10000.0, 400.0, axis="longitudinal")  # doctest: +SKIP
>>> lin.plant.state_names  # doctest: +SKIP
('velocities/u-fps', 'velocities/w-fps', 'velocities/q-rad_sec', 'attitude/theta-rad',
 'w_attitude/theta-rad')
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from vfa.controller.plants.actuated import actuated_plant
from vfa.controller.plants.plant import Plant
from vfa.model.provenance import code_version, content_hash, write_json_atomic

from .fdm import (
    FDM,
    JSBSIM_ROOT,
    STATE_PROPERTIES,
    JSBSimError,
    Trim,
    open_fdm,
    restore_trim,
    set_state,
    set_surfaces,
    trim_fdm,
)

__all__ = ["AXES", "Axis", "Linearization", "linearize", "derivatives", "set_point",
           "write_plant", "table_ranges", "check_tables", "fcs_path", "check_fcs_static",
           "reference_scale", "DERIVATIVE_OF", "PILOT_COMMANDS", "STATE_REFERENCE"]

#: JSBSim's derivative property of every flight state.
DERIVATIVE_OF = {
    "velocities/u-fps": "accelerations/udot-ft_sec2",
    "velocities/v-fps": "accelerations/vdot-ft_sec2",
    "velocities/w-fps": "accelerations/wdot-ft_sec2",
    "velocities/p-rad_sec": "accelerations/pdot-rad_sec2",
    "velocities/q-rad_sec": "accelerations/qdot-rad_sec2",
    "velocities/r-rad_sec": "accelerations/rdot-rad_sec2",
    "attitude/phi-rad": "velocities/phidot-rad_sec",
    "attitude/theta-rad": "velocities/thetadot-rad_sec",
    "attitude/psi-rad": "velocities/psidot-rad_sec",
    "position/h-sl-ft": "velocities/h-dot-fps",
}
#: Central-difference steps (property units) of the states and of the surfaces (rad).
STEP = {"velocities/u-fps": 0.5, "velocities/v-fps": 0.5, "velocities/w-fps": 0.5,
        "position/h-sl-ft": 1.0}
DEFAULT_STEP = 1e-3
#: The pilot command of every surface (the inputs with ``--with-fcs``, normalised -1..1).
PILOT_COMMANDS = {"elevator": "fcs/elevator-cmd-norm", "aileron": "fcs/aileron-cmd-norm",
                  "rudder": "fcs/rudder-cmd-norm"}
#: Reference magnitudes of the states (``reference_units``): body velocities fps, rates
#: rad/s, angles rad; a stated actuator's deflection 0.1 rad and its rate 3 rad/s. The
#: integral errors ``w_<z>`` keep their units (reference 1): the law's form (4.4) needs
#: ``C = [[C_p, 0], [0, I_d]]``.
STATE_REFERENCE = {"velocities/u-fps": 10.0, "velocities/v-fps": 10.0,
                   "velocities/w-fps": 10.0, "velocities/p-rad_sec": 0.1,
                   "velocities/q-rad_sec": 0.1, "velocities/r-rad_sec": 0.1,
                   "attitude/phi-rad": 0.05, "attitude/theta-rad": 0.05, "actuator": 0.1,
                   "actuator-rate": 3.0}
#: Evaluations of the FCS fixed point (:func:`set_point`) before giving up.
FIXED_POINT_ITERATIONS = 50
#: FCS components with a state of their own (JSBSim keeps it internally).
STATEFUL_COMPONENTS = ("lag_filter", "lead_lag_filter", "second_order_filter",
                       "washout_filter", "integrator", "actuator", "sensor")


@dataclass(frozen=True)
class Axis:
    """States, surfaces and default outputs of one axis."""

    states: tuple[str, ...]
    surfaces: tuple[str, ...]
    measured: tuple[str, ...]
    tracked: tuple[str, ...]


#: The axes of ``vfa jsbsim linearize --axis``.
AXES = {
    "longitudinal": Axis(("velocities/u-fps", "velocities/w-fps", "velocities/q-rad_sec",
                          "attitude/theta-rad"), ("elevator",),
                         ("velocities/q-rad_sec",), ("attitude/theta-rad",)),
    "lateral": Axis(("velocities/v-fps", "velocities/p-rad_sec", "velocities/r-rad_sec",
                     "attitude/phi-rad"), ("aileron", "rudder"),
                    ("velocities/p-rad_sec", "velocities/r-rad_sec"),
                    ("attitude/phi-rad", "aero/beta-rad")),
    "full": Axis(("velocities/u-fps", "velocities/v-fps", "velocities/w-fps",
                  "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec",
                  "attitude/phi-rad", "attitude/theta-rad"), ("elevator", "aileron", "rudder"),
                 ("velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec"),
                 ("attitude/theta-rad", "attitude/phi-rad", "aero/beta-rad")),
}
#: Table variables whose range bounds the flight condition (outside: refused).
TABLE_VARIABLES = ("aero/alpha-rad", "aero/alpha-deg", "aero/beta-rad", "velocities/mach")


@dataclass(frozen=True, eq=False)
class Linearization:
    """A trimmed, linearized bare airframe and its plant record.

    Attributes
    ----------
    plant : Plant
        Augmented form (4.5); names are JSBSim properties (``w_<z>`` the integral errors).
    trim : Trim
    axis : str
    A, B : ndarray
        Airframe Jacobians (axis states, surfaces).
    C, D : ndarray
        Jacobians of the outputs (measured then tracked).
    states, inputs, measured, tracked : tuple of str
    config : dict
        The options it was made with (provenance).
    """

    plant: Plant
    trim: Trim
    axis: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    measured: tuple[str, ...]
    tracked: tuple[str, ...]
    surfaces: tuple[str, ...]
    config: dict = field(default_factory=dict)

    def meta(self) -> dict:
        """``meta`` of PLANT.json: config, code version, the trim and the JSBSim names."""
        body = {"trim": self.trim.to_json(), "axis": self.axis, "states": list(self.states),
                "inputs": list(self.inputs), "surfaces": list(self.surfaces),
                "measured": list(self.measured), "tracked": list(self.tracked)}
        return {"config": self.config, "code_version": dict(code_version("vfa.sim")),
                "jsbsim": body}


def set_point(fdm: FDM, trim: Trim, dx: dict, du: dict, *, with_fcs: bool = False) -> None:
    """Put ``fdm`` at the trim plus the state deviations ``dx`` (property -> value) and the
    input deviations ``du`` and evaluate every model without a time step (``run_ic()``).

    Bare airframe (``with_fcs=False``): ``du`` maps surface names to rad. With the FCS:
    ``du`` maps the pilot command properties (:data:`PILOT_COMMANDS`) to their deviations,
    the aircraft's FCS drives the surfaces, and JSBSim's trim status is on during the
    evaluation so its rate-limited ``kinematic`` components reach their input (JSBSim's trim
    mode; they are rate limits, no linear state); ``run_ic()`` is repeated until the surfaces
    stop changing, because the FCS reads the accelerations (``n-pilot-z``) of the previous
    evaluation (a fixed point, the algebraic loop of the continuous-time model).
    JSBSim can then be stepped from this point (``fdm.exec.run()``).
    """
    state = {s: trim.properties[s] + dx.get(s, 0.0) for s in STATE_PROPERTIES}
    set_state(fdm, state)
    if not with_fcs:
        set_surfaces(fdm, {k: v + du.get(k, 0.0) for k, v in trim.surfaces.items()})
        fdm.exec.run_ic()
        return
    fdm["vfa/bare"] = 0.0
    for cmd in PILOT_COMMANDS.values():
        if cmd in trim.properties:
            fdm[cmd] = trim.properties[cmd] + du.get(cmd, 0.0)
    fdm.exec.set_trim_status(True)
    try:
        last = None
        for _ in range(FIXED_POINT_ITERATIONS):
            fdm.exec.run_ic()
            now = [fdm[s.prop] for s in fdm.surfaces]
            if last is not None and max(abs(a - b) for a, b in zip(now, last, strict=True)) \
                    <= 1e-15:
                return
            last = now
    finally:
        fdm.exec.set_trim_status(False)
    raise JSBSimError(f"{fdm.aircraft} with its FCS: the surfaces did not converge in "
                      f"{FIXED_POINT_ITERATIONS} evaluations (an algebraic loop through "
                      "the FCS that does not contract)")


def derivatives(fdm: FDM, trim: Trim, dx: dict, du: dict, outputs: tuple[str, ...], *,
                with_fcs: bool = False) -> tuple[dict, dict]:
    """JSBSim's state derivatives and ``outputs`` at the point of :func:`set_point`."""
    set_point(fdm, trim, dx, du, with_fcs=with_fcs)
    return ({s: fdm[d] for s, d in DERIVATIVE_OF.items()}, {y: fdm[y] for y in outputs})


def _jacobians(fdm: FDM, trim: Trim, states, surfaces, outputs, with_fcs=False):
    n, m, p = len(states), len(surfaces), len(outputs)
    A, B = np.zeros((n, n)), np.zeros((n, m))
    C, D = np.zeros((p, n)), np.zeros((p, m))
    cols = [("x", s, STEP.get(s, DEFAULT_STEP)) for s in states] + \
        [("u", s, DEFAULT_STEP) for s in surfaces]
    for j, (kind, name, h) in enumerate(cols):
        res = []
        for sign in (1.0, -1.0):
            dx, du = ({name: sign * h}, {}) if kind == "x" else ({}, {name: sign * h})
            res.append(derivatives(fdm, trim, dx, du, outputs, with_fcs=with_fcs))
        fdot = np.array([(res[0][0][s] - res[1][0][s]) / (2 * h) for s in states])
        ydot = np.array([(res[0][1][y] - res[1][1][y]) / (2 * h) for y in outputs])
        if kind == "x":
            A[:, j], C[:, j] = fdot, ydot
        else:
            B[:, j - n], D[:, j - n] = fdot, ydot
    restore_trim(fdm, trim)
    return A, B, C, D


def table_ranges(aircraft: str) -> dict[str, tuple[float, float]]:
    """Per table variable of :data:`TABLE_VARIABLES`: the widest breakpoint range over the
    aircraft's aerodynamic tables (a variable no table uses is absent)."""
    root = ET.parse(JSBSIM_ROOT / "aircraft" / aircraft / f"{aircraft}.xml").getroot()
    aero = root.find("aerodynamics")
    out: dict[str, list[float]] = {}
    for table in (aero.iter("table") if aero is not None else ()):
        ivars = {(iv.get("lookup") or "row"): (iv.text or "").strip()
                 for iv in table.findall("independentVar")}
        for data in table.findall("tableData"):
            rows = [r.split() for r in (data.text or "").strip().splitlines() if r.split()]
            if not rows:
                continue
            pts = {}
            if "column" in ivars:
                pts[ivars["column"]] = [float(v) for v in rows[0]]
                pts[ivars.get("row", "")] = [float(r[0]) for r in rows[1:]]
            else:
                pts[ivars.get("row", "")] = [float(r[0]) for r in rows]
            if "table" in ivars and data.get("breakPoint") is not None:
                pts.setdefault(ivars["table"], []).append(float(data.get("breakPoint")))
            for var, vals in pts.items():
                if var in TABLE_VARIABLES and vals:
                    lo, hi = out.get(var, [math.inf, -math.inf])
                    out[var] = [min(lo, min(vals)), max(hi, max(vals))]
    return {k: (v[0], v[1]) for k, v in out.items()}


def check_tables(trim: Trim) -> None:
    """Refuse a trim whose alpha, beta or Mach lies outside the aerodynamic tables' range
    (JSBSim clamps table lookups silently)."""
    ranges = table_ranges(trim.aircraft)
    values = {"aero/alpha-rad": trim.properties.get("aero/alpha-rad"),
              "aero/alpha-deg": trim.properties.get("aero/alpha-deg"),
              "aero/beta-rad": trim.properties.get("aero/beta-rad"),
              "velocities/mach": trim.properties.get("velocities/mach")}
    for var, (lo, hi) in ranges.items():
        v = values.get(var)
        if v is not None and not (lo - 1e-9 <= v <= hi + 1e-9):
            raise JSBSimError(f"{trim.aircraft} at {trim.altitude_ft:g} ft, {trim.speed_kt:g} "
                              f"kt: flight condition outside the model's tables ({var} = "
                              f"{v:.4g} not in [{lo:g}, {hi:g}])")


def _fcs_property(comp: ET.Element) -> str:
    name = comp.get("name", "")
    return name if "/" in name else "fcs/" + name.strip().lower().replace(" ", "-")


def _referenced(comp: ET.Element) -> set[str]:
    """Every property name ``comp`` reads (inputs, switch values and tests, function and
    table variables, triggers)."""
    out = set()
    for el in comp.iter():
        words = [el.get("value", "")] + ((el.text or "").split() if el is not comp else [])
        for w in words:
            w = w.lstrip("-")
            if "/" in w:
                out.add(w)
    return out


def fcs_path(aircraft: str, props: tuple[str, ...]) -> list[ET.Element]:
    """The FCS components of ``aircraft``'s file that ``props`` (surface positions) depend
    on, directly or through other components (the aircraft's own file; its ``<system>``
    files are not read)."""
    root = ET.parse(JSBSIM_ROOT / "aircraft" / aircraft / f"{aircraft}.xml").getroot()
    writers: dict[str, list[ET.Element]] = {}
    for sec in [*root.findall("flight_control"), *root.findall("system"),
                *root.findall("autopilot")]:
        for ch in sec.iter("channel"):
            for comp in ch:
                targets = {_fcs_property(comp)} | {(o.text or "").strip()
                                                   for o in comp.findall("output")}
                for t in targets:
                    writers.setdefault(t, []).append(comp)
    seen: list[ET.Element] = []
    todo = list(props)
    done: set[str] = set()
    while todo:
        prop = todo.pop()
        if prop in done:
            continue
        done.add(prop)
        for comp in writers.get(prop, []):
            if comp not in seen:
                seen.append(comp)
                todo.extend(_referenced(comp))
    return seen


def check_fcs_static(fdm: FDM, surfaces: tuple[str, ...]) -> None:
    """Refuse ``--with-fcs`` when an FCS component on the path to ``surfaces`` has a state
    JSBSim keeps to itself (filters, integrators, lagged actuators or sensors, a PID whose
    integrator runs at this condition, a PID derivative term): the linear model could not
    hold it. Rate-limited ``kinematic`` components are rate limits (no linear state); a PID
    whose trigger is non-zero at the trim holds its integrator (JSBSim's wind-up
    inhibit)."""
    props = tuple(p for s in surfaces for p in (fdm.surface(s).prop, fdm.surface(s).mirror)
                  if p)
    for comp in fcs_path(fdm.aircraft, props):
        name = comp.get("name", "?")
        if comp.tag in STATEFUL_COMPONENTS and (comp.tag != "actuator" or
                                                comp.find("lag") is not None):
            raise JSBSimError(f"{fdm.aircraft} --with-fcs: FCS component {name} "
                              f"({comp.tag}) has a state JSBSim does not expose; use the "
                              "bare airframe")
        if comp.tag == "pid":
            def gain(tag: str, comp: ET.Element = comp) -> float:
                text = (comp.findtext(tag) or "0").strip()
                try:
                    return float(text)
                except ValueError:                  # a property
                    sign = -1.0 if text.startswith("-") else 1.0
                    return sign * fdm[text.lstrip("-")]
            trig = (comp.findtext("trigger") or "").strip()
            held = bool(trig) and abs(fdm[trig.lstrip("-")]) >= 1e-6
            if gain("kd") != 0.0:
                raise JSBSimError(f"{fdm.aircraft} --with-fcs: PID {name} has a derivative "
                                  f"term (kd = {gain('kd'):g}) evaluated from the previous "
                                  "frame, no state of the linear model; use the bare airframe")
            if gain("ki") != 0.0 and not held:
                raise JSBSimError(f"{fdm.aircraft} --with-fcs: PID {name} integrates at this "
                                  f"condition (ki = {gain('ki'):g}, trigger {trig or 'none'} "
                                  "= 0); its integrator is not modelled")


def reference_scale(state_names: tuple[str, ...]) -> np.ndarray:
    """The reference magnitude of every plant state (:data:`STATE_REFERENCE`; names as
    :func:`linearize` gives them: ``vfa/<surface>-actuator[-rate]``, ``w_<z>``).

    Examples
    --------
    >>> reference_scale(("velocities/u-fps", "vfa/elevator-actuator-rate",
    ...                  "w_attitude/theta-rad", "w_accelerations/Nz")).tolist()
    [10.0, 3.0, 1.0, 1.0]
    """
    out = []
    for name in state_names:
        if name.startswith("vfa/"):
            out.append(STATE_REFERENCE["actuator-rate" if name.endswith("-rate") else
                                       "actuator"])
        elif name.startswith("w_"):
            out.append(1.0)
        else:
            out.append(STATE_REFERENCE[name])
    return np.array(out, dtype=float)


def _in_reference_units(P: Plant) -> Plant:
    """``P`` with every state divided by its reference magnitude (a diagonal similarity:
    the same input-output map); names ``<name>/<reference>``."""
    ref = reference_scale(P.state_names)
    T, Ti = np.diag(ref), np.diag(1.0 / ref)
    kw = {"A": Ti @ P.A @ T, "B": Ti @ P.B, "C": P.C @ T,
          "state_names": tuple(f"{n}/{r:g}" for n, r in zip(P.state_names, ref, strict=True))}
    for key, left in (("Cz", False), ("Bz", True), ("B1", True)):
        M = getattr(P, key)
        if M is not None:
            kw[key] = Ti @ M if left else M @ T
    return Plant(**{**P.__dict__, **kw})


def linearize(aircraft: str, altitude_ft: float, speed_kt: float, *, axis: str = "longitudinal",
              track: tuple[str, ...] | None = None, measure: tuple[str, ...] | None = None,
              actuator_order: int = 0, actuator_tau: float = 0.05,
              actuator_omega_n: float = 30.0, actuator_zeta: float = 0.7,
              with_fcs: bool = False, reference_units: bool = False,
              fdm: FDM | None = None) -> Linearization:
    """Trim ``aircraft`` at ``altitude_ft`` / ``speed_kt`` (true airspeed) with JSBSim's own
    trim, linearize the bare airframe of ``axis`` (module docstring) and build the augmented
    plant with the integral errors of ``track`` (default: the axis' tracked outputs);
    ``actuator_order`` 1 puts a stated first-order actuator ``actuator_tau`` (s) in front of
    every surface (relative degree 2), 2 a second-order one ``actuator_omega_n`` (rad/s),
    ``actuator_zeta`` (relative degree 3, (6.45)). ``with_fcs``: the aircraft's FCS stays
    in the plant, the inputs are the pilot commands (:data:`PILOT_COMMANDS`), every FCS
    component on the surfaces' path must be static at the trim (:func:`check_fcs_static`).
    ``reference_units``: the plant record's states divided by :func:`reference_scale`
    (names ``<property>/<reference>``; the same input-output map, better conditioned: the
    default rd3 design certifies on the f16's order-2 plant only so). ``A``, ``B``, ``C``,
    ``D`` of the result stay in JSBSim's units.
    ``fdm``: an open model of the aircraft.

    Raises
    ------
    JSBSimError
        Unknown aircraft, axis or property; a trim JSBSim cannot find; a flight condition
        outside the aerodynamic tables; a measured output with a direct surface term; an
        FCS with a hidden state (``with_fcs``).
    """
    if axis not in AXES:
        raise JSBSimError(f"unknown axis {axis!r}; choose one of {list(AXES)}")
    if actuator_order not in (0, 1, 2):
        raise JSBSimError(f"actuator order must be 0 (surfaces as inputs), 1 or 2 (a stated "
                          f"first- or second-order actuator), got {actuator_order}")
    if with_fcs and actuator_order:
        raise JSBSimError("--with-fcs keeps the aircraft's own actuators (its FCS); a stated "
                          "actuator order applies to the bare airframe only")
    ax = AXES[axis]
    tracked = tuple(track) if track else ax.tracked
    measured = tuple(measure) if measure else ax.measured
    if fdm is None:
        fdm = open_fdm(aircraft)
    elif fdm.aircraft != aircraft:
        raise JSBSimError(f"the open model is {fdm.aircraft!r}, not {aircraft!r}")
    outputs = measured + tracked
    bad = [y for y in outputs if not fdm.has_property(y)]
    if bad:
        raise JSBSimError(f"{aircraft} has no propert(y/ies) {bad}")
    if len(set(tracked)) != len(tracked) or set(tracked) & set(measured):
        raise JSBSimError(f"tracked outputs {list(tracked)} must be distinct and not measured "
                          f"ones {list(measured)} (the tracked outputs are measured already)")
    surfaces = tuple(fdm.surface(s).name for s in ax.surfaces)
    trim = trim_fdm(fdm, altitude_ft, speed_kt)
    check_tables(trim)
    columns = surfaces
    if with_fcs:
        columns = tuple(PILOT_COMMANDS[s] for s in surfaces)
        missing = [c for c in columns if c not in trim.properties]
        if missing:
            raise JSBSimError(f"{aircraft} --with-fcs: no pilot command propert(y/ies) "
                              f"{missing}")
        check_fcs_static(fdm, surfaces)
    A, B, C, D = _jacobians(fdm, trim, ax.states, columns, outputs, with_fcs)
    pm = len(measured)
    scale = np.maximum(np.abs(C[:pm]).max(axis=1, keepdims=True), 1e-12)
    direct = np.abs(D[:pm]) / scale
    if pm and direct.max() > 1e-6:
        i, j = np.unravel_index(int(direct.argmax()), direct.shape)
        raise JSBSimError(f"measured output {measured[i]} depends directly on the "
                          f"{columns[j]} (D = {D[i, j]:.3g}): the class (2.2) needs y = C x; "
                          "track it instead (--track)")
    inputs = columns if with_fcs else tuple(fdm.surface(s).prop for s in surfaces)
    Dz = D[pm:]
    Dz = np.where(np.abs(Dz) > 1e-9 * max(np.abs(Dz).max(), 1e-300), Dz, 0.0)
    config = {"aircraft": aircraft, "altitude_ft": float(altitude_ft),
              "speed_kt": float(speed_kt), "axis": axis, "track": list(tracked),
              "measure": list(measured), "with_fcs": bool(with_fcs),
              "reference_units": bool(reference_units),
              "actuator_order": actuator_order,
              "actuator": {1: {"tau": float(actuator_tau)},
                           2: {"omega_n": float(actuator_omega_n),
                               "zeta": float(actuator_zeta)}}.get(actuator_order),
              "rate_hz": 1.0 / fdm.dt}
    params = {1: {"tau": actuator_tau},
              2: {"omega_n": actuator_omega_n, "zeta": actuator_zeta}}.get(actuator_order, {})
    plant = actuated_plant(A, B, C[:pm], C[pm:], Dz, order=actuator_order,
                           **params, state_names=ax.states, input_names=inputs,
                           output_names=measured, tracked_names=tracked,
                           name=f"JSBSim {aircraft} "
                                f"{'with its FCS' if with_fcs else 'bare airframe'}, "
                                f"{axis}, {altitude_ft:g} ft, "
                                f"{speed_kt:g} kt TAS")
    if actuator_order:
        blocks = ("actuator", "actuator-rate")[:actuator_order]
        names = ax.states + tuple(f"vfa/{s}-{b}" for b in blocks for s in surfaces) + \
            tuple(f"w_{z}" for z in tracked)
        plant = Plant(**{**plant.__dict__, "state_names": names})
    if reference_units:
        plant = _in_reference_units(plant)
    return Linearization(plant=plant, trim=trim, axis=axis, A=A, B=B, C=C, D=D,
                         states=ax.states, inputs=inputs, measured=measured, tracked=tracked,
                         surfaces=surfaces, config=config)


def write_plant(lin: Linearization, out: str | Path) -> Path:
    """``out/PLANT.json``: the plant record with ``meta`` (config, code version, trim, JSBSim
    names, content hash of the plant)."""
    body = lin.plant.to_dict()
    meta = lin.meta()
    meta["content_hash"] = content_hash(body)
    path = Path(out) / "PLANT.json"
    write_json_atomic(path, {**body, "meta": meta})
    return path

