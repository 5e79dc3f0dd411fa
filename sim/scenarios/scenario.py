"""Simulation scenarios: TOML data files loaded into frozen, validated records.

A scenario fixes everything a closed-loop run needs except the controller: the plant
(nonlinear 3-wing VFA or the linear uncertain plant (4.44)), the true uncertainty
:math:`\\Lambda^*, \\Theta_p^*` injected as in (2.10)/(5.1), the true actuators, the commands,
noise, sinusoidal disturbances, gusts, the time grid and the seed. The thesis cases live in
``sim/scenarios/*.toml`` (package data); users write their own with the same schema and pass
a path. The file format is declared in :mod:`vfa.sim.scenarios.scenario_schema` (keys, types,
shapes; ``vfa scenario --schema`` prints its JSON schema); the checks across keys and on the plant
file run on the record here (also for every ``replace``). Every violation raises
:class:`ScenarioError` (a ``ValueError``) naming the dotted path of the key.

Schema (all angles in the files are in degrees, as the thesis plots them)::

    name = "fig5-1b"                    # required
    description = "..."                 # optional free text
    figure = "5-1b"                     # optional thesis figure
    t_final = 600.0                     # s, required
    dt = 0.005                          # s, RK4 step (optional, default DEFAULT_DT)
    log_dt = 0.05                       # s, logging interval (multiple of dt)
    seed = 1
    [plant]   kind = "nonlinear" | "linear" | "random"; eta0_deg = 10.0
              variant = "thesis"; az_output = "linear" | "nonlinear"      (nonlinear plant)
              surfaces = ["d_ao", "d_ec"]          (model inputs driven by u_e, u_a)
              file = "PLANT.json"                  (linear plant: augmented form (4.5), path
                                                    relative to the scenario file)
              angle_outputs = ["q"]                (linear plant: outputs in rad or rad/s)
              angle_inputs = ["delta_e"]           (linear plant: inputs in rad; default none)
              offsets = {alpha_deg = 8.4426}       (linear plant: trim values of states, for
                                                    the envelope; "_deg": given in degrees)
              seed = 0; states = 4; inputs = 2; outputs = 3
                                                   (random plant of the class (2.2), drawn by
                                                    vfa.controller.plants.plant_families.
                                                    random_class_plant with the [actuators]
                                                    in front: relative degree order + 1;
                                                    true Lambda*, Theta* drawn with it unless
                                                    [uncertainty] gives them; tracked outputs
                                                    z0.. = the first `inputs` measurements)
    [uncertainty] Lambda = [[..]]  Theta = [[..]]   (rows = inputs, cols = Theta_states)
              Theta_states = ["V", "alpha", "theta", "q", "eta", "etadot"]  (linear: all)
    [actuators] order = 0 | 1 | 2 | 3; tau = 1.0 | omega_n = 1.0, zeta = 0.7 (rad/s, -)
              (order 3: all three, the lag tau in series with omega_n, zeta)
              max_deflection, max_rate             (optional saturation, in each input's
                                                    units and units/s)
              max_deflection_deg, max_rate_deg_s   (the same in deg, deg/s: only where every
                                                    input is an angle in rad - the VFA, or a
                                                    linear plant's angle_inputs)
              (table absent: linear plant none (order 0), VFA order 1, tau = 1 s;
               DEFAULT_ACTUATORS)
    [sensors]   order = 0 | 1; tau = 0.1 (s); outputs = ["q", "Az"]   (first-order lag on the
              measured outputs the law sees, vfa.controller.plants.sensors; default order 0 = none)
    [envelope] alpha_deg = [-30, 30]; q = [-1, 1, "rad/s"]   (linear plant: limits on the
                                                    states + offsets; VFA: fixed)
    [commands] shaping_tau = 1.0                    (first-order command prefilter, s; 0 = raw)
      [commands.eta_deg] initial = 10.0; steps = [[t, value], ...]   (VFA: absolute dihedral)
      [commands.az]      initial = 0.0;  steps = [[t, value], ...]   (VFA: ft/s^2)
      [commands.<z>]     ...           (linear plant: one per tracked output, plant units)
    [design.<kind>] Q = [...], R = 10.0, ...       (design parameters of a linear plant)
    [noise] input_std = 0.0; output_std = 0.0; unit = "deg" | "rad"
    [sine] amplitude = 0.2; frequency_rad_s = 2.0; inputs = true; outputs = true; unit = "deg"
    [[gusts]] channel = "w_g"; start = 100.0; duration = 10.0; amplitude = 1.0  (1-cos, ft/s)
    [controller] sigma = 0.001, ... (options passed to the controller factory)
    [sweep]   frequencies_rad_s = [...]; sigma = [0.0, 0.001]  (Fig. 6-7 sweep)
    [thesis]  outcome = { baseline = false, rd1 = true }       (what the thesis reports)

Examples
--------
>>> sc = load_scenario("fig5-1b")
>>> sc.plant.kind, sc.actuators.order, sc.actuators.tau
('nonlinear', 1, 2.0)
>>> sc.tracked
('eta_deg', 'az')
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from vfa.controller.errors import PlantError
from vfa.controller.plants.actuated import ACTUATOR_KINDS, ORDERS
from vfa.controller.plants.plant import Plant, load_plant_file, tracked_names
from vfa.controller.plants.sensors import (
    DEFAULT_SENSOR_OUTPUTS,
    NOMINAL_SENSOR_PARAMS,
    SENSOR_KINDS,
    SENSOR_ORDERS,
    check_sensor_outputs,
)
from vfa.sim.scenarios import parse_cache
from vfa.sim.scenarios.scenario_constants import (
    DEFAULT_DT,
    LINEAR_KINDS,
    PLANT_KINDS,
    THETA_STATES_DEFAULT,
    VFA_OUTPUTS,
    VFA_TRACKED,
)

__all__ = [
    "ScenarioError",
    "PlantSpec",
    "UncertaintySpec",
    "ActuatorSpec",
    "SensorSpec",
    "CommandChannel",
    "CommandSpec",
    "NoiseSpec",
    "SineSpec",
    "GustSpec",
    "Scenario",
    "load_scenario",
    "scenario_names",
    "parse_commands",
    "parse_scenario",
    "scenario_json_schema",
    "DEFAULT_DT",
    "PLANT_KINDS",
    "LINEAR_KINDS",
]


class ScenarioError(ValueError):
    """A scenario file is missing, unreadable or violates the schema (message names the key)."""


@dataclass(frozen=True)
class PlantSpec:
    """Which plant the simulator runs.

    Attributes
    ----------
    kind : {"nonlinear", "linear"}
    variant : str
        Model variant of ``vfa.model.build_model`` (nonlinear plant).
    eta0_deg, etadot0_deg_s : float
        Reference trim (initial condition; the controller sees deviations from it).
    az_output : {"linear", "nonlinear"}
        Tracked ``A_z``: the thesis' linear row at the reference trim or the model's
        nonlinear normal acceleration minus its trim value.
    surfaces : tuple of str
        Model inputs driven by the controller channels ``(u_e, u_a)``.
    file : str
        Linear plant: absolute path of its PLANT.json (augmented form (4.5)).
    angle_outputs : tuple of str
        Linear plant: measured outputs in rad or rad/s (the ``deg`` unit of noise and
        sinusoids applies to them).
    angle_inputs : tuple of str
        Linear plant: inputs in rad (the ``deg`` unit of noise, sinusoids and actuator limits
        applies to them; the others are in their own units either way).
    offsets : tuple of (str, float)
        Linear plant: trim values of states (plant units) added for the envelope check.
    seed, states, inputs, outputs : int
        Random plant: the generator's seed and sizes ``n_p, m, p``
        (:func:`vfa.controller.plants.plant_families.random_class_plant`).
    input_delay : float
        Pure delay (s) between the controller's command and the plant, a whole number of
        steps ``dt`` (:mod:`vfa.sim.loop.input_delay`); 0: none.
    """

    kind: str = "nonlinear"
    variant: str = "thesis"
    eta0_deg: float = 10.0
    etadot0_deg_s: float = 0.0
    az_output: str = "linear"
    surfaces: tuple[str, ...] = ("d_ao", "d_ec")
    file: str = ""
    angle_outputs: tuple[str, ...] = ()
    angle_inputs: tuple[str, ...] = ()
    offsets_: tuple[tuple[str, float], ...] = ()
    seed: int = 0
    states: int = 4
    inputs: int = 2
    outputs: int = 3
    input_delay: float = 0.0

    @property
    def offsets(self) -> dict[str, float]:
        """State name -> trim value (plant units)."""
        return dict(self.offsets_)


@dataclass(frozen=True)
class UncertaintySpec:
    """True effectiveness and state-dependent uncertainty (2.10)/(5.1).

    The surfaces are driven by ``Lambda (delta + Theta (x_p - x_p0))``; ``Theta`` has one
    row per input and one column per name in ``states`` (the printed :math:`\\Theta_p^{*}`
    after (5.31) is this 2 x 6 matrix).
    """

    Lambda: tuple[tuple[float, ...], ...] | None = None
    Theta: tuple[tuple[float, ...], ...] | None = None
    states: tuple[str, ...] = THETA_STATES_DEFAULT


@dataclass(frozen=True)
class ActuatorSpec:
    """True actuator dynamics (first order ``tau``, second order ``omega_n, zeta``, third order
    all three: :data:`vfa.controller.plants.actuated.ACTUATOR_KINDS`)."""

    order: int = 1
    tau: float = 1.0
    omega_n: float = 1.0
    zeta: float = 0.7
    max_deflection_deg: float | None = None
    max_rate_deg_s: float | None = None
    max_deflection: float | None = None
    max_rate: float | None = None


#: The actuators of a scenario without an ``[actuators]`` table, by plant kind: a linear
#: plant's file is the whole plant (no actuator in front); the VFA's surfaces have the nominal
#: first-order 1 s actuators of the thesis' design models ((5.2)/(5.31)).
DEFAULT_ACTUATORS = {"linear": ActuatorSpec(order=0), "nonlinear": ActuatorSpec(order=1, tau=1.0)}


@dataclass(frozen=True)
class SensorSpec:
    """True sensor dynamics (:data:`vfa.controller.plants.sensors.SENSOR_KINDS`): order 0 none
    (every scenario without a ``[sensors]`` table), 1 a first-order lag ``tau`` on the
    measured ``outputs``."""

    order: int = 0
    tau: float = NOMINAL_SENSOR_PARAMS["tau"]
    outputs: tuple[str, ...] = DEFAULT_SENSOR_OUTPUTS


@dataclass(frozen=True)
class CommandChannel:
    """Piecewise-constant command: ``initial`` then ``value`` from each step time on."""

    initial: float = 0.0
    steps: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class CommandSpec:
    """Commands of the tracked channels and their shaping filter."""

    channels: tuple[tuple[str, CommandChannel], ...] = ()
    shaping_tau: float = 0.0

    def channel(self, name: str) -> CommandChannel:
        """The command of channel ``name`` (KeyError when absent)."""
        for key, ch in self.channels:
            if key == name:
                return ch
        raise KeyError(name)


@dataclass(frozen=True)
class NoiseSpec:
    """Zero-mean white noise, sampled once per fixed step from the seeded Generator."""

    input_std: float = 0.0
    output_std: float = 0.0
    unit: str = "deg"


@dataclass(frozen=True)
class SineSpec:
    """Sinusoidal disturbance/noise ``amplitude sin(omega t)`` on inputs and/or outputs."""

    amplitude: float = 0.0
    frequency_rad_s: float = 1.0
    inputs: bool = True
    outputs: bool = True
    unit: str = "deg"


@dataclass(frozen=True)
class GustSpec:
    """A 1-cosine gust on a model disturbance channel (ft/s)."""

    channel: str = "w_g"
    start: float = 0.0
    duration: float = 1.0
    amplitude: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """One closed-loop simulation case (see the module docstring for the schema)."""

    name: str
    t_final: float
    plant: PlantSpec
    commands: CommandSpec
    description: str = ""
    figure: str = ""
    dt: float = DEFAULT_DT
    log_dt: float = 0.05
    seed: int = 1
    uncertainty: UncertaintySpec = field(default_factory=UncertaintySpec)
    actuators: ActuatorSpec = field(default_factory=ActuatorSpec)
    sensors: SensorSpec = field(default_factory=SensorSpec)
    noise: NoiseSpec = field(default_factory=NoiseSpec)
    sine: SineSpec = field(default_factory=SineSpec)
    gusts: tuple[GustSpec, ...] = ()
    envelope: tuple[tuple[str, tuple], ...] = ()
    controller: tuple[tuple[str, Any], ...] = ()
    design: tuple[tuple[str, Any], ...] = ()
    sweep: tuple[tuple[str, Any], ...] = ()
    thesis: tuple[tuple[str, Any], ...] = ()
    source: str = ""

    @property
    def tracked(self) -> tuple[str, ...]:
        """Command channels: ``eta_deg``, ``az`` (VFA) or a linear plant's tracked outputs."""
        if self.plant.kind == "nonlinear":
            return VFA_TRACKED
        if self.plant.kind == "random":
            return tuple(f"z{i}" for i in range(self.plant.inputs))
        try:
            return tracked_names(_plant_file(self.plant.file))
        except PlantError as exc:
            raise ScenarioError(f"[plant].file {self.plant.file}: {exc}") from None

    @property
    def design_params(self) -> dict[str, dict[str, Any]]:
        """``[design.<kind>]`` tables: design parameters per controller kind."""
        return {k: _thaw(v) for k, v in self.design}

    @property
    def controller_options(self) -> dict[str, Any]:
        """Options for the controller factory as a dict."""
        return dict(self.controller)

    @property
    def thesis_outcome(self) -> dict[str, bool]:
        """Per controller kind: does the thesis report success?"""
        return dict(dict(self.thesis).get("outcome", ()))

    def replace(self, **changes: Any) -> Scenario:
        """Copy with fields changed (e.g. ``t_final``, ``seed``, ``dt``), re-validated."""
        return _validated(dataclasses.replace(self, **changes))

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (for ``meta``), tuples as lists (no ``sensors`` entry without
        sensor dynamics: the records of the scenarios before sensors are unchanged)."""
        d = dataclasses.asdict(self)
        if self.sensors.order == 0:
            del d["sensors"]
        if not self.plant.input_delay:  # the records of undelayed runs are unchanged
            del d["plant"]["input_delay"]
        return _plain(d)


def _thaw(v: Any) -> Any:
    """Frozen ``(key, value)`` tuples back to dicts / lists."""
    if isinstance(v, tuple) and v and all(isinstance(x, tuple) and len(x) == 2
                                          and isinstance(x[0], str) for x in v):
        return {k: _thaw(x) for k, x in v}
    if isinstance(v, tuple):
        return [_thaw(x) for x in v]
    return v


@cache
def _plant_file(path: str) -> Plant:
    """The PLANT.json of a linear-plant scenario (read once per process and path)."""
    try:
        return load_plant_file(path)
    except PlantError as exc:
        raise ScenarioError(f"[plant].file: {exc}") from None


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


# ---------------------------------------------------------------------------------- parsing
def parse_scenario(data: dict[str, Any], source: str = "<dict>",
                   base_dir: str | Path | None = None) -> Scenario:
    """Build a validated :class:`Scenario` from a parsed TOML dict (``base_dir``: where a
    linear plant's relative ``file`` is looked up; default the current directory).

    Examples
    --------
    >>> sc = parse_scenario({"name": "x", "t_final": 5.0, "plant": {"kind": "nonlinear"},
    ...     "commands": {"az": {"steps": [[1.0, 1.0]]}, "eta_deg": {"initial": 10.0}}})
    >>> sc.commands.channel("az").steps
    ((1.0, 1.0),)
    """
    return scenario_from_document(validate_document(data, source), source, base_dir)


def validate_document(data: dict[str, Any], source: str = "<dict>") -> dict[str, Any]:
    """The parsed TOML dict checked against the declared schema
    (:func:`~vfa.sim.scenarios.scenario_schema.validate_scenario_file`, pydantic); a
    violation raises :class:`ScenarioError` naming ``source``."""
    from vfa.sim.scenarios.declared_schema import (
        FileSchemaError,  # pydantic: loaded when a file is validated
    )
    from vfa.sim.scenarios.scenario_schema import validate_scenario_file

    try:
        return validate_scenario_file(data)
    except FileSchemaError as exc:
        raise ScenarioError(f"scenario {source}: {exc}") from None


def scenario_from_document(top: dict[str, Any], source: str = "<dict>",
                           base_dir: str | Path | None = None) -> Scenario:
    """The :class:`Scenario` of a validated document (:func:`validate_document`)."""
    plant = _parse_plant(top["plant"], Path(base_dir) if base_dir else Path.cwd())
    sc = Scenario(
        name=top["name"], t_final=top["t_final"], plant=plant,
        commands=_command_spec(top["commands"]),
        description=top.get("description", ""), figure=top.get("figure", ""),
        dt=top.get("dt", DEFAULT_DT), log_dt=top.get("log_dt", 0.05),
        seed=top.get("seed", 1), uncertainty=_parse_uncertainty(top, plant),
        actuators=_parse_actuators(top.get("actuators"), plant.kind),
        sensors=_parse_sensors(top.get("sensors", {})),
        noise=NoiseSpec(**top.get("noise", {})), sine=SineSpec(**top.get("sine", {})),
        gusts=tuple(GustSpec(**g) for g in top.get("gusts", [])),
        envelope=tuple(top.get("envelope", {}).items()),
        controller=_frozen_items(top.get("controller", {})),
        design=_frozen_items(top.get("design", {})),
        sweep=_frozen_items(top.get("sweep", {})), thesis=_frozen_items(top.get("thesis", {})),
        source=source,
    )
    return _validated(sc)


def _parse_actuators(d: dict[str, Any] | None, plant_kind: str) -> ActuatorSpec:
    """The ``[actuators]`` table; absent: none for a linear plant (its file is the whole
    plant, order 0), the thesis' nominal first-order 1 s actuators for the VFA
    (:data:`DEFAULT_ACTUATORS`). ``metrics.json`` records the simulated actuators either way.

    Examples
    --------
    >>> _parse_actuators(None, "linear").order, _parse_actuators(None, "nonlinear").tau
    (0, 1.0)
    """
    if d is None:
        return DEFAULT_ACTUATORS.get(plant_kind, ActuatorSpec())
    return ActuatorSpec(**d)


def _parse_sensors(d: dict[str, Any]) -> SensorSpec:
    return SensorSpec(**{k: tuple(v) if k == "outputs" else v for k, v in d.items()})


def _deg_keys(d: dict[str, float]) -> tuple[tuple[str, float], ...]:
    """``{name: value, name_deg: value}`` -> ``((name, value_in_plant_units), ...)``."""
    return tuple((k[:-4], math.radians(v)) if k.endswith("_deg") else (k, v)
                 for k, v in d.items())


def parse_commands(table: dict[str, Any], source: str = "<dict>") -> CommandSpec:
    """A ``[commands]`` table on its own, checked against the declared schema (types and keys;
    which channels a plant needs is checked with the scenario it goes into, e.g. by
    :meth:`Scenario.replace`).

    Examples
    --------
    >>> parse_commands({"az": {"steps": [[1.0, 1.0]]}}).channel("az").steps
    ((1.0, 1.0),)
    """
    from vfa.sim.scenarios.declared_schema import FileSchemaError
    from vfa.sim.scenarios.scenario_schema import validate_scenario_file

    probe = {"name": "commands", "t_final": 1.0, "plant": {"kind": "nonlinear"},
             "commands": table}
    try:
        return _command_spec(validate_scenario_file(probe)["commands"])
    except FileSchemaError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def _command_spec(table: dict[str, Any]) -> CommandSpec:
    commands = dict(table)
    shaping = commands.pop("shaping_tau", 0.0)
    return CommandSpec(channels=tuple((k, CommandChannel(**ch)) for k, ch in commands.items()),
                       shaping_tau=shaping)


def _parse_plant(d: dict[str, Any], base_dir: Path) -> PlantSpec:
    plant_d = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
    if "offsets" in plant_d:
        plant_d["offsets_"] = _deg_keys(plant_d.pop("offsets"))
    if "file" in plant_d:
        plant_d["file"] = str((base_dir / plant_d["file"]).resolve())
    return PlantSpec(**plant_d)


def _parse_uncertainty(top: dict[str, Any], plant: PlantSpec) -> UncertaintySpec:
    unc_d = top.get("uncertainty", {})
    default_states = THETA_STATES_DEFAULT if plant.kind == "nonlinear" else ()
    return UncertaintySpec(Lambda=unc_d.get("Lambda"), Theta=unc_d.get("Theta"),
                           states=tuple(unc_d.get("Theta_states", default_states)))


def _frozen_items(d: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    def freeze(v: Any) -> Any:
        if isinstance(v, dict):
            return tuple((k, freeze(x)) for k, x in v.items())
        if isinstance(v, list):
            return tuple(freeze(x) for x in v)
        return v

    return tuple((k, freeze(v)) for k, v in d.items())


def _validated(sc: Scenario) -> Scenario:
    """Check cross-field conditions; raise ScenarioError naming the violated condition."""
    where = f"scenario {sc.name!r}"
    for check in (_check_plant, _check_time, _check_actuators, _check_sensors, _check_uncertainty,
                  _check_commands, _check_signals):
        check(sc, where)
    return sc


def _plant_m(sc: Scenario) -> int:
    if sc.plant.kind == "random":
        return sc.plant.inputs
    return 2 if sc.plant.kind == "nonlinear" else _plant_file(sc.plant.file).m


def _plant_states(sc: Scenario) -> tuple[str, ...]:
    """The simulated plant states of a linear or random plant (not the integral errors)."""
    if sc.plant.kind == "random":
        return tuple(f"x{i}" for i in range(sc.plant.states))
    plant = _plant_file(sc.plant.file)
    return tuple(plant.state_names or (f"x{i}" for i in range(plant.n)))[
        : plant.n - len(sc.tracked)]


def _check_random(sc: Scenario, where: str) -> None:
    pl = sc.plant
    if pl.file:
        raise ScenarioError(f"{where}: a random plant is drawn from [plant].seed and its sizes; "
                            "[plant].file is for linear plants")
    if pl.seed < 0:
        raise ScenarioError(f"{where}: [plant].seed must be >= 0, got {pl.seed}")
    if not 1 <= pl.inputs <= pl.outputs:
        raise ScenarioError(f"{where}: [plant] needs 1 <= inputs <= outputs (p >= m), got "
                            f"inputs = {pl.inputs}, outputs = {pl.outputs}")
    if not pl.inputs <= pl.states:
        raise ScenarioError(f"{where}: [plant] needs inputs <= states, got inputs = "
                            f"{pl.inputs}, states = {pl.states}")


def _check_plant(sc: Scenario, where: str) -> None:
    pl = sc.plant
    if pl.kind not in PLANT_KINDS:
        raise ScenarioError(f"{where}: [plant].kind must be one of {PLANT_KINDS}, got "
                            f"{pl.kind!r}")
    if pl.az_output not in ("linear", "nonlinear"):
        raise ScenarioError(f"{where}: [plant].az_output must be 'linear' or 'nonlinear'")
    if pl.kind == "nonlinear":
        if len(pl.surfaces) != 2:
            raise ScenarioError(f"{where}: [plant].surfaces must name 2 model inputs (u_e, u_a)")
        if pl.file or pl.angle_outputs or pl.angle_inputs or pl.offsets_ or sc.envelope:
            raise ScenarioError(f"{where}: [plant].file, angle_outputs, angle_inputs, offsets "
                                "and [envelope] are for linear plants (the VFA's envelope is "
                                "fixed, its inputs are surface angles)")
        return
    if pl.kind == "random":
        _check_random(sc, where)
    elif not pl.file:
        raise ScenarioError(f"{where}: a linear plant needs [plant].file = \"PLANT.json\"")
    states = _plant_states(sc)
    for name, _ in pl.offsets_:
        if name not in states:
            raise ScenarioError(f"{where}: [plant].offsets: {name!r} is not a simulated plant "
                                f"state {list(states)} (the integral errors are the "
                                "controller's)")
    for key, _ in sc.envelope:
        name = key[:-4] if key.endswith("_deg") else key
        if name not in states:
            raise ScenarioError(f"{where}: [envelope].{key}: {name!r} is not a simulated plant "
                                f"state {list(states)}")
    outs = (tuple(f"y{i}" for i in range(pl.outputs)) if pl.kind == "random" else
            tuple((p := _plant_file(pl.file)).output_names or ())[: p.p - len(sc.tracked)])
    for name in pl.angle_outputs:
        if name not in outs + sc.tracked:
            raise ScenarioError(f"{where}: [plant].angle_outputs: {name!r} is not a measured "
                                "output of the plant")
    if pl.kind == "random":
        inputs = tuple(f"u{i}" for i in range(pl.inputs))
    else:
        pf = _plant_file(pl.file)
        inputs = tuple(pf.input_names or (f"u{i}" for i in range(pf.m)))
    for name in pl.angle_inputs:
        if name not in inputs:
            raise ScenarioError(f"{where}: [plant].angle_inputs: {name!r} is not a plant input "
                                f"{list(inputs)}")
    not_angles = [u for u in inputs if u not in pl.angle_inputs]
    a = sc.actuators
    for lim, plain in (("max_deflection_deg", "max_deflection"), ("max_rate_deg_s", "max_rate")):
        if getattr(a, lim) is not None and not_angles:
            raise ScenarioError(
                f"{where}: [actuators].{lim}: input(s) {not_angles} of {Path(pl.file).name} "
                f"are not angles in rad; give the limit as [actuators].{plain} in the inputs' "
                "own units, or declare them in [plant].angle_inputs")


def _check_time(sc: Scenario, where: str) -> None:
    if not (sc.t_final > 0 and math.isfinite(sc.t_final)):
        raise ScenarioError(f"{where}: t_final must be positive and finite, got {sc.t_final}")
    if not (0 < sc.dt <= 0.1):
        raise ScenarioError(f"{where}: dt must be in (0, 0.1] s, got {sc.dt}")
    ratio = sc.log_dt / sc.dt
    if sc.log_dt < sc.dt or abs(ratio - round(ratio)) > 1e-9:
        raise ScenarioError(f"{where}: log_dt = {sc.log_dt} must be a positive multiple of "
                            f"dt = {sc.dt}")
    if sc.seed < 0:
        raise ScenarioError(f"{where}: seed must be >= 0")


def _check_actuators(sc: Scenario, where: str) -> None:
    a = sc.actuators
    if a.order not in ACTUATOR_KINDS:
        raise ScenarioError(f"{where}: [actuators].order must be one of {ORDERS}, got {a.order}")
    bad = [p for p in ACTUATOR_KINDS[a.order].params if not getattr(a, p) > 0]
    if bad:
        raise ScenarioError(f"{where}: [actuators].{' and '.join(bad)} must be > 0")
    for lim in ("max_deflection_deg", "max_rate_deg_s", "max_deflection", "max_rate"):
        v = getattr(a, lim)
        if v is not None and not v > 0:
            raise ScenarioError(f"{where}: [actuators].{lim} must be > 0")
    for plain, deg in (("max_deflection", "max_deflection_deg"), ("max_rate", "max_rate_deg_s")):
        if getattr(a, plain) is not None and getattr(a, deg) is not None:
            raise ScenarioError(f"{where}: [actuators] gives both {plain} and {deg}: one limit, "
                                "one unit")


def _check_sensors(sc: Scenario, where: str) -> None:
    s = sc.sensors
    if s.order not in SENSOR_KINDS:
        raise ScenarioError(f"{where}: [sensors].order must be one of {SENSOR_ORDERS}, "
                            f"got {s.order}")
    if s.order == 0:
        return
    if not (s.tau > 0 and math.isfinite(s.tau)):
        raise ScenarioError(f"{where}: [sensors].tau must be > 0 and finite, got {s.tau}")
    if sc.plant.kind != "nonlinear":
        raise ScenarioError(f"{where}: [sensors] is a model of the nonlinear VFA's measurements; "
                            "a linear plant's PLANT.json carries its own sensor states")
    try:
        check_sensor_outputs(s.outputs, VFA_OUTPUTS, _plant_m(sc))
    except PlantError as exc:
        raise ScenarioError(f"{where}: [sensors].outputs: {exc}") from None


def _check_uncertainty(sc: Scenario, where: str) -> None:
    m, u = _plant_m(sc), sc.uncertainty
    if u.Lambda is not None:
        shape = (len(u.Lambda), len(u.Lambda[0]))
        if shape != (m, m) and not (shape == (1, 1) and m > 1):  # scalar: lambda I
            raise ScenarioError(f"{where}: [uncertainty].Lambda must be {m} x {m}, got {shape}")
    if u.Theta is not None:
        states = u.states or _plant_states(sc)
        shape = (len(u.Theta), len(u.Theta[0]))
        if shape != (m, len(states)):
            raise ScenarioError(
                f"{where}: [uncertainty].Theta must be {m} x {len(states)} (inputs x "
                f"Theta_states {list(states)}), got {shape}")


def _check_commands(sc: Scenario, where: str) -> None:
    names = [k for k, _ in sc.commands.channels]
    for ch in sc.tracked:
        if ch not in names:
            raise ScenarioError(f"{where}: [commands.{ch}] is required (tracked outputs "
                                f"{list(sc.tracked)})")
    for ch in names:
        if ch not in sc.tracked:
            raise ScenarioError(f"{where}: [commands] has unknown channel {ch!r}; the plant "
                                f"tracks {list(sc.tracked)}")
    for key, ch in sc.commands.channels:
        times = [t for t, _ in ch.steps]
        if times != sorted(times) or any(t < 0 for t in times):
            raise ScenarioError(f"{where}: [commands.{key}].steps times must be >= 0 and sorted")
    if sc.commands.shaping_tau < 0:
        raise ScenarioError(f"{where}: [commands].shaping_tau must be >= 0")


def _check_signals(sc: Scenario, where: str) -> None:
    for sec in (sc.noise, sc.sine):
        if sec.unit not in ("deg", "rad"):
            raise ScenarioError(f"{where}: noise/sine unit must be 'deg' or 'rad'")
    if not (math.isfinite(sc.plant.input_delay) and sc.plant.input_delay >= 0):
        raise ScenarioError(f"{where}: [plant].input_delay must be a finite number of seconds "
                            f">= 0, got {sc.plant.input_delay!r}")
    if sc.noise.input_std < 0 or sc.noise.output_std < 0:
        raise ScenarioError(f"{where}: [noise] standard deviations must be >= 0")
    for g in sc.gusts:
        if g.channel not in ("u_g", "w_g") or g.duration <= 0:
            raise ScenarioError(f"{where}: gust channel must be 'u_g' or 'w_g' with duration > 0")
        if sc.plant.kind != "nonlinear":
            raise ScenarioError(f"{where}: gusts need the nonlinear plant")


def scenario_json_schema() -> dict[str, Any]:
    """The JSON schema of a scenario file, for editors (``vfa scenario --schema``): the
    declared tables of :mod:`vfa.sim.scenarios.scenario_schema` with the records' defaults.

    Examples
    --------
    >>> s = scenario_json_schema()
    >>> sorted(s["required"]), s["additionalProperties"]
    (['commands', 'name', 'plant', 't_final'], False)
    >>> s["$defs"]["PlantTable"]["properties"]["kind"]["default"]
    'nonlinear'
    """
    from vfa.sim.scenarios.scenario_schema import json_schema

    def defaults(cls: type) -> dict[str, Any]:
        return {f.name.rstrip("_"): f.default for f in dataclasses.fields(cls)
                if f.default is not dataclasses.MISSING}

    return json_schema({"": defaults(Scenario), "plant": defaults(PlantSpec),
                        "uncertainty": {"Theta_states": THETA_STATES_DEFAULT},
                        "actuators": defaults(ActuatorSpec), "sensors": defaults(SensorSpec),
                        "commands": defaults(CommandSpec), "commands.*": defaults(CommandChannel),
                        "noise": defaults(NoiseSpec), "sine": defaults(SineSpec),
                        "gusts": defaults(GustSpec)})


# ---------------------------------------------------------------------------------- loading
def scenario_names() -> list[str]:
    """Names of the scenarios shipped as package data (``sim/scenarios/*.toml``).

    Examples
    --------
    >>> "fig6-1b" in scenario_names()
    True
    """
    root = resources.files("vfa.sim") / "scenarios"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def load_scenario(name_or_path: str | Path, cache_dir: str | Path | None = None) -> Scenario:
    """Load a scenario by shipped name (``"fig6-1b"``) or by path to a TOML file
    (``cache_dir``: the validated document is read from, or written to, the cache of
    :mod:`vfa.sim.scenarios.parse_cache` there).

    Raises
    ------
    ScenarioError
        Unknown name, unreadable file, TOML syntax error or schema violation.
    """
    text_path = str(name_or_path)
    path = Path(text_path)
    if path.suffix == ".toml" or path.exists() or "/" in text_path:
        if not path.is_file():
            raise ScenarioError(f"scenario file {text_path!r} does not exist")
        raw, source, base = path.read_bytes(), str(path), path.resolve().parent
    else:
        res = resources.files("vfa.sim") / "scenarios" / f"{text_path}.toml"
        if not res.is_file():
            raise ScenarioError(
                f"unknown scenario {text_path!r}; shipped: {', '.join(scenario_names())} "
                "(or pass a path to a .toml file)"
            )
        raw, source = res.read_bytes(), f"vfa.sim/scenarios/{text_path}.toml"
        base = Path(str(resources.files("vfa.sim") / "scenarios"))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"scenario {source}: invalid TOML: {exc}") from None

    def validate() -> dict[str, Any]:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"scenario {source}: invalid TOML: {exc}") from None
        return validate_document(data, source)

    top = validate() if cache_dir is None else parse_cache.validated(cache_dir, text, validate)
    return scenario_from_document(top, source, base)
