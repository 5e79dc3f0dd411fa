"""Registry of offline designs: ``DESIGNS[name](plant, **params) -> frozen record``.

Keyword parameters follow the CLI names: ``Q, R`` (diagonal arrays or scalar),
``eps, rho, mu, shift, QI`` (rd1), ``v, Qv0, Rv0`` (obltr). Every design accepts
(and ignores) the parameters of the others, so a CLI can pass one parameter set.
The higher relative-degree designs ``rd2``, ``rd3`` and ``rd`` (any ``r``, with ``r=N``)
are registered here as well; :func:`register` adds user designs.

Every record has ``to_dict()`` (JSON-ready) and ``from_dict`` (see :data:`RECORDS`,
:func:`design_from_dict`).

Examples
--------
>>> from vfa.controller.plants import thesis_plant_4_43
>>> {"lqr", "obltr", "rd1", "rd2", "rd3"} <= set(DESIGNS)
True
>>> rec = DESIGNS["lqr"](thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10)
>>> design_from_dict(rec.to_dict()).K.shape
(1, 5)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from vfa.model.provenance import ProvenanceError, read_json, verify_content_hash

from .errors import DesignError
from .filters import high_order_tuner, rd_filters
from .lqr import LQRDesign, design_lqr
from .obltr import OBLTRDesign, design_obltr
from .plant import Plant, to_jsonable
from .rd2 import design_rd2
from .rd3 import design_rd3
from .rd_general import RdDesign, design_rd, f_operator
from .spr import RD1Design, design_spr

__all__ = ["DESIGNS", "RECORDS", "register", "design_lqr", "design_rd1", "design_obltr",
           "design_rd_any", "design_from_dict", "load_design", "RD_PARAMS", "IGNORED_PARAMS"]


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


def load_design(path: Any) -> Any:
    """Read a design record file (``vfa design ... --out OUT.json``): content hash verified
    (:class:`~vfa.model.provenance.ProvenanceError` if the file was edited), then rebuilt
    with :func:`design_from_dict`.

    Examples
    --------
    >>> import json, tempfile, os
    >>> from vfa.controller.plants import thesis_plant_4_43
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


#: Parameters understood by the rd2/rd3/rd designs.
RD_PARAMS = frozenset({"a", "Q", "R", "eps", "shift", "QI", "eps_margin", "Lambda_max",
                       "Psi_max", "gamma", "squaring_lqr", "Q22", "R22", "mu_xi", "mu_nu",
                       "margins", "eps_rule", "output_scaling"})
#: Parameters of other designs (rd1/obltr) that rd2/rd3/rd accept and ignore (D1's rule).
IGNORED_PARAMS = frozenset({"rho", "mu", "pshift", "v", "Qv0", "Rv0", "Theta_max", "l_phi",
                            "S_variant", "squaring", "rho_factor", "eps_factor"})


def _split(params: Mapping[str, Any], r: int) -> dict[str, Any]:
    unknown = set(params) - RD_PARAMS - IGNORED_PARAMS - {"r"}
    if unknown:
        raise DesignError(f"unknown parameter(s) for rd{r}: {', '.join(sorted(unknown))}")
    out = {k: v for k, v in params.items() if k in RD_PARAMS}
    if r != 3:
        for k in ("gamma", "mu_xi", "mu_nu"):
            out.pop(k, None)
    if r < 2:
        for k in ("a", "gamma", "eps_margin", "Q22", "R22"):
            out.pop(k, None)
    return out


def _rd2(plant: Plant, **params: Any) -> RdDesign:
    return design_rd2(plant, **_split(params, 2))


def _rd3(plant: Plant, **params: Any) -> RdDesign:
    return design_rd3(plant, **_split(params, 3))


def design_rd_any(plant: Plant, r: Any = None, **params: Any) -> Any:
    """Design for relative degree ``r`` (dispatch in the module docstring).

    Examples
    --------
    >>> from vfa.controller.vfa_plant import corrected_6_89
    >>> design_rd_any(corrected_6_89(), r=3).name
    'rd3'
    """
    if r is None:
        raise DesignError("design 'rd' needs the relative degree: --param r=N")
    r = int(float(r))
    if r == 1:
        return DESIGNS["rd1"](plant, **params)
    if r == 2:
        return _rd2(plant, **params)
    if r == 3:
        return _rd3(plant, **params)
    kw = _split(params, r)
    for k in ("Lambda_max", "Psi_max"):
        kw.pop(k, None)
    d = design_rd(plant, r, **kw)
    return d.with_extras(
        filters={k: f.to_dict() for k, f in rd_filters(d.coeffs).items()},
        tuner=to_jsonable(high_order_tuner(d.coeffs, plant.m)),
        F=to_jsonable({f"F_{r}^{i}": list(f_operator(plant.A, plant.B, d.coeffs, i))
                       for i in range(2, r + 1)}),
    )


register("rd2", _rd2, RdDesign)
register("rd3", _rd3, RdDesign)
register("rd", design_rd_any)
# records of general r have kind "rd4", "rd5", ...: rebuilt by RdDesign as well
for _r in range(4, 10):
    register(f"rd{_r}", lambda plant, _r=_r, **kw: design_rd_any(plant, r=_r, **kw), RdDesign)
