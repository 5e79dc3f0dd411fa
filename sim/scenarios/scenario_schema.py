"""The scenario file format, declared: one pydantic model per TOML table.

:func:`validate_scenario_file` checks a parsed TOML document against :class:`ScenarioFile`
(the keys each table allows, the type of every value, the shape of matrices, command steps
and envelope limits) and returns it with numbers as floats, lists of pairs as tuples and only
the keys the file gives; a violation raises
:class:`~vfa.sim.scenarios.declared_schema.FileSchemaError` with one line naming the dotted path of
every bad key (:func:`vfa.sim.scenarios.scenario.parse_scenario` prefixes the file). What needs more
than one key or the plant file (the plant's inputs and states, matrix sizes, step times,
value ranges) is checked on the record by :func:`vfa.sim.scenarios.scenario.parse_scenario`, which
every edited copy (``Scenario.replace``, campaign overrides) passes again. The allowed
values of those checks are written into the JSON schema (``vfa scenario --schema``) from
the same constants.

Examples
--------
>>> d = validate_scenario_file({"name": "x", "t_final": 5, "plant": {"kind": "nonlinear"},
...     "commands": {"az": {"steps": [[1, 2]]}}})
>>> d["t_final"], d["commands"]["az"]["steps"]
(5.0, ((1.0, 2.0),))
>>> validate_scenario_file({"name": "x", "t_final": "ten", "plant": {}, "commands": {}})
Traceback (most recent call last):
...
vfa.sim.scenarios.declared_schema.FileSchemaError: t_final must be a number, got str 'ten'
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar

from pydantic import (
    ConfigDict,
    Field,
    PlainValidator,
    ValidationError,
    WithJsonSchema,
    create_model,
)
from pydantic_core import PydanticCustomError
from vfa.controller.plants.actuated import ORDERS
from vfa.controller.plants.sensors import SENSOR_ORDERS
from vfa.sim.scenarios.declared_schema import FileSchemaError, Table, one_line
from vfa.sim.scenarios.scenario_constants import (
    AZ_OUTPUTS,
    DESIGN_KINDS,
    GUST_CHANNELS,
    PLANT_KINDS,
    SIGNAL_UNITS,
)

__all__ = ["ScenarioFile", "validate_scenario_file", "SUBTABLES"]

#: Tables whose keys name sub-tables (``[commands.az]``, ``[design.rd1]``) in messages.
SUBTABLES = ("commands", "design")


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _matrix(val: Any) -> tuple[tuple[float, ...], ...]:
    """A number (``lambda I``) or a list of rows (a row may be a bare number)."""
    if _is_number(val):
        return ((float(val),),)
    if not isinstance(val, list) or not val:
        raise PydanticCustomError(
            "vfa", "must be a non-empty list of rows (list of lists of numbers)")
    rows = [r if isinstance(r, list) else [r] for r in val]
    if any(len(r) != len(rows[0]) or not all(_is_number(v) for v in r) for r in rows):
        raise PydanticCustomError("vfa", "must be a rectangular matrix of numbers, got {got}",
                                  {"got": repr(val)})
    return tuple(tuple(float(v) for v in r) for r in rows)


def _rows(val: Any) -> tuple[tuple[float, ...], ...]:
    if not isinstance(val, list):
        raise PydanticCustomError("vfa", "must be a list of rows, got {got}", {"got": repr(val)})
    return _matrix(val)


def _steps(val: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(val, list):
        raise PydanticCustomError("vfa", "must be a list of [time, value], got {got}",
                                  {"got": repr(val)})
    for s in val:
        if not isinstance(s, list) or len(s) != 2 or not all(_is_number(v) for v in s):
            raise PydanticCustomError("vfa", "entries must be [time, value], got {got}",
                                      {"got": repr(s)})
    return tuple((float(t), float(v)) for t, v in val)


def _limit(val: Any) -> tuple:
    ok = (isinstance(val, list) and len(val) in (2, 3) and all(_is_number(v) for v in val[:2])
          and (len(val) == 2 or isinstance(val[2], str)) and val[0] < val[1])
    if not ok:
        raise PydanticCustomError(
            "vfa", 'must be [lo, hi] or [lo, hi, "unit"] with lo < hi, got {got}',
            {"got": repr(val)})
    return (float(val[0]), float(val[1]), *val[2:])


_NUMBER_ROWS = {"type": "array", "items": {"type": "array", "items": {"type": "number"}}}
Matrix = Annotated[Any, PlainValidator(_matrix), WithJsonSchema(
    {"anyOf": [{"type": "number"}, _NUMBER_ROWS],
     "description": "a number (lambda I) or rows of numbers"})]
Rows = Annotated[Any, PlainValidator(_rows), WithJsonSchema(_NUMBER_ROWS)]
Steps = Annotated[Any, PlainValidator(_steps), WithJsonSchema(
    {"type": "array", "description": "[[t, value], ...] from t on (s, plant units)",
     "items": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}})]
Limit = Annotated[Any, PlainValidator(_limit), WithJsonSchema(
    {"type": "array", "description": '[lo, hi] or [lo, hi, "unit"] with lo < hi',
     "minItems": 2, "maxItems": 3})]


def _doc(description: str, **schema: Any) -> Any:
    """An optional field with its JSON-schema annotations (allowed values, ranges: checked on
    the record, see the module docstring; the defaults are the record's)."""
    return Field(default=None, description=description, json_schema_extra=schema or None)


class PlantTable(Table):
    """``[plant]``: which plant runs (the nonlinear VFA, a linear PLANT.json, a random
    plant of the class (2.2))."""

    kind: str = _doc("plant", enum=list(PLANT_KINDS))
    variant: str = _doc("model variant (nonlinear)")
    eta0_deg: float = _doc("reference dihedral (deg)")
    etadot0_deg_s: float = _doc("reference dihedral rate (deg/s)")
    az_output: str = _doc("tracked A_z row",
                          enum=list(AZ_OUTPUTS))
    surfaces: list[str] = _doc("model inputs driven by u_e, u_a")
    file: str = _doc("linear plant: PLANT.json, relative to the scenario")
    angle_outputs: list[str] = _doc("linear plant: outputs in rad or rad/s")
    angle_inputs: list[str] = _doc("linear plant: inputs in rad")
    offsets: dict[str, float] = _doc("linear plant: trim values of states (name_deg: deg)")
    seed: int = _doc("random plant: generator seed", minimum=0)
    states: int = _doc("random plant: n_p")
    inputs: int = _doc("random plant: m", minimum=1)
    outputs: int = _doc("random plant: p >= m")
    input_delay: float = _doc("pure input delay (s), a whole number of steps dt; 0: none",
                              minimum=0)


class UncertaintyTable(Table):
    """``[uncertainty]``: the true Lambda*, Theta* of (2.10)/(5.1)."""

    Lambda: Matrix = _doc("inputs x inputs (a number: lambda I)")
    Theta: Rows = _doc("inputs x Theta_states")
    Theta_states: list[str] = _doc("columns of Theta (linear plant: all states)")


class ActuatorsTable(Table):
    """``[actuators]``: the true actuator dynamics and saturation."""

    order: int = _doc("0 none, 1 tau, 2 omega_n/zeta, 3 all three",
                      enum=list(ORDERS))
    tau: float = _doc("first-order lag (s)", exclusiveMinimum=0)
    omega_n: float = _doc("natural frequency (rad/s)",
                          exclusiveMinimum=0)
    zeta: float = _doc("damping ratio", exclusiveMinimum=0)
    max_deflection_deg: float = _doc("deflection limit (deg; angle inputs only)",
                                     exclusiveMinimum=0)
    max_rate_deg_s: float = _doc("rate limit (deg/s; angle inputs only)",
                                 exclusiveMinimum=0)
    max_deflection: float = _doc("deflection limit (input units)", exclusiveMinimum=0)
    max_rate: float = _doc("rate limit (input units/s)", exclusiveMinimum=0)


class SensorsTable(Table):
    """``[sensors]``: first-order lag on the VFA's measured outputs."""

    order: int = _doc("0 none, 1 first-order lag", enum=list(SENSOR_ORDERS))
    tau: float = _doc("lag (s)", exclusiveMinimum=0)
    outputs: list[str] = _doc("measured outputs behind the lag")


class ChannelTable(Table):
    """``[commands.<channel>]``: a piecewise-constant command."""

    initial: float = _doc("value from t = 0 (plant units; VFA eta in deg)")
    steps: Steps = _doc("sorted [[t, value], ...]")


class CommandsTable(Table):
    """``[commands]``: the shaping filter and one sub-table per tracked output."""

    model_config = ConfigDict(extra="allow")
    __pydantic_extra__: dict[str, ChannelTable] = Field(init=False)
    extra_table: ClassVar[type[Table]] = ChannelTable

    shaping_tau: float = _doc("first-order command prefilter (s; 0 = raw)", minimum=0)


class NoiseTable(Table):
    """``[noise]``: white noise on inputs and outputs."""

    input_std: float = _doc("input noise std", minimum=0)
    output_std: float = _doc("output noise std", minimum=0)
    unit: str = _doc("unit of angle channels", enum=list(SIGNAL_UNITS))


class SineTable(Table):
    """``[sine]``: a sinusoidal disturbance on inputs and/or outputs."""

    amplitude: float = _doc("amplitude")
    frequency_rad_s: float = _doc("frequency (rad/s)")
    inputs: bool = _doc("on the inputs")
    outputs: bool = _doc("on the outputs")
    unit: str = _doc("unit of angle channels", enum=list(SIGNAL_UNITS))


class GustTable(Table):
    """``[[gusts]]``: a 1-cosine gust (nonlinear plant)."""

    channel: str = _doc("disturbance channel", enum=list(GUST_CHANNELS))
    start: float = _doc("start (s)")
    duration: float = _doc("duration (s)", exclusiveMinimum=0)
    amplitude: float = _doc("amplitude (ft/s)")


#: ``[design.<kind>]``: design parameters per law kind (checked by the design).
DesignTable = create_model(
    "DesignTable", __base__=Table, __doc__="[design.<kind>]: design parameters per law kind",
    **{k: (dict[str, Any], _doc(f"parameters of the {k} design")) for k in DESIGN_KINDS})


class ScenarioFile(Table):
    """A scenario TOML file (``sim/scenarios/*.toml``; angles in degrees)."""

    name: str = Field(description="scenario name")
    description: str = _doc("free text")
    figure: str = _doc("thesis figure")
    t_final: float = Field(description="final time (s)",
                           json_schema_extra={"exclusiveMinimum": 0})
    dt: float = _doc("RK4 step (s)", exclusiveMinimum=0, maximum=0.1)
    log_dt: float = _doc("logging interval (s), a multiple of dt")
    seed: int = _doc("noise seed", minimum=0)
    plant: PlantTable
    uncertainty: UncertaintyTable = _doc("true uncertainty")
    actuators: ActuatorsTable = _doc("true actuators (default: by plant kind)")
    sensors: SensorsTable = _doc("true sensor dynamics")
    commands: CommandsTable
    noise: NoiseTable = _doc("white noise")
    sine: SineTable = _doc("sinusoidal disturbance")
    gusts: list[GustTable] = _doc("1-cosine gusts")
    envelope: dict[str, Limit] = _doc("linear plant: state limits (name_deg: deg)")
    controller: dict[str, Any] = _doc("options of the controller factory")
    design: DesignTable = _doc("design parameters per law kind")
    sweep: dict[str, Any] = _doc("frequency sweep (Fig. 6-7)")
    thesis: dict[str, Any] = _doc("what the thesis reports (outcome = {kind = bool})")


def validate_scenario_file(data: Any) -> dict[str, Any]:
    """Check ``data`` (a parsed TOML document) against :class:`ScenarioFile`.

    Returns
    -------
    dict
        The keys the file gives, numbers as floats, matrices, steps and limits as tuples.

    Raises
    ------
    FileSchemaError
        ``<path> must be ..., got ...`` for every violation, on one line.
    """
    if not isinstance(data, dict):
        raise FileSchemaError(f"must be a table, got {type(data).__name__}")
    try:
        model = ScenarioFile.model_validate(data)
    except ValidationError as exc:
        raise FileSchemaError(one_line(exc, data, model=ScenarioFile,
                                       subtables=SUBTABLES)) from None
    return model.model_dump(exclude_unset=True)


def json_schema(defaults: dict[str, Any]) -> dict[str, Any]:
    """The JSON schema of :class:`ScenarioFile` with each table's defaults filled in.

    Parameters
    ----------
    defaults : dict
        Table name (``""`` for the top level, ``"commands.*"`` for a channel) -> the
        record's default values (:func:`vfa.sim.scenarios.scenario.scenario_json_schema` passes the
        dataclasses' defaults, so they are written once).
    """
    schema = ScenarioFile.model_json_schema()
    defs = schema.get("$defs", {})
    tables = {"": schema, "plant": defs["PlantTable"], "uncertainty": defs["UncertaintyTable"],
              "actuators": defs["ActuatorsTable"], "sensors": defs["SensorsTable"],
              "commands": defs["CommandsTable"], "commands.*": defs["ChannelTable"],
              "noise": defs["NoiseTable"], "sine": defs["SineTable"],
              "gusts": defs["GustTable"]}
    for name, table in tables.items():
        for key, prop in table.get("properties", {}).items():
            if prop.get("default", 0) is None:
                del prop["default"]
            value = defaults.get(name, {}).get(key)
            if value is not None:
                prop["default"] = list(value) if isinstance(value, tuple) else value
    return schema
