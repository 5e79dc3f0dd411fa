"""Oracle gain scheduling (NumPy): fixed gains and linear interpolation in the measured
dihedral between design points, clamped at the ends - an independent implementation of
``vfa.controller.runtime.schedule`` (the product's is symbolic, in CasADi)."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from vfa.controller.runtime.gains import (  # noqa: F401  (re-exported for the oracles)
    LAW_ARRAYS,
    LawMatrices,
    law_matrices_from_dict,
    law_matrices_from_record,
)


def interpolate(a: LawMatrices, b: LawMatrices, w: float) -> LawMatrices:
    """``(1 - w) a + w b`` entry-wise (same structure)."""
    out = copy.copy(a)
    for k in LAW_ARRAYS:
        x, y = getattr(a, k), getattr(b, k)
        if x is not None:
            object.__setattr__(out, k, (1.0 - w) * x + w * y)
    object.__setattr__(out, "coeffs", tuple((1.0 - w) * x + w * y
                                            for x, y in zip(a.coeffs, b.coeffs, strict=True)))
    return out


@dataclass(frozen=True, eq=False)
class FixedMatrices:
    """Fixed gains: ``at(sched)`` ignores the scheduling variable."""

    point: LawMatrices
    scheduled: bool = False

    def at(self, sched: float) -> LawMatrices:
        return self.point

    @property
    def reference(self) -> LawMatrices:
        return self.point


@dataclass(frozen=True, eq=False)
class ScheduledMatrices:
    """Design points tabulated in the scheduling variable, linearly interpolated, clamped."""

    breakpoints: Sequence[float]
    points: Sequence[LawMatrices]
    scheduled: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "breakpoints", tuple(float(b) for b in self.breakpoints))
        object.__setattr__(self, "points", tuple(self.points))

    @property
    def reference(self) -> LawMatrices:
        return self.points[0]

    def at(self, sched: float) -> LawMatrices:
        bp = self.breakpoints
        s = float(sched)
        if s <= bp[0] or len(bp) == 1:
            return self.points[0]
        if s >= bp[-1]:
            return self.points[-1]
        k = int(np.searchsorted(bp, s, side="right")) - 1
        w = (s - bp[k]) / (bp[k + 1] - bp[k])
        return interpolate(self.points[k], self.points[k + 1], w)


def schedule_from_table(table: Any, design: str, etadot0_deg_s: float = 0.0,
                        tol: float = 1e-9) -> ScheduledMatrices:
    """Schedule of ``design`` over the eta0 points of a ``GainTable`` (grid in rad)."""
    pts = sorted((p for p in table.points if abs(p.etadot0_deg_s - etadot0_deg_s) <= tol),
                 key=lambda p: p.eta0_deg)
    return ScheduledMatrices(tuple(np.deg2rad(p.eta0_deg) for p in pts),
                             tuple(law_matrices_from_dict(dict(p.designs[design])) for p in pts))
