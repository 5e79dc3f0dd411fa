"""Gain scheduling on the measured dihedral: load ``tables.json``, interpolate in eta.

The thesis schedules "the control parameters using real-time eta measurements"
(Sections 5.4, 6.4) without stating the rule. Used here: **piecewise linear interpolation
in eta over the eta0 points of the etadot0 = 0 slice, clamped at the ends** (a measured
eta below the first / above the last eta0 gets the end point's gains). Every numeric
entry of a design record (matrices, vectors, scalars with the same shape at every point)
is interpolated element-wise; non-numeric entries are taken from the nearest point.

Interpolated gains between two grid points are *not* separately certified (each grid
point's design is); the table points themselves are reproduced exactly.

Examples
--------
>>> tab = GainTable.from_dict({"meta": {}, "points": [
...     {"eta0_deg": 10.0, "etadot0_deg_s": 0.0, "designs": {"rd2": {"K": [[0.0]]}}},
...     {"eta0_deg": 11.0, "etadot0_deg_s": 0.0, "designs": {"rd2": {"K": [[2.0]]}}}]})
>>> sch = tab.schedule("rd2")
>>> float(sch.at(10.25)["K"][0, 0]), float(sch.at(13.0)["K"][0, 0])
(0.5, 2.0)
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from vfa.model.provenance import ProvenanceError, read_json, verify_content_hash

from .errors import DesignError

__all__ = ["GainPoint", "GainTable", "Schedule", "load_tables"]


@dataclass(frozen=True)
class GainPoint:
    """One grid point of the tables: ``designs[name]`` is the design's OUT dict."""

    eta0_deg: float
    etadot0_deg_s: float
    designs: Mapping[str, Mapping[str, Any]] = field(repr=False)


@dataclass(frozen=True)
class GainTable:
    """A loaded ``tables.json``."""

    meta: Mapping[str, Any]
    points: tuple[GainPoint, ...]

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> GainTable:
        """Build from the parsed JSON (checks the structure)."""
        if not isinstance(doc, Mapping) or "points" not in doc:
            raise DesignError("tables document lacks 'points'")
        pts = []
        for p in doc["points"]:
            try:
                pts.append(GainPoint(float(p["eta0_deg"]), float(p["etadot0_deg_s"]),
                                     MappingProxyType(dict(p["designs"]))))
            except (KeyError, TypeError, ValueError) as exc:
                raise DesignError(f"malformed tables point: {exc}") from None
        if not pts:
            raise DesignError("tables document has no points")
        return cls(MappingProxyType(dict(doc.get("meta", {}))), tuple(pts))

    @property
    def designs(self) -> tuple[str, ...]:
        """Design names present at every point."""
        names = set(self.points[0].designs)
        for p in self.points[1:]:
            names &= set(p.designs)
        return tuple(sorted(names))

    def schedule(self, design: str, etadot0_deg_s: float = 0.0, tol: float = 1e-9) -> Schedule:
        """The schedule of ``design`` over the eta0 points at ``etadot0_deg_s``."""
        sl = sorted((p for p in self.points if abs(p.etadot0_deg_s - etadot0_deg_s) <= tol),
                    key=lambda p: p.eta0_deg)
        if not sl:
            raise DesignError(f"no table points at etadot0 = {etadot0_deg_s} deg/s")
        if any(design not in p.designs for p in sl):
            raise DesignError(f"design {design!r} missing at some table points")
        etas = np.array([p.eta0_deg for p in sl])
        if np.any(np.diff(etas) <= 0):
            raise DesignError("duplicate eta0 points in the tables slice")
        recs = [p.designs[design] for p in sl]
        numeric: dict[str, np.ndarray] = {}
        other: dict[str, tuple[Any, ...]] = {}
        for key in recs[0]:
            vals = [r.get(key) for r in recs]
            arr = _stack(vals)
            if arr is None:
                other[key] = tuple(vals)
            else:
                numeric[key] = arr
        return Schedule(design, etadot0_deg_s, etas, MappingProxyType(numeric),
                        MappingProxyType(other))


def _stack(vals: Sequence[Any]) -> np.ndarray | None:
    if any(v is None or isinstance(v, (str, bool, dict)) for v in vals):
        return None
    try:
        arrs = [np.asarray(v, dtype=float) for v in vals]
    except (TypeError, ValueError):
        return None
    if any(a.shape != arrs[0].shape for a in arrs):
        return None
    out = np.stack(arrs)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Schedule:
    """Gains of one design as functions of eta (piecewise linear, clamped)."""

    design: str
    etadot0_deg_s: float
    eta_deg: np.ndarray = field(repr=False)
    numeric: Mapping[str, np.ndarray] = field(repr=False)
    other: Mapping[str, tuple[Any, ...]] = field(repr=False)

    @property
    def keys(self) -> tuple[str, ...]:
        """Interpolated entries."""
        return tuple(self.numeric)

    def weights(self, eta_deg: float) -> tuple[int, int, float]:
        """``(i, j, w)``: gains = ``(1 - w) g_i + w g_j`` (clamped)."""
        e = self.eta_deg
        if not math.isfinite(eta_deg):
            raise DesignError(f"measured eta must be finite, got {eta_deg}")
        if eta_deg <= e[0] or e.size == 1:
            return 0, 0, 0.0
        if eta_deg >= e[-1]:
            return e.size - 1, e.size - 1, 0.0
        j = int(np.searchsorted(e, eta_deg, side="right"))
        i = j - 1
        return i, j, float((eta_deg - e[i]) / (e[j] - e[i]))

    def at(self, eta_deg: float, keys: Sequence[str] | None = None) -> dict[str, Any]:
        """Gains at the measured ``eta_deg`` (degrees): numeric entries interpolated,
        the others from the nearest point.

        Examples
        --------
        >>> s = Schedule("x", 0.0, np.array([0.0, 1.0]), {"k": np.array([0.0, 4.0])}, {})
        >>> s.at(0.25)["k"]
        1.0
        """
        i, j, w = self.weights(float(eta_deg))
        out: dict[str, Any] = {}
        for k in (keys or self.numeric.keys()):
            if k not in self.numeric:
                raise DesignError(f"{k!r} is not a numeric table entry of {self.design}")
            a = self.numeric[k]
            v = (1.0 - w) * a[i] + w * a[j]
            out[k] = float(v) if np.ndim(v) == 0 else v
        if keys is None:
            near = j if w >= 0.5 else i
            for k, vals in self.other.items():
                out[k] = vals[near]
        return out


def load_tables(path: str | os.PathLike) -> GainTable:
    """Load ``tables.json`` (``vfa tables``) into a :class:`GainTable`, its content hash
    verified.

    Raises
    ------
    ProvenanceError
        (a ``ValueError``) unreadable, not a tables file, or edited after it was written.
    """
    doc = read_json(path, "gain tables")
    if not isinstance(doc, dict) or "points" not in doc or "meta" not in doc:
        raise ProvenanceError(f"{path}: not a tables.json of `vfa tables` (needs 'meta' and "
                              "'points')")
    verify_content_hash(doc["meta"], doc["points"], path, "gain tables")
    try:
        return GainTable.from_dict(doc)
    except DesignError as exc:
        raise ProvenanceError(f"{path}: {exc}") from None
