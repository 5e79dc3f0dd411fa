"""Registry of offline designs: ``DESIGNS[name](plant, **params) -> frozen record``.

Keyword parameters follow the CLI names: ``Q, R`` (diagonal arrays or scalar),
``eps, rho, mu, shift, QI`` (rd1), ``v, Qv0, Rv0`` (obltr), ``a, eps_margin, ...``
(rd2, rd3, rd). **No option is silently ignored**: every registered design refuses a
parameter it does not use with a :class:`~vfa.controller.errors.DesignError` that names
the parameter, the design, the design(s) that do use it (or the closest accepted name),
and the parameters the design accepts (:data:`DESIGN_PARAMS`, derived from the design
functions' signatures) - in the style of python-control refusing unknown keywords.
The higher relative-degree designs ``rd2``, ``rd3`` and ``rd`` (any ``r``, with ``r=N``;
``rd4`` ... ``rd9`` fix ``r``) are registered here as well; :func:`register` adds user
designs.

Every record has ``to_dict()`` (JSON-ready) and ``from_dict`` (see :data:`RECORDS`,
:func:`design_from_dict`).

Examples
--------
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
>>> {"lqr", "obltr", "rd1", "rd2", "rd3"} <= set(DESIGNS)
True
>>> rec = DESIGNS["lqr"](thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10)
>>> design_from_dict(rec.to_dict()).K.shape
(1, 5)
>>> try:
...     DESIGNS["lqr"](thesis_plant_4_43(), rho=5)
... except DesignError as exc:
...     print(exc)
design lqr does not use parameter 'rho' (it is an rd1 parameter); lqr accepts: Q, R, margins
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from typing import Any

from vfa.controller.design.filters import high_order_tuner, rd_filters
from vfa.controller.design.lqr import LQRDesign, design_lqr
from vfa.controller.design.obltr import OBLTRDesign, design_obltr
from vfa.controller.design.options import (
    DESIGN_PARAMS,
    merge_params,
    reject_unused,
    signature_params,
    unused_parameters_error,
)
from vfa.controller.design.rd1_record import RD1Design
from vfa.controller.design.rd2 import design_rd2
from vfa.controller.design.rd3 import design_rd3
from vfa.controller.design.rd_general import RD_PARAMS, design_rd
from vfa.controller.design.rd_operators import f_operator
from vfa.controller.design.rd_record import RdDesign
from vfa.controller.design.spr import design_spr
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant import Plant, to_jsonable
from vfa.model.provenance import ProvenanceError, read_json, verify_content_hash

__all__ = ["DESIGNS", "RECORDS", "DESIGN_PARAMS", "register", "design_lqr", "design_rd1",
           "design_obltr", "design_rd_any", "design_from_dict", "load_design",
           "signature_params", "accepted_params", "unused_parameters_error", "reject_unused"]


def design_rd1(plant: Plant, **params: Any) -> RD1Design:
    """Relative-degree-one SPR/LTR design (Steps 4.1-4.6); see
    :func:`vfa.controller.design.spr.design_spr` for the parameters."""
    return design_spr(plant, **params)


#: name -> design function ``f(plant, **params) -> record``.
DESIGNS: dict[str, Callable[..., Any]] = {
    "lqr": design_lqr,
    "rd1": design_rd1,
    "obltr": design_obltr,
}

for _name, _func in (("lqr", design_lqr), ("rd1", design_spr), ("obltr", design_obltr)):
    DESIGN_PARAMS[_name] = signature_params(_func)

#: record ``kind`` -> record class (with ``from_dict``).
RECORDS: dict[str, type] = {"lqr": LQRDesign, "rd1": RD1Design, "obltr": OBLTRDesign}


def register(name: str, func: Callable[..., Any], record: type | None = None,
             params: Sequence[str] | None = None) -> None:
    """Add a design (and its record class, keyed by the record's ``kind``).

    ``params``: the parameters the design accepts (default: the keyword parameters of
    ``func``'s signature, unknown if it only takes ``**kwargs``); used by the error messages
    of :func:`unused_parameters_error`. The design itself must refuse the others
    (:func:`reject_unused`).
    """
    DESIGNS[name] = func
    if params is None:
        has_var_kw = any(p.kind is inspect.Parameter.VAR_KEYWORD
                         for p in inspect.signature(func).parameters.values())
        own = signature_params(func)
        DESIGN_PARAMS[name] = own if own or not has_var_kw else None
    else:
        DESIGN_PARAMS[name] = tuple(params)
    if record is not None:
        RECORDS[name] = record


def accepted_params(name: str, r: int | None = None) -> tuple[str, ...]:
    """Parameters design ``name`` accepts (``name="rd"``: ``r`` and those of ``rd{r}``;
    relative degrees without a registered ``rdN``: those of
    :func:`~vfa.controller.design.rd_general.design_rd`).

    Examples
    --------
    >>> accepted_params("rd", r=4)[:4]
    ('r', 'a', 'Q', 'R')
    """
    if name == "rd":
        if r is None:
            return ("r",)
        return merge_params(("r",), DESIGN_PARAMS.get(f"rd{int(r)}") or RD_PARAMS)
    return DESIGN_PARAMS.get(name) or ()


def load_design(path: Any) -> Any:
    """Read a design record file (``vfa design ... --out OUT.json``): content hash verified
    (:class:`~vfa.model.provenance.ProvenanceError` if the file was edited), then rebuilt
    with :func:`design_from_dict`.

    Examples
    --------
    >>> import json, tempfile, os
    >>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
    >>> from vfa.controller.cli import run_design
    >>> doc = run_design("lqr", thesis_plant_4_43(), {"Q": [1, 1, .01, .01, .01], "R": 10})
    >>> path = os.path.join(tempfile.mkdtemp(), "D.json")
    >>> _ = open(path, "w").write(json.dumps(doc))
    >>> load_design(path).K.shape
    (1, 5)
    """
    doc = read_json(path, "design record")
    if not isinstance(doc, dict) or "kind" not in doc:
        raise ProvenanceError(f"{path}: not a design record of `vfa design` (no 'kind')")
    body = {k: v for k, v in doc.items() if k != "meta"}
    verify_content_hash(doc.get("meta"), body, path, "design record")
    try:
        return design_from_dict(body)
    except (KeyError, TypeError, ValueError) as exc:
        raise ProvenanceError(f"{path}: malformed {doc.get('kind')} design record ({exc})") \
            from None


def design_from_dict(d: dict[str, Any]) -> Any:
    """Rebuild a record from its ``to_dict()`` output (dispatch on ``d["kind"]``)."""
    kind = d.get("kind")
    if kind not in RECORDS:
        raise DesignError(f"unknown design kind {kind!r} (known: {sorted(RECORDS)})")
    return RECORDS[kind].from_dict(d)


def design_rd_any(plant: Plant, r: Any = None, **params: Any) -> Any:
    """Design for relative degree ``r``: ``r = 1`` -> ``rd1``, ``2`` -> ``rd2``, ``3`` ->
    ``rd3``, ``r >= 4`` -> :func:`~vfa.controller.design.rd_general.design_rd` with the filters,
    the high-order tuner and ``F_r^i`` (7.6) added to ``extras``.

    Accepts ``r`` and exactly the parameters of ``rd{r}`` (:func:`accepted_params`); every
    other parameter raises :class:`DesignError` (e.g. ``Lambda_max`` for ``r >= 4``: no
    bound of the thesis uses it there).

    Examples
    --------
    >>> from vfa.controller.plants.vfa_plant import corrected_6_89
    >>> design_rd_any(corrected_6_89(), r=3).name
    'rd3'
    """
    if r is None:
        raise DesignError("design 'rd' needs the relative degree: --param r=N")
    r = int(float(r))
    acc = accepted_params("rd", r)
    reject_unused(f"rd (r={r})", [k for k in params if k not in acc], acc)
    if r == 1:
        return DESIGNS["rd1"](plant, **params)
    if r == 2:
        return design_rd2(plant, **params)
    if r == 3:
        return design_rd3(plant, **params)
    d = design_rd(plant, r, **params)
    return d.with_extras(
        filters={k: f.to_dict() for k, f in rd_filters(d.coeffs).items()},
        tuner=to_jsonable(high_order_tuner(d.coeffs, plant.m)),
        F=to_jsonable({f"F_{r}^{i}": list(f_operator(plant.A, plant.B, d.coeffs, i))
                       for i in range(2, r + 1)}),
    )


def _design_fixed_r(r: int) -> Callable[..., Any]:
    """The registered ``rd{r}`` (``r >= 4``): :func:`design_rd_any` with ``r`` fixed."""
    def design(plant: Plant, **params: Any) -> Any:
        reject_unused(f"rd{r}", [k for k in params if k not in RD_PARAMS], RD_PARAMS)
        return design_rd_any(plant, r=r, **params)

    design.__name__ = design.__qualname__ = f"design_rd{r}"
    design.__doc__ = (f"Relative-degree-{r} design: :func:`design_rd_any` with ``r = {r}`` "
                      "(parameters: :data:`~vfa.controller.design.rd_general.RD_PARAMS`).")
    return design


register("rd2", design_rd2, RdDesign, params=merge_params(signature_params(design_rd2), RD_PARAMS))
register("rd3", design_rd3, RdDesign, params=merge_params(signature_params(design_rd3), RD_PARAMS))
register("rd", design_rd_any, params=("r",))
# records of general r have kind "rd4", "rd5", ...: rebuilt by RdDesign as well
for _r in range(4, 10):
    register(f"rd{_r}", _design_fixed_r(_r), RdDesign, params=RD_PARAMS)
