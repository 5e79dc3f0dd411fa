"""Registry of offline designs: ``DESIGNS[name](plant, **params) -> frozen record``.

Keyword parameters follow the CLI names: ``Q, R`` (diagonal arrays or scalar),
``eps, rho, mu, shift, QI`` (rd1), ``v, Qv0, Rv0`` (obltr). Every design accepts
(and ignores) the parameters of the others, so a CLI can pass one parameter set.
D2 registers ``rd2``, ``rd3``, ``rd`` with :func:`register`.

Every record has ``to_dict()`` (JSON-ready) and ``from_dict`` (see :data:`RECORDS`,
:func:`design_from_dict`).

Examples
--------
>>> from vfa.controller.plants import thesis_plant_4_43
>>> sorted(DESIGNS)[:3]
['lqr', 'obltr', 'rd1']
>>> rec = DESIGNS["lqr"](thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10)
>>> design_from_dict(rec.to_dict()).K.shape
(1, 5)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .errors import DesignError
from .lqr import LQRDesign, design_lqr
from .obltr import OBLTRDesign, design_obltr
from .plant import Plant
from .spr import RD1Design, design_spr

__all__ = ["DESIGNS", "RECORDS", "register", "design_lqr", "design_rd1", "design_obltr",
           "design_from_dict"]


def design_rd1(plant: Plant, **params: Any) -> RD1Design:
    """Relative-degree-one SPR/LTR design (Steps 4.1-4.6); see
    :func:`vfa.controller.spr.design_spr` for the parameters."""
    return design_spr(plant, **params)


#: name -> design function ``f(plant, **params) -> record``.
DESIGNS: dict[str, Callable[..., Any]] = {
    "lqr": design_lqr,
    "rd1": design_rd1,
    "obltr": design_obltr,
}

#: record ``kind`` -> record class (with ``from_dict``).
RECORDS: dict[str, type] = {"lqr": LQRDesign, "rd1": RD1Design, "obltr": OBLTRDesign}


def register(name: str, func: Callable[..., Any], record: type | None = None) -> None:
    """Add a design (and its record class, keyed by the record's ``kind``)."""
    DESIGNS[name] = func
    if record is not None:
        RECORDS[name] = record


def design_from_dict(d: dict[str, Any]) -> Any:
    """Rebuild a record from its ``to_dict()`` output (dispatch on ``d["kind"]``)."""
    kind = d.get("kind")
    if kind not in RECORDS:
        raise DesignError(f"unknown design kind {kind!r} (known: {sorted(RECORDS)})")
    return RECORDS[kind].from_dict(d)
