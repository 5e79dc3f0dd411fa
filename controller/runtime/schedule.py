"""The gain schedule: design points tabulated in the measured dihedral, interpolated in CasADi.

The thesis schedules "the control parameters using real-time eta measurements" (Sections
5.4, 6.4) without stating the rule. Ours: every matrix of the design point (incl. the design
plant ``A, B, C`` and the filter coefficients) is interpolated **linearly in the measured
absolute dihedral** between the table points, **clamped** at the ends. It is written once,
with the hat-function basis

.. math::

    G(\\eta) = \\sum_i G_i\\, \\phi_i(c(\\eta)),\\quad c = \\mathrm{clamp}(\\eta, \\eta_0, \\eta_N),
    \\quad \\phi_i(e) = \\max\\big(0, \\min\\big(\\tfrac{e - \\eta_{i-1}}{\\eta_i - \\eta_{i-1}},
    \\tfrac{\\eta_{i+1} - e}{\\eta_{i+1} - \\eta_i}\\big)\\big)

(exactly linear interpolation: a partition of unity on the grid), as branch-free CasADi SX.
The laws evaluate it symbolically (the table entries become constants of the generated C);
numeric values (:meth:`GainSchedule.numeric_at`) come from evaluating the same expression.
Interpolated gains between two grid points are not separately certified; each table point is.

Examples
--------
>>> import casadi as ca, numpy as np
>>> e = ca.SX.sym("e")
>>> w = hat_weights(e, np.array([0.0, 1.0, 3.0]))
>>> f = ca.Function("f", [e], [interpolate_table(w, np.array([[1.0], [3.0], [7.0]]))])
>>> float(f(2.0)), float(f(-5.0)), float(f(9.0))
(5.0, 1.0, 7.0)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import numpy as np
from vfa.model.lazy import lazy_property
from vfa.model.provenance import content_hash

from .gains import LAW_ARRAYS, LawMatrices, law_matrices_from_dict, law_matrices_from_record

__all__ = ["GainSchedule", "hat_weights", "interpolate_table", "as_schedule"]


def hat_weights(sched, grid: np.ndarray) -> list:
    """Weights ``phi_i`` of a clamped linear interpolation on ``grid`` (see module docstring).

    Parameters
    ----------
    sched : casadi.SX
        Scalar scheduling variable.
    grid : ndarray, shape (N,)
        Strictly increasing grid points.
    """
    g = np.asarray(grid, dtype=float).ravel()
    if g.size == 0 or np.any(np.diff(g) <= 0):
        raise ValueError("gain-schedule grid must be non-empty and strictly increasing")
    if g.size == 1:
        return [ca.SX(1.0)]
    c = ca.fmin(ca.fmax(sched, g[0]), g[-1])
    weights = []
    for i in range(g.size):
        if i == 0:
            w = (g[1] - c) / (g[1] - g[0])
        elif i == g.size - 1:
            w = (c - g[i - 1]) / (g[i] - g[i - 1])
        else:
            w = ca.fmin((c - g[i - 1]) / (g[i] - g[i - 1]), (g[i + 1] - c) / (g[i + 1] - g[i]))
        weights.append(ca.fmax(w, 0.0))
    return weights


def interpolate_table(weights: list, table: np.ndarray):
    """``sum_i weights[i] table[i]`` as a dense SX matrix (vectors as columns).

    Entries equal at every grid point are plain constants, so a gain that is not scheduled
    costs nothing at run time.
    """
    t = np.asarray(table, dtype=float)
    if t.shape[0] != len(weights):
        raise ValueError(f"table has {t.shape[0]} grid entries, schedule has {len(weights)}")
    shape = t.shape[1:]
    rows, cols = (1, 1) if not shape else ((shape[0], 1) if len(shape) == 1 else shape)
    flat = t.reshape(t.shape[0], rows, cols)
    out = ca.SX.zeros(rows, cols)
    for r in range(rows):
        for col in range(cols):
            vals = flat[:, r, col]
            if np.all(vals == vals[0]):
                out[r, col] = float(vals[0])
            else:
                acc = ca.SX(0.0)
                for wi, vi in zip(weights, vals, strict=True):
                    if vi != 0.0:
                        acc = acc + wi * float(vi)
                out[r, col] = acc
    return out


@dataclass(frozen=True, eq=False)
class GainSchedule:
    """Design points of one law on a grid of the scheduling variable (absolute eta, rad).

    A single point is a fixed-gain law (``scheduled`` is False).

    Parameters
    ----------
    grid : sequence of float
        Strictly increasing scheduling values (rad).
    points : sequence of LawMatrices
        One design point per grid value, all of the same structure.

    Examples
    --------
    >>> import numpy as np
    >>> mk = lambda k: LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.eye(2)[:, :1],
    ...     C=np.eye(2), Bz=np.array([[0.0], [-1.0]]), K=k * np.ones((1, 2)), L=np.eye(2), d=1)
    >>> S = GainSchedule((0.0, 1.0), (mk(0.0), mk(2.0)))
    >>> S.numeric_at(0.25).K.tolist(), S.numeric_at(5.0).K.tolist()
    ([[0.5, 0.5]], [[2.0, 2.0]])
    """

    grid: Sequence[float]
    points: Sequence[LawMatrices]

    def __post_init__(self) -> None:
        grid = tuple(float(b) for b in self.grid)
        pts = tuple(self.points)
        if len(grid) != len(pts) or not grid:
            raise ValueError("a gain schedule needs one design point per grid value")
        if any(b <= a for a, b in zip(grid, grid[1:], strict=False)):
            raise ValueError("gain-schedule grid must be strictly increasing")
        ref = pts[0]
        for p in pts[1:]:
            for f in ("n", "m", "p", "d", "n_p"):
                if getattr(p, f) != getattr(ref, f):
                    raise ValueError(f"gain-schedule design points differ in {f}")
            if len(p.coeffs) != len(ref.coeffs):
                raise ValueError("gain-schedule design points differ in their filters")
            for k in LAW_ARRAYS:
                if (getattr(p, k) is None) != (getattr(ref, k) is None):
                    raise ValueError(f"gain-schedule matrix {k} is present in some points only")
        for e, p in zip(grid, pts, strict=True):
            c = np.asarray(p.coeffs, dtype=float)
            if c.size and not (np.all(c > 0) and np.all(np.roots(c).real < 0)):
                raise ValueError(f"the zero-adding filter pi(s) with coefficients {p.coeffs} "
                                 f"(at eta = {e:g} rad) is not Hurwitz with positive "
                                 "coefficients ((5.11), (6.49))")
        object.__setattr__(self, "grid", grid)
        object.__setattr__(self, "points", pts)

    # -- constructors -----------------------------------------------------------------
    @classmethod
    def fixed(cls, point: LawMatrices) -> GainSchedule:
        """Fixed gains (one point; the scheduling variable is ignored)."""
        return cls((0.0,), (point,))

    @classmethod
    def from_pairs(cls, pairs: Sequence[tuple[float, Any]]) -> GainSchedule:
        """From ``(eta_rad, design record | LawMatrices | record dict)`` pairs."""
        items = sorted(((float(e), law_matrices_from_record(r)) for e, r in pairs),
                       key=lambda p: p[0])
        return cls(tuple(e for e, _ in items), tuple(r for _, r in items))

    @classmethod
    def from_table(cls, table: Any, design: str, etadot0_deg_s: float = 0.0,
                   tol: float = 1e-9) -> GainSchedule:
        """The schedule of ``design`` over the ``eta0`` points of a ``GainTable``
        (``tables.json``) at ``etadot0_deg_s``; grid in radians."""
        pts = sorted((p for p in table.points if abs(p.etadot0_deg_s - etadot0_deg_s) <= tol),
                     key=lambda p: p.eta0_deg)
        if not pts:
            raise ValueError(f"no table points at etadot0 = {etadot0_deg_s} deg/s")
        missing = [p.eta0_deg for p in pts if design not in p.designs]
        if missing:
            raise ValueError(f"design {design!r} missing at eta0 = {missing} deg")
        return cls(tuple(np.deg2rad(p.eta0_deg) for p in pts),
                   tuple(law_matrices_from_dict(dict(p.designs[design])) for p in pts))

    # -- structure ----------------------------------------------------------------------
    @property
    def scheduled(self) -> bool:
        """More than one design point."""
        return len(self.grid) > 1

    @property
    def reference(self) -> LawMatrices:
        """Representative design point (dimensions, names, bounds)."""
        return self.points[0]

    @lazy_property
    def tables(self) -> dict[str, np.ndarray]:
        """Name -> values stacked along the grid (``coeffs`` as a row vector)."""
        out = {}
        for k in LAW_ARRAYS:
            if getattr(self.reference, k) is not None:
                out[k] = np.stack([np.asarray(getattr(p, k), dtype=float) for p in self.points])
        if self.reference.coeffs:
            out["coeffs"] = np.stack([np.asarray(p.coeffs, dtype=float)[None, :]
                                      for p in self.points])
        return out

    def content_hash(self) -> str:
        """sha256 of the grid and every tabulated value (part of the codegen cache key)."""
        return content_hash({"grid": list(self.grid),
                             "tables": {k: v.tolist() for k, v in self.tables.items()}})

    # -- evaluation ---------------------------------------------------------------------
    def at(self, sched) -> dict:
        """All design matrices at the symbolic scheduling variable (dict of SX)."""
        w = hat_weights(sched, np.asarray(self.grid))
        return {k: interpolate_table(w, v) for k, v in self.tables.items()}

    def at_gains(self, sched, keys: Sequence[str]) -> tuple[Any, dict, np.ndarray]:
        """The matrices ``keys`` at the symbolic ``sched`` as expressions of a symbolic gain
        vector instead of constants: ``(gains, {key: SX}, values)``, ``values`` the numbers
        of ``gains`` (every table entry at every grid point, column-major per matrix), so
        that the expressions at ``values`` are :meth:`at`'s up to the summation order of
        the interpolation (the same for a fixed-gain schedule). Only the grid is built in.

        Examples
        --------
        >>> import numpy as np
        >>> mk = lambda k: LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.eye(2)[:, :1],
        ...     C=np.eye(2), Bz=np.array([[0.0], [-1.0]]), K=k * np.ones((1, 2)), L=np.eye(2), d=1)
        >>> S = GainSchedule((0.0, 1.0), (mk(0.0), mk(2.0)))
        >>> g, M, v = S.at_gains(ca.SX.sym("s"), ("K",))
        >>> g.numel(), v.tolist()
        (4, [0.0, 0.0, 2.0, 2.0])
        """
        w = hat_weights(sched, np.asarray(self.grid))
        tables = [(k, self.tables[k]) for k in keys]
        n = sum(t[0].size for _, t in tables) * len(w)
        gains = ca.SX.sym("gains", n)
        out, values, at = {}, [], 0
        for k, t in tables:
            rows, cols = t.shape[1], t.shape[2]
            acc = None
            for wi, ti in zip(w, t, strict=True):
                G = ca.reshape(gains[at: at + rows * cols], rows, cols)
                values.append(np.asarray(ti, dtype=float).ravel(order="F"))
                at += rows * cols
                acc = wi * G if acc is None else acc + wi * G
            out[k] = acc
        return gains, out, np.concatenate(values) if values else np.zeros(0)

    @lazy_property
    def _numeric(self) -> ca.Function:
        s = ca.SX.sym("sched")
        vals = self.at(s)
        return ca.Function("gain_schedule", [s], list(vals.values()), ["sched"], list(vals))

    def numeric_at(self, eta: float) -> LawMatrices:
        """The design point at the measured ``eta`` (rad): :meth:`at` evaluated."""
        if not np.isfinite(eta):
            raise ValueError(f"scheduling variable must be finite, got {eta}")
        vals = dict(zip(self._numeric.name_out(), self._numeric(float(eta)), strict=True))
        kw = {k: np.array(vals[k]) for k in LAW_ARRAYS if k in vals}
        if "coeffs" in vals:
            kw["coeffs"] = tuple(np.array(vals["coeffs"]).ravel())
        return replace(self.reference, **kw)


def as_schedule(design_or_tables: Any, table_design: str | None = None) -> GainSchedule:
    """A :class:`GainSchedule` from what :func:`~.factory.make_controller` accepts: a
    schedule, a design record / ``LawMatrices`` / record dict (fixed gains), a
    ``GainTable`` (``table_design`` over its ``etadot0 = 0`` slice) or ``(eta, record)``
    pairs."""
    if isinstance(design_or_tables, GainSchedule):
        return design_or_tables
    if hasattr(design_or_tables, "points") and hasattr(design_or_tables, "designs"):
        if table_design is None:
            raise ValueError("a gain table needs the design to schedule (table_design=...)")
        return GainSchedule.from_table(design_or_tables, table_design)
    if isinstance(design_or_tables, Sequence) and not isinstance(design_or_tables, str | dict):
        return GainSchedule.from_pairs(design_or_tables)
    return GainSchedule.fixed(law_matrices_from_record(design_or_tables))
