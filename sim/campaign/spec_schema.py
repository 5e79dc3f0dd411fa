"""The campaign spec format, declared: one pydantic model per TOML table.

:func:`validate_spec_file` checks the tables a spec may have, the keys of each and their
types, and returns the document with numbers as floats and only the keys it gives; a
violation raises :class:`~vfa.sim.scenarios.declared_schema.FileSchemaError` naming every bad key
(``campaign.runs must be an integer, got str '3'``; an unknown key with the allowed ones and
the closest). The values' ranges, the controllers, the distributions of ``[parameters]``
(:func:`vfa.sim.campaign.distributions.parse_distribution`) and the region bounds are
checked by :func:`vfa.sim.campaign.spec.parse_spec`.

Examples
--------
>>> validate_spec_file({"campaign": {"scenario": "s", "controllers": "rd1", "runs": 4,
...                                  "seed": 1, "timeout": 60}})["campaign"]["timeout"]
60.0
>>> validate_spec_file({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 4,
...                                  "seed": 1, "wrokers": 2}})
Traceback (most recent call last):
...
vfa.sim.scenarios.declared_schema.FileSchemaError: campaign has unknown key(s) ['wrokers']; \
allowed: \
['backend', 'controllers', 'description', 'max_attempts', 'name', 'noise_seeds', 'runs', \
'scenario', 'seed', 't_final', 'timeout']
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field, PlainValidator, ValidationError, WithJsonSchema
from pydantic_core import PydanticCustomError
from vfa.controller.runtime import KINDS
from vfa.sim.scenarios.declared_schema import FileSchemaError, Table, one_line

__all__ = ["SpecFile", "validate_spec_file", "spec_json_schema"]

_BACKENDS = ["compiled", "python"]


def _names(val: Any) -> list[str]:
    if isinstance(val, str):
        return [val]
    if not isinstance(val, list) or not all(isinstance(v, str) for v in val):
        raise PydanticCustomError("vfa", "must be a controller name or a list of them, got "
                                  "{got}", {"got": repr(val)})
    return val


Controllers = Annotated[Any, PlainValidator(_names), WithJsonSchema(
    {"anyOf": [{"type": "string"}, {"type": "array", "items": {"type": "string",
                                                                 "enum": list(KINDS)}}],
     "description": "controllers compared on every sample"})]
#: A fixed value or a distribution table (see vfa.sim.campaign.distributions).
Parameter = Annotated[Any, WithJsonSchema(
    {"description": "a fixed value, a {dist = ...} table or a table of dotted names"})]


def _doc(description: str, **schema: Any) -> Any:
    return Field(default=None, description=description, json_schema_extra=schema or None)


class CampaignTable(Table):
    """``[campaign]``: base scenario, controllers, samples, seed and the run settings."""

    name: str = _doc("campaign name (default: the file's stem)")
    scenario: str = Field(description="base scenario (shipped name or path)")
    controllers: Controllers = Field(description="controllers compared")
    runs: int = Field(description="samples", json_schema_extra={"minimum": 1})
    seed: int = Field(description="campaign seed", json_schema_extra={"minimum": 0})
    backend: str = _doc("simulation backend", enum=_BACKENDS)
    timeout: float = _doc("per-run wall-clock limit (s)", exclusiveMinimum=0)
    max_attempts: int = _doc("attempts per run for infrastructure failures", minimum=1)
    t_final: Parameter = _doc("horizon (s): same as parameters.t_final")
    noise_seeds: str = _doc("noise seed per run or the scenario's", enum=["per-run", "fixed"])
    description: str = _doc("free text")


class FaultsTable(Table):
    """``[test_faults]``: test-only fault injection (run indices)."""

    raise_: list[int] = Field(default=None, alias="raise", description="runs that raise")
    exit_once: list[int] = _doc("the worker dies on the first try")
    exit_first: list[int] = _doc("the worker dies on every try of the first attempt")
    exit_always: list[int] = _doc("the worker always dies")
    hang: list[int] = _doc("runs that hang")
    hang_once: list[int] = _doc("runs that hang on the first try")


class RegionTable(Table):
    """``[regions.<name>]``: a box of parameters and what the thesis reports in it."""

    bounds: dict[str, list[float]] = _doc("parameter name -> [low, high]")
    thesis: dict[str, bool] = _doc("controller -> success reported by the thesis")
    note: str = _doc("free text")


class SpecFile(Table):
    """A campaign spec TOML (``sim/campaigns/*.toml``)."""

    campaign: CampaignTable
    parameters: dict[str, Parameter] = _doc("what to vary: dotted names -> value or dist")
    regions: dict[str, RegionTable] = _doc("named parameter regions")
    test_faults: FaultsTable = _doc("test-only fault injection")


def validate_spec_file(data: Any) -> dict[str, Any]:
    """Check ``data`` (a parsed spec TOML) against :class:`SpecFile`.

    Raises
    ------
    FileSchemaError
        Every violation on one line, keys named ``campaign.runs``.
    """
    if not isinstance(data, dict):
        raise FileSchemaError("spec must be a table")
    try:
        model = SpecFile.model_validate(data)
    except ValidationError as exc:
        raise FileSchemaError(one_line(exc, data, model=SpecFile, dotted=True)) from None
    return model.model_dump(exclude_unset=True, by_alias=True)


def spec_json_schema() -> str:
    """The JSON schema of a campaign spec (``vfa campaign --schema``).

    Examples
    --------
    >>> import json
    >>> json.loads(spec_json_schema())["required"]
    ['campaign']
    """
    from vfa.sim.scenarios.declared_schema import json_schema_text

    return json_schema_text(SpecFile)
