"""JSBSim scenarios (``[plant] kind = "jsbsim"``): TOML files loaded into a frozen record.

Schema (signals are JSBSim properties; commands are deviations from the trim in property
units; envelope limits are absolute)::

    name = "jsbsim-f16-pitch"; description = "..."; t_final = 30.0; seed = 1; log_dt = 0.05
    [plant]      kind = "jsbsim"; aircraft = "f16"; altitude_ft = 10000.0; speed_kt = 400.0
                 axis = "longitudinal"; track = ["attitude/theta-rad"]; measure = [...]
                 rate_hz = 120.0            (JSBSim and controller rate)
                 reference_units = false    (design plant's states in reference magnitudes)
    [actuators]  order = 0 | 1 | 2; tau = 0.05 (s, order 1); omega_n = 30.0 (rad/s),
                 zeta = 0.7 (order 2); max_deflection_deg = 25.0   (our actuator in front of
                 the surface properties, the design plant's stated one: order 1 the lag
                 tau delta' = uc - delta, order 2 (6.45)
                 delta'' = omega_n^2 (uc - delta) - 2 zeta omega_n delta'; exact steps)
    [commands]   shaping_tau = 0.5
      [commands."attitude/theta-rad"] initial = 0.0; steps = [[2.0, 0.0349], ...]
    [envelope]   "aero/alpha-deg" = [-10.0, 25.0]          (run stops outside)
    [design.<kind>] ...; [controller] gamma = ...          (as for linear plants)
    [[failures.effectiveness]] surface = "elevator"; scale = 0.5; start = 0.0
    [[failures.stuck]]         surface = "aileron"; value_deg = 2.0; start = 5.0
    [failures.mass]  weight_lb = 1000.0; shift_in = 5.0   (point mass placed so that the CG
                     moves shift_in aft, +x of JSBSim's structural frame, and shift_y_in to
                     the right; 0: added at the CG); start = 0.0
    [sensors.bias]   "velocities/q-rad_sec" = 0.005
    [sensors.noise]  "velocities/q-rad_sec" = 0.001        (white, std per step, seeded)
    [turbulence]     severity = 3; windspeed_20ft_kt = 30.0   (JSBSim's Milspec model, turb-type 3)

Examples
--------
>>> sc = load_jsbsim_scenario("jsbsim-f16-pitch")
>>> sc.aircraft, sc.rate_hz, sc.tracked
('f16', 120.0, ('attitude/theta-rad',))
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from vfa.sim.scenarios.scenario import CommandChannel, CommandSpec, ScenarioError

from .fdm import DEFAULT_RATE_HZ
from .linearize import AXES

__all__ = ["JSBSimScenario", "Failure", "load_jsbsim_scenario", "is_jsbsim_scenario",
           "jsbsim_scenario_names", "parse_jsbsim_scenario"]

_TOP = {"name", "description", "t_final", "seed", "log_dt", "plant", "actuators", "commands",
        "envelope", "design", "controller", "failures", "sensors", "turbulence"}
_PLANT = {"kind", "aircraft", "altitude_ft", "speed_kt", "axis", "track", "measure", "rate_hz",
          "reference_units"}


@dataclass(frozen=True)
class Failure:
    """One failure: ``effectiveness`` (``scale``), ``stuck`` (``value_deg``) of a surface."""

    kind: str
    surface: str
    value: float
    start: float = 0.0


@dataclass(frozen=True)
class JSBSimScenario:
    """A JSBSim closed-loop case (module docstring)."""

    name: str
    t_final: float
    aircraft: str
    altitude_ft: float
    speed_kt: float
    commands: CommandSpec
    axis: str = "longitudinal"
    track: tuple[str, ...] = ()
    measure: tuple[str, ...] = ()
    rate_hz: float = DEFAULT_RATE_HZ
    description: str = ""
    seed: int = 1
    log_dt: float = 0.05
    actuator_order: int = 0
    actuator_tau: float = 0.05
    actuator_omega_n: float = 30.0
    actuator_zeta: float = 0.7
    reference_units: bool = False
    max_deflection_deg: float = math.inf
    envelope: tuple[tuple[str, float, float], ...] = ()
    design: tuple[tuple[str, Any], ...] = ()
    controller: tuple[tuple[str, Any], ...] = ()
    failures: tuple[Failure, ...] = ()
    mass_lb: float = 0.0
    mass_shift_in: float = 0.0
    mass_shift_y_in: float = 0.0
    mass_start: float = 0.0
    sensor_bias: tuple[tuple[str, float], ...] = ()
    sensor_noise: tuple[tuple[str, float], ...] = ()
    turbulence_severity: int = 0
    turbulence_w20_kt: float = 0.0
    source: str = ""

    @property
    def tracked(self) -> tuple[str, ...]:
        """Tracked outputs (the axis default unless ``track`` is given)."""
        return self.track or AXES[self.axis].tracked

    @property
    def measured(self) -> tuple[str, ...]:
        """Measured outputs ``y_p``."""
        return self.measure or AXES[self.axis].measured

    @property
    def dt(self) -> float:
        """JSBSim (and controller) step (s)."""
        return 1.0 / self.rate_hz

    def replace(self, **changes: Any) -> JSBSimScenario:
        """Copy with fields changed."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """JSON-ready dict (run ``meta``)."""
        d = dataclasses.asdict(self)
        d["max_deflection_deg"] = None if math.isinf(self.max_deflection_deg) else \
            self.max_deflection_deg
        return d


def _table(d: Any, where: str, allowed: set[str] | None = None) -> dict:
    if not isinstance(d, dict):
        raise ScenarioError(f"[{where}] must be a table")
    if allowed is not None:
        bad = sorted(set(d) - allowed)
        if bad:
            raise ScenarioError(f"[{where}] has unknown key(s) {bad}; allowed: {sorted(allowed)}")
    return d


def _num(d: dict, key: str, where: str, default: float | None = None) -> float:
    if key not in d:
        if default is None:
            raise ScenarioError(f"[{where}].{key} is required")
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"[{where}].{key} must be a finite number, got {v!r}")
    return float(v)


def _names(v: Any, where: str) -> tuple[str, ...]:
    if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
        raise ScenarioError(f"{where} must be a list of property names")
    return tuple(v)


def _failures(d: Any) -> tuple[tuple[Failure, ...], dict]:
    d = _table(d, "failures", {"effectiveness", "stuck", "mass"})
    out = []
    for kind, key in (("effectiveness", "scale"), ("stuck", "value_deg")):
        rows = d.get(kind, [])
        if not isinstance(rows, list):
            raise ScenarioError(f"[[failures.{kind}]] must be an array of tables")
        for row in rows:
            row = _table(row, f"failures.{kind}", {"surface", key, "start"})
            if not isinstance(row.get("surface"), str):
                raise ScenarioError(f"[[failures.{kind}]].surface must be a surface name")
            val = _num(row, key, f"failures.{kind}")
            if kind == "effectiveness" and not 0.0 <= val <= 2.0:
                raise ScenarioError(f"[[failures.effectiveness]].scale must be in [0, 2], got "
                                    f"{val}")
            out.append(Failure(kind, row["surface"], val, _num(row, "start", kind, 0.0)))
    mass = _table(d.get("mass", {}), "failures.mass", {"weight_lb", "shift_in", "shift_y_in",
                                                        "start"})
    m = {}
    if mass:
        m = {"mass_lb": _num(mass, "weight_lb", "failures.mass"),
             "mass_shift_in": _num(mass, "shift_in", "failures.mass", 0.0),
             "mass_shift_y_in": _num(mass, "shift_y_in", "failures.mass", 0.0),
             "mass_start": _num(mass, "start", "failures.mass", 0.0)}
        if m["mass_lb"] <= 0:
            raise ScenarioError("[failures.mass].weight_lb must be > 0")
    return tuple(out), m


def parse_jsbsim_scenario(data: dict, source: str = "<dict>") -> JSBSimScenario:
    """Validated record from a parsed TOML dict (module docstring)."""
    top = _table(data, "top level", _TOP)
    for req in ("name", "t_final", "plant", "commands"):
        if req not in top:
            raise ScenarioError(f"scenario {source}: required key {req!r} is missing")
    pl = _table(top["plant"], "plant", _PLANT)
    if pl.get("kind") != "jsbsim":
        raise ScenarioError(f"[plant].kind must be 'jsbsim', got {pl.get('kind')!r}")
    if not isinstance(pl.get("aircraft"), str):
        raise ScenarioError("[plant].aircraft must be a JSBSim aircraft name")
    axis = pl.get("axis", "longitudinal")
    if axis not in AXES:
        raise ScenarioError(f"[plant].axis must be one of {list(AXES)}, got {axis!r}")
    kw: dict[str, Any] = {
        "name": str(top["name"]), "t_final": _num(top, "t_final", "top level"),
        "aircraft": pl["aircraft"], "altitude_ft": _num(pl, "altitude_ft", "plant"),
        "speed_kt": _num(pl, "speed_kt", "plant"), "axis": axis,
        "track": _names(pl.get("track", []), "[plant].track"),
        "measure": _names(pl.get("measure", []), "[plant].measure"),
        "rate_hz": _num(pl, "rate_hz", "plant", DEFAULT_RATE_HZ),
        "description": str(top.get("description", "")), "seed": int(top.get("seed", 1)),
        "log_dt": _num(top, "log_dt", "top level", 0.05), "source": source}
    if kw["t_final"] <= 0 or kw["rate_hz"] <= 0:
        raise ScenarioError("t_final and [plant].rate_hz must be > 0")
    ref = pl.get("reference_units", False)
    if not isinstance(ref, bool):
        raise ScenarioError("[plant].reference_units must be true or false")
    kw["reference_units"] = ref
    act = _table(top.get("actuators", {}), "actuators",
                 {"order", "tau", "omega_n", "zeta", "max_deflection_deg"})
    kw["actuator_order"] = int(act.get("order", 0))
    if kw["actuator_order"] not in (0, 1, 2):
        raise ScenarioError("[actuators].order must be 0, 1 or 2")
    kw["actuator_tau"] = _num(act, "tau", "actuators", 0.05)
    kw["actuator_omega_n"] = _num(act, "omega_n", "actuators", 30.0)
    kw["actuator_zeta"] = _num(act, "zeta", "actuators", 0.7)
    if min(kw["actuator_tau"], kw["actuator_omega_n"], kw["actuator_zeta"]) <= 0:
        raise ScenarioError("[actuators] tau, omega_n and zeta must be > 0")
    if {"omega_n", "zeta"} & set(act) and kw["actuator_order"] != 2 or \
            "tau" in act and kw["actuator_order"] != 1:
        raise ScenarioError("[actuators]: tau belongs to order 1, omega_n and zeta to order 2")
    kw["max_deflection_deg"] = _num(act, "max_deflection_deg", "actuators", math.inf)
    cmd = _table(top["commands"], "commands")
    tracked = kw["track"] or AXES[axis].tracked
    chans = []
    for z in tracked:
        ch = _table(cmd.get(z, {}), f"commands.{z}", {"initial", "steps"})
        steps = ch.get("steps", [])
        if not isinstance(steps, list) or not all(isinstance(s, list) and len(s) == 2
                                                  for s in steps):
            raise ScenarioError(f"[commands.{z!r}].steps must be [[t, value], ...]")
        chans.append((z, CommandChannel(_num(ch, "initial", z, 0.0),
                                        tuple((float(a), float(b)) for a, b in steps))))
    extra = sorted(set(cmd) - set(tracked) - {"shaping_tau"})
    if extra:
        raise ScenarioError(f"[commands] names {extra}, which are not tracked {list(tracked)}")
    kw["commands"] = CommandSpec(tuple(chans), _num(cmd, "shaping_tau", "commands", 0.0))
    env = []
    for k, v in _table(top.get("envelope", {}), "envelope").items():
        if not (isinstance(v, list) and len(v) == 2 and v[0] < v[1]):
            raise ScenarioError(f"[envelope].{k!r} must be [low, high] with low < high")
        env.append((k, float(v[0]), float(v[1])))
    kw["envelope"] = tuple(env)
    kw["design"] = tuple(_table(top.get("design", {}), "design").items())
    kw["controller"] = tuple(_table(top.get("controller", {}), "controller").items())
    kw["failures"], mass = _failures(top.get("failures", {}))
    kw.update(mass)
    sens = _table(top.get("sensors", {}), "sensors", {"bias", "noise"})
    for key in ("bias", "noise"):
        vals = _table(sens.get(key, {}), f"sensors.{key}")
        kw[f"sensor_{key}"] = tuple((k, _num(vals, k, f"sensors.{key}")) for k in vals)
    turb = _table(top.get("turbulence", {}), "turbulence", {"severity", "windspeed_20ft_kt"})
    if turb:
        kw["turbulence_severity"] = int(_num(turb, "severity", "turbulence"))
        kw["turbulence_w20_kt"] = _num(turb, "windspeed_20ft_kt", "turbulence")
    return JSBSimScenario(**kw)


def _shipped() -> Path:
    return Path(str(resources.files("vfa.sim.jsbsim") / "scenarios"))


def jsbsim_scenario_names() -> tuple[str, ...]:
    """Names of the shipped JSBSim scenarios."""
    return tuple(sorted(p.stem for p in _shipped().glob("*.toml")))


def _path(name_or_path: str) -> Path | None:
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.is_file():
        return p
    shipped = _shipped() / f"{name_or_path}.toml"
    return shipped if shipped.is_file() else None


def is_jsbsim_scenario(name_or_path: str) -> bool:
    """Whether ``name_or_path`` is a shipped JSBSim scenario or a TOML file with
    ``[plant] kind = "jsbsim"``."""
    p = _path(name_or_path)
    if p is None:
        return False
    try:
        data = tomllib.loads(p.read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return False
    plant = data.get("plant")
    return isinstance(plant, dict) and plant.get("kind") == "jsbsim"


def load_jsbsim_scenario(name_or_path: str) -> JSBSimScenario:
    """Load a shipped JSBSim scenario by name or a TOML file by path."""
    p = _path(name_or_path)
    if p is None:
        raise ScenarioError(f"no JSBSim scenario {name_or_path!r} (shipped: "
                            f"{list(jsbsim_scenario_names())})")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: invalid TOML ({exc})") from None
    return parse_jsbsim_scenario(data, str(p))
