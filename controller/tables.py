"""Gain tables: rd1, rd2, rd3 designs at every point of the trim grid (``vfa tables``).

Output ``DIR/tables.json``::

    {"meta": {"config": {...}, "code_version": {...}, "grid_content_hash": ...,
              "content_hash": "sha256:..."},
     "points": [{"eta0_deg", "etadot0_deg_s", "designs": {"rd1": OUT, "rd2": OUT,
                 "rd3": OUT}}, ...]}

Each ``OUT`` is the design record's ``to_dict()`` (same as ``vfa design ... --out``).
The designs use the simulation-ready table parameters :data:`TABLE_PARAMS` with the LQR
weights of :func:`bryson_weights` (explicit ``params`` override them per design); the
reasons and the numbers are in ``controller/NOTES.md``, "Table designs for simulation".
The plant of each point is :func:`~vfa.controller.plants.vfa_plant.plant_from_trim_point` with
no actuator (rd1), first-order ``tau = 1 s`` (rd2), second-order ``1 rad/s, zeta 0.7``
(rd3), and, for ``rd4`` (not in the default :data:`TABLE_DESIGNS`; ``vfa tables --designs
rd1,rd2,rd3,rd4``), the third-order chain of both (``tau = 1 s``, ``1 rad/s``, ``0.7``):
the actuator of relative degree ``r`` is ``ACTUATORS[r]``
(:data:`~vfa.controller.plants.actuated.ACTUATOR_KINDS`). ``content_hash`` is the sha256 of the
canonical JSON of ``points``.

Examples
--------
>>> import vfa.controller.design.designs
>>> from vfa.controller.design.designs import DESIGNS
>>> {"rd2", "rd3", "rd"} <= set(DESIGNS)
True
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from vfa.controller.design.designs import DESIGNS
from vfa.controller.plants.actuated import NOMINAL_PARAMS, ORDER_OF_NAME, actuator_params
from vfa.controller.plants.plant import to_jsonable
from vfa.controller.plants.sensors import DEFAULT_SENSOR_OUTPUTS, NOMINAL_SENSOR_PARAMS
from vfa.controller.plants.vfa_plant import ACTUATORS, plant_from_trim_point
from vfa.model.grid import read_trim_grid_document
from vfa.model.provenance import canonical_json, content_hash, write_json_atomic
from vfa.model.provenance import code_version as _code_version

from .errors import DesignError

__all__ = ["design_point", "build_tables", "write_tables", "canonical_json", "content_hash",
           "code_version", "TABLE_DESIGNS", "TABLE_PARAMS", "SENSOR_TABLE_PARAMS", "BRYSON_MAX",
           "BRYSON_MAX_RD2",
           "bryson_weights",
           "table_params"]

#: Designs tabulated per grid point.
TABLE_DESIGNS = ("rd1", "rd2", "rd3")

#: Bryson's rule for the LQR gain K of the tables (the thesis gives no Q, R for
#: chapters 5-6): ``Q_ii = 1 / x_i,max^2``, ``R = 1 / u_max^2``. Largest acceptable values:
#: integral errors w_eta 0.2 rad s (11.5 deg s), w_Az 5 ft/s; every other state 30 (its
#: units); inputs 0.1 rad (5.7 deg). Chosen for tracking speed (eta step t90 ~ 66 s, A_z
#: ~ 5 s at eta0 = 10 deg) against margins. See NOTES.md, "Table designs for simulation".
BRYSON_MAX = {"w_eta": 0.2, "w_Az": 5.0, "other": 30.0, "u": 0.1}

#: Bryson maxima of the rd2 tables (and so of the chapter-5 baseline): among the grid
#: w_eta in {.01 .. .2}, w_Az in {.2 .. 5}, other in {3, 10, 30}, u in {.03, .1, .3}, the
#: set with the shortest 5 % settling of the nominal observer-based loop at eta0 = 10 deg
#: (eta step 19 s, A_z step 12 s; :data:`BRYSON_MAX`: 74 s / 77 s) whose return-difference
#: margins stay >= 6 dB / 30 deg at all 25 grid points (worst: [-8.9, 7.0] dB, 32.2 deg).
#: The speed limit is the non-minimum-phase transmission zero of u -> (eta, A_z):
#: +0.413 1/s on the model's 10 deg linearization (+0.131 on the printed (2.12)).
#: rd1 and rd3 keep :data:`BRYSON_MAX` (controller/NOTES.md "The table parameters").
BRYSON_MAX_RD2 = {"w_eta": 0.01, "w_Az": 0.5, "other": 30.0, "u": 0.1}

#: Per-design table parameters (``Q`` is filled per plant by :func:`bryson_weights`).
#: rd1: the text's S = (C Bbar)^T (4.16) with row-normalised outputs and the smallest
#: certifiable eps (x 1.1) instead of the (4.22) bound; rd2/rd3: the thesis' filters
#: (a_1^1 = 0.2; (s + 1)^2), row-normalised outputs, eps = 2 (rd2) / 1.1 (rd3) x the
#: smallest certifiable eps.
TABLE_PARAMS: dict[str, dict[str, Any]] = {
    "rd1": {"S_variant": "transpose", "output_scaling": "rows", "eps_rule": "min_certified",
            "eps_factor": 1.1},
    "rd2": {"a": 0.2, "output_scaling": "rows", "eps_rule": "min_certified",
            "eps_margin": 2.0, "margins": True, "bryson_max": BRYSON_MAX_RD2},
    "rd3": {"a": 1.0, "output_scaling": "rows", "eps_rule": "min_certified",
            "eps_margin": 1.1, "margins": True},
    # rd4 (general law, design_rd with r = 4) on the third-order actuators: the rd3 rules
    # with the filter (0.5 s + 1)^3. The rd3 filter's (s + 1)^3 puts its zeros on the lag
    # pole -1/tau = -1 of the nominal actuator, and then the bounded-real Riccati of the
    # certificate has no solution at any eps (measured: also (s + 1)(s^2 + s + 1)); a = 0.5:
    # certified, eps = 56.9, fastest observer pole -95.8 rad/s, baseline margins
    # [-15.3, 9.8] dB, 39.5 deg at eta0 = 10 deg of (2.12) (sim/NOTES.md "Relative degree 4 on
    # the VFA").
    "rd4": {"a": 0.5, "output_scaling": "rows", "eps_rule": "min_certified",
            "eps_margin": 1.1, "margins": True},
}


#: What a design adds to :data:`TABLE_PARAMS` on a design plant with sensors (``design_point``
#: ``sensor=``). rd4 on second-order actuators + the first-order sensor lag: Case II's
#: ``squaring_lqr = "auto"`` skips (C.20) (A~22* is Hurwitz) and leaves a transmission zero
#: at 0 (-1.2e-14, refused by Lemma 4.2's check); with (C.20) applied the zeros are stable and
#: the design certifies (eps 211.8 at eta0 = 10 deg of (2.12); sim/NOTES.md "Second-order
#: actuators with a first-order sensor lag").
SENSOR_TABLE_PARAMS: dict[str, dict[str, Any]] = {"rd4": {"squaring_lqr": True}}


def bryson_weights(state_names: Sequence[str], m: int,
                   maxima: Mapping[str, float] = BRYSON_MAX) -> tuple[list[float], float]:
    """``(diag Q, R)`` by Bryson's rule from :data:`BRYSON_MAX` (by state name).

    Examples
    --------
    >>> Q, R = bryson_weights(("q", "w_eta", "w_Az"), 2)
    >>> [round(x, 6) for x in Q], round(R, 6)
    ([0.001111, 25.0, 0.04], 100.0)
    """
    Q = [1.0 / float(maxima.get(s, maxima["other"])) ** 2 for s in state_names]
    return Q, 1.0 / float(maxima["u"]) ** 2


def table_params(name: str, plant: Any,
                 override: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Effective parameters of table design ``name`` on ``plant``: :data:`TABLE_PARAMS`,
    Bryson ``Q``, ``R`` (:func:`bryson_weights`), then ``override`` (wins)."""
    base = dict(TABLE_PARAMS.get(name, {}))
    Q, R = bryson_weights(plant.state_names, plant.m, base.pop("bryson_max", BRYSON_MAX))
    return {"Q": Q, "R": R, **base, **dict(override or {})}


# --------------------------------------------------------------------------------------
# provenance
# --------------------------------------------------------------------------------------
def code_version() -> dict[str, str]:
    """``vfa`` package version and ``git describe`` (the model layer's provenance rule)."""
    return _code_version("vfa.controller")


# --------------------------------------------------------------------------------------
# tables
# --------------------------------------------------------------------------------------
def design_point(point: Mapping[str, Any], designs: Sequence[str] = TABLE_DESIGNS,
                 params: Mapping[str, Mapping[str, Any]] | None = None,
                 actuator: Mapping[str, Any] | None = None,
                 sensor: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """All designs of one grid point: ``{"rd1": record, ...}`` (records, not dicts).

    ``sensor``: ``{"order": s, "tau": ..., "outputs": [...]}`` (:mod:`.sensors`; default
    none): every design ``rdN`` is then built on the actuator of relative degree ``N - s``
    with the sensors, and with :data:`SENSOR_TABLE_PARAMS` on top of its table parameters.

    Raises (naming the assumption) when a plant violates its design's assumptions or a
    design is not certified.
    """
    params = params or {}
    act = {**NOMINAL_PARAMS, **(actuator or {})}
    sen = dict(sensor or {})
    s_order = int(sen.pop("order", 0))
    sen_kw = ({"sensor": s_order, "tau_s": float(sen.pop("tau", NOMINAL_SENSOR_PARAMS["tau"])),
               "sensor_outputs": tuple(sen.pop("outputs", DEFAULT_SENSOR_OUTPUTS))}
              if s_order else {})
    if sen:
        raise DesignError(f"unknown sensor key(s) {sorted(sen)} (order, tau, outputs)")
    out: dict[str, Any] = {}
    for name in designs:
        r = int(name[2:]) if name.startswith("rd") and name[2:].isdigit() else None
        if r is None:
            raise DesignError(f"table design {name!r} must be rdN")
        kind = ACTUATORS.get(r - s_order)
        if kind is None:
            raise DesignError(f"no VFA actuator model for relative degree {r}"
                              + (f" with sensor order {s_order}" if s_order else ""))
        plant = plant_from_trim_point(dict(point), kind,
                                      **actuator_params(ORDER_OF_NAME[kind], **act), **sen_kw)
        extra = {**(SENSOR_TABLE_PARAMS.get(name, {}) if s_order else {}),
                 **dict(params.get(name) or {})}
        rec = DESIGNS[name](plant, **table_params(name, plant, extra))
        spr = getattr(rec, "spr", None)
        if spr is None or not spr.certified:
            raise DesignError(
                f"{name} at eta0={point.get('eta0_deg')} deg, etadot0="
                f"{point.get('etadot0_deg_s')} deg/s is not certified: "
                f"{getattr(spr, 'reason', 'no certificate')}")
        out[name] = rec
    return out


def _actuator_label(design: str) -> str:
    """``"none"``, ``"first order"``, ... : the nominal actuator of table design ``rdN``."""
    kind = ACTUATORS.get(int(design[2:])) if design[2:].isdigit() else None
    return "none" if kind in (None, "none") else f"{kind} order"


def build_tables(grid: Mapping[str, Any], designs: Sequence[str] = TABLE_DESIGNS,
                 params: Mapping[str, Mapping[str, Any]] | None = None,
                 actuator: Mapping[str, Any] | None = None,
                 progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The tables document (module docstring) for a loaded ``trim_grid.json`` dict."""
    points = grid.get("points") if isinstance(grid, Mapping) else None
    if not isinstance(points, list) or not points:
        raise DesignError("trim grid has no 'points' list")
    rows = []
    for i, pt in enumerate(points):
        recs = design_point(pt, designs, params, actuator)
        rows.append({"eta0_deg": float(pt["eta0_deg"]),
                     "etadot0_deg_s": float(pt["etadot0_deg_s"]),
                     "designs": {k: v.to_dict() for k, v in recs.items()}})
        if progress is not None:
            eps = ", ".join(
                f"{k} eps={getattr(v, 'eps', None) or getattr(v, 'params', {}).get('eps'):.4g}"
                for k, v in recs.items())
            progress(f"[tables] {i + 1}/{len(points)} eta0={pt['eta0_deg']:g} deg "
                     f"etadot0={pt['etadot0_deg_s']:g} deg/s: certified ({eps})")
    rows = to_jsonable(rows)
    meta = {
        "config": {"designs": list(designs), "params": to_jsonable(params or {}),
                   "table_params": to_jsonable({k: TABLE_PARAMS.get(k, {}) for k in designs}),
                   "lqr_weights": {"rule": "Bryson: Q_ii = 1/x_max^2, R = 1/u_max^2 I",
                                   "maxima": {k: dict(TABLE_PARAMS.get(k, {}).get(
                                       "bryson_max", BRYSON_MAX)) for k in designs}},
                   "actuators": {k: _actuator_label(k) for k in designs},
                   "actuator_params": {**NOMINAL_PARAMS, **(actuator or {})},
                   "inputs": {"u_e": "d_ao", "u_a": "d_ec"},
                   "outputs": ["q", "w_eta", "w_Az"]},
        "grid_content_hash": (grid.get("meta") or {}).get("content_hash"),
        "code_version": code_version(),
        "n_points": len(rows),
        "content_hash": content_hash(rows),
    }
    return {"meta": meta, "points": rows}


def write_tables(grid_path: str | os.PathLike, out_dir: str | os.PathLike,
                 designs: Sequence[str] = TABLE_DESIGNS, verbose: bool = True) -> Path:
    """Load the grid (content hash verified), build the tables, write
    ``out_dir/tables.json`` atomically (its ``grid_content_hash`` is the verified one)."""
    grid = read_trim_grid_document(grid_path)
    doc = build_tables(grid, designs,
                       progress=(lambda s: print(s, file=sys.stderr)) if verbose else None)
    doc["meta"]["config"]["grid"] = str(grid_path)
    return write_json_atomic(Path(out_dir) / "tables.json", doc)

