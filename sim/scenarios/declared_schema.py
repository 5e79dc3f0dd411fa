"""Declared TOML schemas: the strict pydantic base model, one-line errors and ``--schema``.

The scenario files (:mod:`vfa.sim.scenarios.scenario_schema`) and the campaign specs
(:mod:`vfa.sim.campaign.spec_schema`) are declared as pydantic models derived from
:class:`Table`: strict types (no ``"1"`` for a number, no ``true`` for an integer, an integer
is a number), unknown keys refused. :func:`one_line` turns a ``ValidationError`` into the one
line the command line prints, naming the dotted path of every bad key (``[plant].offsets.q
must be a number, got str 'x'``) and, for an unknown key, the allowed ones and the closest
(``did you mean 'kind'?``). The ``--schema`` option that prints a model's
JSON schema is :class:`vfa.sim.scenarios.schema_option.SchemaAction`.

pydantic is imported by the modules that declare the models, and those only when a file is
parsed (``import vfa.sim.scenarios.scenario`` does not load it).

Examples
--------
>>> from pydantic import ValidationError
>>> class Plant(Table):
...     kind: str = "nonlinear"
>>> try:
...     Plant.model_validate({"knd": "linear"})
... except ValidationError as exc:
...     print(one_line(exc, {"knd": "linear"}, model=Plant, prefix=("plant",)))
[plant] has unknown key(s) ['knd']; allowed: ['kind'] (did you mean 'kind'?)
"""

from __future__ import annotations

import difflib
import json
import typing
from collections.abc import Iterable, Sequence
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

__all__ = ["FileSchemaError", "Table", "one_line", "key_path", "json_schema_text"]


class FileSchemaError(ValueError):
    """A file violates its declared schema (the message names the dotted path of each key)."""


class Table(BaseModel):
    """A TOML table: strict types, unknown keys refused, fields in file order."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


#: What a value of the pydantic error type should have been.
_EXPECTED = {
    "float_type": "a number", "int_type": "an integer", "string_type": "a string",
    "bool_type": "true or false", "list_type": "a list", "tuple_type": "a list",
    "dict_type": "a table", "model_type": "a table", "model_attributes_type": "a table",
    "int_from_float": "an integer", "finite_number": "a finite number",
}


def key_path(loc: Sequence[str | int], subtables: Iterable[str] = (), *,
             table: bool = False, dotted: bool = False) -> str:
    """``("plant", "offsets", "q")`` -> ``"[plant].offsets.q"``; a first key in ``subtables``
    keeps its sub-table in the brackets (``[commands.az].steps[0]``); ``()`` -> ``"top level"``;
``table``: ``loc`` names a table (``("design",)`` -> ``"[design]"``); ``dotted``: plain
dotted keys (``campaign.runs``, the campaign specs' spelling).

    Examples
    --------
    >>> key_path(("gusts", 0, "channel")), key_path(("commands", "az", "steps", 0), {"commands"})
    ('[gusts][0].channel', '[commands.az].steps[0]')
    >>> key_path(("t_final",))
    't_final'
    """
    loc = list(loc)
    if not loc:
        return "top level"
    if dotted:
        return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in loc).lstrip(".")
    if len(loc) == 1 and not table:
        return str(loc[0])
    head, rest = [str(loc.pop(0))], loc
    if head[0] in set(subtables) and (len(rest) > 1 or (table and rest)):
        head.append(str(rest.pop(0)))
    out = "[" + ".".join(head) + "]"
    for part in rest:
        out += f"[{part}]" if isinstance(part, int) else f".{part}"
    return out


def _value_of(data: Any, loc: Sequence[str | int]) -> Any:
    for part in loc:
        try:
            data = data[part]
        except (KeyError, IndexError, TypeError):
            return None
    return data


def one_line(exc: ValidationError, data: Any, *, model: type[BaseModel] | None = None,
             prefix: Sequence[str | int] = (), subtables: Iterable[str] = (),
             dotted: bool = False) -> str:
    """The errors of ``exc`` (raised validating ``data``) as one line, ``"; "``-separated.

    Parameters
    ----------
    exc : pydantic.ValidationError
    data : dict
        The input that was validated.
    model : pydantic model class, optional
        The model ``data`` was validated with (to list the allowed keys of a table with
        unknown ones; without it, the keys the table has).
    prefix : sequence
        Location of ``data`` in the file (``("plant",)`` when only that table was validated).
    subtables : iterable of str
        Top-level tables whose keys are themselves tables named in the message
        (``[commands.az]``, ``[design.rd1]``).
    dotted : bool
        Name keys ``campaign.runs`` instead of ``[campaign].runs``.
    """
    subtables = tuple(subtables)

    def path_of(loc: Sequence[str | int], table: bool = False) -> str:
        return key_path(loc, subtables, table=table, dotted=dotted)

    messages: list[str] = []
    unknown: dict[tuple, list[str]] = {}
    for err in exc.errors(include_url=False):
        loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and "[" in p))
        if err["type"] == "extra_forbidden":
            unknown.setdefault(loc[:-1], []).append(str(loc[-1]))
            continue
        full = (*prefix, *loc)
        path = path_of(full)
        got = err.get("input")
        if err["type"] == "missing":
            messages.append(f"{path} is required" if dotted else
                            f"required key {path!r} is missing" if len(full) == 1 else
                            f"{path_of(full[:-1], True)}: required key {full[-1]!r} is missing")
        elif err["type"] in _EXPECTED:
            messages.append(f"{path} must be {_EXPECTED[err['type']]}, got "
                            f"{type(got).__name__} {got!r}")
        elif err["type"] == "literal_error":
            choices = tuple(err["ctx"]["expected_values"]) if "expected_values" in err.get(
                "ctx", {}) else err["ctx"]["expected"]
            messages.append(f"{path} must be one of {choices}, got {got!r}")
        elif err["type"] in ("greater_than", "greater_than_equal", "less_than_equal",
                             "less_than"):
            op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
                  "less_than_equal": "<="}[err["type"]]
            bound = next(iter(err["ctx"].values()))
            messages.append(f"{path} must be {op} {bound}, got {got!r}")
        elif err["type"] == "too_short" and err["ctx"].get("min_length") == 1:
            messages.append(f"{path} must not be empty")
        else:  # a validator's own message (PydanticCustomError) or an unexpected type
            messages.append(f"{path} {err['msg']}" if err["type"] == "vfa" else
                            f"{path}: {err['msg']}, got {got!r}")
    for loc, keys in unknown.items():
        table = _value_of(data, loc)
        allowed = _allowed_keys(model, loc, table, keys)
        hint = ""
        close = [difflib.get_close_matches(k, allowed, n=1) for k in keys]
        close = [c[0] for c in close if c]
        if close:
            hint = " (did you mean " + ", ".join(repr(c) for c in close) + "?)"
        where = path_of((*prefix, *loc), True)
        messages.insert(0, f"{where} has unknown key(s) {sorted(keys)}; allowed: "
                           f"{allowed}{hint}")
    return "; ".join(messages)


def _allowed_keys(model: type[BaseModel] | None, loc: tuple, table: Any,
                  keys: list[str]) -> list[str]:
    found = _model_at(model, loc)
    if found is None:
        return sorted(k for k in (table or {}) if k not in keys)
    return sorted(f.alias or name for name, f in found.model_fields.items())


def _model_at(model: type[BaseModel] | None, loc: tuple) -> type[BaseModel] | None:
    """The model class of the table at ``loc`` below ``model`` (None if not a model); a key
    that is not a field is looked up in the model's ``extra_table`` (the model of the tables
    it allows under any name, e.g. the command channels)."""
    for part in loc:
        if model is None:
            return None
        if isinstance(part, int):
            continue
        field = model.model_fields.get(str(part))
        model = (getattr(model, "extra_table", None) if field is None
                 else _model_in(field.annotation))
    return model


def _model_in(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def json_schema_text(model: type[BaseModel]) -> str:
    """The JSON schema of ``model`` (draft 2020-12), indented, for editors."""
    return json.dumps(model.model_json_schema(), indent=2)
