"""The trim grid: trims + linearizations over (eta0, etadot0), and its JSON file.

Defaults are the thesis grid (Sec. 5.3): V0 = 30 ft/s, h0 = 40,000 ft,
``eta0 = 10, 10.5, ..., 12`` deg x ``etadot0 = -0.2, -0.1, ..., 0.2`` deg/s (25 points).
At every eta0 the ``etadot0 = 0`` trim is solved first with the ``hold`` set (default
``DEFAULT_HOLD``); every ``etadot0 != 0`` point is a quasi-trim (spec rule): variables in
``quasi_hold`` held (default none), the rest chosen closest to that eta0's equilibrium.

File format (``trim_grid.json``)::

    {"meta": {...}, "points": [{"eta0_deg", "etadot0_deg_s", "x0", "u0", "A", "B",
      "A6", "B6", "Bd", "Az_C", "Az_D", "Az_C6", "a_z_nonlinear_C", "a_z_nonlinear_D",
      "a_z0", "residual", "xdot", "eigenvalues", "eigenvalues_full", "modes", "held",
      "free", "rule"}, ...]}

units: x0 order ``V alpha h theta q eta etadot`` (ft/s, rad, ft, rad, rad/s, rad, rad/s),
u0 order ``T d_ac d_ao d_ec d_eo`` (lbf, rad); eigenvalues as ``[re, im]`` pairs.
``meta["content_hash"]`` is the sha256 of the canonical JSON of ``points``.

Examples
--------
>>> from vfa.model.dynamics import build_model
>>> grid = trim_grid(build_model("thesis"), eta0_deg=[10.0], etadot0_deg_s=[0.0])
>>> len(grid), grid[0][0].rule
(1, 'square')
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .dynamics import (
    DISTURBANCE_NAMES,
    INPUT_NAMES,
    INPUT_UNITS,
    STATE_NAMES,
    STATE_UNITS,
    VFAModel,
)
from .linearize import STATE_NAMES6, Linearization, linearize
from .provenance import (
    ProvenanceError,
    code_version,
    content_hash,
    read_json,
    verify_content_hash,
    write_json_atomic,
)
from .trim import (
    DEFAULT_HOLD,
    DEFAULT_WEIGHTS,
    TRIM_TOL,
    TRIM_VARIABLES,
    TrimBounds,
    TrimPoint,
    trim,
)

DEFAULT_ETA0_DEG: tuple[float, ...] = (10.0, 10.5, 11.0, 11.5, 12.0)
DEFAULT_ETADOT0_DEG_S: tuple[float, ...] = (-0.2, -0.1, 0.0, 0.1, 0.2)
GRID_FILE = "trim_grid.json"
FORMAT_VERSION = 1

GridEntry = tuple[TrimPoint, Linearization]


def trim_grid(m: VFAModel, eta0_deg: Sequence[float] = DEFAULT_ETA0_DEG,
              etadot0_deg_s: Sequence[float] = DEFAULT_ETADOT0_DEG_S, *, V0: float = 30.0,
              h0: float = 40_000.0, hold: Mapping[str, float] | None = None,
              quasi_hold: Mapping[str, float] | None = None,
              bounds: TrimBounds | None = None,
              progress: Callable[[int, int, TrimPoint], None] | None = None
              ) -> list[GridEntry]:
    """Trim and linearize the model on the grid ``eta0_deg x etadot0_deg_s``.

    Parameters
    ----------
    m : VFAModel
    eta0_deg : sequence of float
        Dihedral values (deg).
    etadot0_deg_s : sequence of float
        Dihedral rates (deg/s).
    V0, h0 : float
        Airspeed (ft/s) and altitude (ft).
    hold : mapping, optional
        Held variables (rad, lbf) of the ``etadot0 = 0`` trims; default ``DEFAULT_HOLD``.
    quasi_hold : mapping, optional
        Held variables of the ``etadot0 != 0`` quasi-trims (default: none held).
    bounds : TrimBounds, optional
    progress : callable, optional
        Called as ``progress(k, n, trim_point)`` after each point (k = 1..n).

    Returns
    -------
    list of (TrimPoint, Linearization)
        Ordered eta0-major, etadot0-minor.

    Raises
    ------
    TrimInfeasibleError
        At the first point that cannot be trimmed.
    """
    etas = [float(e) for e in eta0_deg]
    rates = [float(r) for r in etadot0_deg_s]
    if not etas or not rates:
        raise ValueError("trim grid needs at least one eta0 and one etadot0 value")
    out: list[GridEntry] = []
    n, k = len(etas) * len(rates), 0
    for eta_deg in etas:
        eta0 = math.radians(eta_deg)
        base = trim(m, V0, h0, eta0, 0.0, hold, bounds=bounds)
        for rate_deg in rates:
            if rate_deg == 0.0:
                tp = base
            else:
                tp = trim(m, V0, h0, eta0, math.radians(rate_deg),
                          {} if quasi_hold is None else quasi_hold,
                          reference=base.z, bounds=bounds)
            out.append((tp, linearize(m, tp)))
            k += 1
            if progress is not None:
                progress(k, n, tp)
    return out


def _c(a) -> list:
    return [[float(z.real), float(z.imag)] for z in np.asarray(a).ravel()]


def point_record(tp: TrimPoint, lin: Linearization) -> dict:
    """JSON-friendly record of one grid point."""
    return {
        "eta0_deg": math.degrees(tp.eta0),
        "etadot0_deg_s": math.degrees(tp.etadot0),
        "x0": tp.x0.tolist(), "u0": tp.u0.tolist(), "xdot": tp.xdot.tolist(),
        "residual": tp.residual, "held": dict(tp.held), "free": list(tp.free),
        "rule": tp.rule,
        "A": lin.A.tolist(), "B": lin.B.tolist(), "Bd": lin.Bd.tolist(),
        "A6": lin.A6.tolist(), "B6": lin.B6.tolist(),
        "Az_C": lin.Az_C.tolist(), "Az_D": lin.Az_D.tolist(), "Az_C6": lin.Az_C6.tolist(),
        "a_z_nonlinear_C": lin.a_z_nonlinear_C.tolist(),
        "a_z_nonlinear_D": lin.a_z_nonlinear_D.tolist(), "a_z0": lin.a_z0,
        "eigenvalues": _c(lin.eigenvalues), "eigenvalues_full": _c(lin.eigenvalues_full),
        "modes": [md.as_dict() for md in lin.modes],
    }


def grid_meta(m: VFAModel, grid: Sequence[GridEntry], *, V0: float, h0: float,
              hold: Mapping[str, float] | None, quasi_hold: Mapping[str, float] | None,
              bounds: TrimBounds | None) -> dict:
    """The ``meta`` block (config, rules, units, code version)."""
    b = TrimBounds() if bounds is None else bounds
    return {
        "format": "vfa.trim_grid", "format_version": FORMAT_VERSION,
        "variant": m.variant, "conventions": m.conventions.as_dict(),
        "parameters": m.params.as_dict(),
        "V0_ft_s": V0, "h0_ft": h0,
        "eta0_deg": sorted({math.degrees(tp.eta0) for tp, _ in grid}),
        "etadot0_deg_s": sorted({math.degrees(tp.etadot0) for tp, _ in grid}),
        "rules": {
            "trim_state": "x0 = [V0, alpha, h0, theta = alpha, q = 0, eta0, etadot0]",
            "trim_equations": "Vdot = alphadot = qdot = etaddot = 0",
            "hold": dict(DEFAULT_HOLD if hold is None else hold),
            "quasi_trim": ("etadot0 != 0: variables in quasi_hold held, the others closest "
                           "to the etadot0 = 0 trim at the same eta0 in sum w_j (z_j - z0_j)^2"),
            "quasi_hold": dict({} if quasi_hold is None else quasi_hold),
            "weights": dict(DEFAULT_WEIGHTS), "trim_variables": list(TRIM_VARIABLES),
            "residual": "max_k |xdot_k - xdot_target_k| over all 7 states",
            "tolerance": TRIM_TOL,
            "bounds": {"alpha": list(b.alpha), "T": list(b.T), "surface": list(b.surface)},
            "A_z": "thesis linear output: Az_C[alpha] = V0 A[alpha, alpha], Az_D = V0 B[alpha, :]",
            "a_z_nonlinear": "specific force along centre-body z (ft/s^2, positive down)",
        },
        "state_names": list(STATE_NAMES), "state_units": list(STATE_UNITS),
        "state_names6": list(STATE_NAMES6),
        "input_names": list(INPUT_NAMES), "input_units": list(INPUT_UNITS),
        "disturbance_names": list(DISTURBANCE_NAMES),
        "fields": {
            "x0": "trim state, order state_names (units state_units)",
            "u0": "trim input, order input_names (units input_units)",
            "A, B, Bd": "exact Jacobians of f w.r.t. x (7x7), u (7x5), gusts d (7x2)",
            "A6, B6": "h row and column removed (states state_names6), the thesis' (2.12) form",
            "Az_C, Az_D": "thesis linear A_z output on x (1x7) and u (1x5); Az_C6 on state_names6",
            "a_z_nonlinear_C, a_z_nonlinear_D": "Jacobians of the nonlinear normal acceleration",
            "a_z0": "nonlinear normal acceleration at the trim (ft/s^2)",
            "eigenvalues": "of A6, [re, im], least stable first; eigenvalues_full: of A",
            "modes": "named modes of A6 (participation factors), see vfa.model.modes",
            "residual": "max |xdot - xdot_target| at (x0, u0)",
        },
        "code_version": code_version(),
    }


def write_trim_grid(path: str | os.PathLike, m: VFAModel, grid: Sequence[GridEntry], *,
                    V0: float = 30.0, h0: float = 40_000.0,
                    hold: Mapping[str, float] | None = None,
                    quasi_hold: Mapping[str, float] | None = None,
                    bounds: TrimBounds | None = None) -> Path:
    """Write ``grid`` as JSON atomically (temp file + rename); return the path."""
    path = Path(path)
    points = [point_record(tp, lin) for tp, lin in grid]
    meta = grid_meta(m, grid, V0=V0, h0=h0, hold=hold, quasi_hold=quasi_hold, bounds=bounds)
    meta["content_hash"] = content_hash(points)
    return write_json_atomic(path, {"meta": meta, "points": points})


@dataclass(frozen=True, eq=False)
class GridRecord:
    """One point of a loaded trim grid (arrays as numpy, eigenvalues complex).

    Attributes mirror the JSON keys; see the module docstring for units.
    """

    eta0_deg: float
    etadot0_deg_s: float
    x0: np.ndarray = field(repr=False)
    u0: np.ndarray = field(repr=False)
    A: np.ndarray = field(repr=False)
    B: np.ndarray = field(repr=False)
    A6: np.ndarray = field(repr=False)
    B6: np.ndarray = field(repr=False)
    Bd: np.ndarray = field(repr=False)
    Az_C: np.ndarray = field(repr=False)
    Az_D: np.ndarray = field(repr=False)
    Az_C6: np.ndarray = field(repr=False)
    a_z_nonlinear_C: np.ndarray = field(repr=False)
    a_z_nonlinear_D: np.ndarray = field(repr=False)
    a_z0: float
    residual: float
    eigenvalues: np.ndarray = field(repr=False)
    eigenvalues_full: np.ndarray = field(repr=False)
    modes: tuple = field(repr=False)
    held: dict = field(repr=False)
    free: tuple = field(repr=False)
    rule: str = ""


@dataclass(frozen=True)
class TrimGridFile:
    """A loaded ``trim_grid.json``: ``meta`` dict and the point records."""

    meta: dict
    points: tuple[GridRecord, ...]

    def at(self, eta0_deg: float, etadot0_deg_s: float = 0.0, tol: float = 1e-9) -> GridRecord:
        """The record at (eta0_deg, etadot0_deg_s)."""
        for r in self.points:
            if abs(r.eta0_deg - eta0_deg) <= tol and abs(r.etadot0_deg_s - etadot0_deg_s) <= tol:
                return r
        raise KeyError(f"no grid point at eta0={eta0_deg} deg, etadot0={etadot0_deg_s} deg/s")


def read_trim_grid_document(path: str | os.PathLike, verify: bool = True) -> dict:
    """The parsed ``trim_grid.json`` (``meta`` + ``points`` dicts), its content hash
    verified (:class:`~vfa.model.provenance.ProvenanceError` if the file was edited)."""
    doc = read_json(path, "trim grid")
    if not isinstance(doc, dict) or "meta" not in doc or "points" not in doc:
        raise ProvenanceError(f"{path}: not a trim grid file (needs 'meta' and 'points')")
    if verify:
        verify_content_hash(doc["meta"], doc["points"], path, "trim grid")
    return doc


def load_trim_grid(path: str | os.PathLike, verify: bool = True) -> TrimGridFile:
    """Load ``trim_grid.json``; with ``verify`` check the content hash.

    Raises
    ------
    ProvenanceError
        (a ``ValueError``) unreadable file, not a trim grid, or a content hash that does
        not match its points (the file was edited).
    """
    doc = read_trim_grid_document(path, verify)
    recs = []
    for p in doc["points"]:
        arr = {k: np.array(p[k], dtype=float) for k in (
            "x0", "u0", "A", "B", "A6", "B6", "Bd", "Az_C", "Az_D", "Az_C6",
            "a_z_nonlinear_C", "a_z_nonlinear_D")}
        eig = {k: np.array([complex(re, im) for re, im in p[k]]) for k in
               ("eigenvalues", "eigenvalues_full")}
        recs.append(GridRecord(eta0_deg=float(p["eta0_deg"]),
                               etadot0_deg_s=float(p["etadot0_deg_s"]), **arr, **eig,
                               a_z0=float(p["a_z0"]), residual=float(p["residual"]),
                               modes=tuple(p["modes"]), held=dict(p["held"]),
                               free=tuple(p["free"]), rule=str(p["rule"])))
    return TrimGridFile(meta=doc["meta"], points=tuple(recs))
