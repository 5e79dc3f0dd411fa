"""Many bracketed roots of one frequency response at once (the margin crossovers).

A loop with lightly damped modes has dozens of phase crossovers; refining each by its own
Brent search costs ~10 point evaluations of ``L(j omega)`` apiece, each one pass over the
loop's Schur form. :func:`batched_roots` advances every bracket together - one batched
evaluation (all brackets' points in one call, the cost of about one point) per step - by
regula falsi with the Illinois modification and a bisection step whenever a bracket has not
halved in three steps (so it converges at least linearly), to the tolerance the Brent
searches used (``1e-13`` in the variable).

Examples
--------
>>> import numpy as np
>>> f = lambda x: np.cos(x)                  # roots pi/2, 3 pi/2 in two grid intervals
>>> grid = np.linspace(0.0, 6.0, 7)
>>> [round(r, 12) for r in batched_roots(f, grid, [1, 4])]
[1.570796326795, 4.712388980385]
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["batched_roots", "XTOL"]

#: Absolute tolerance of the roots (the bracket width at which a search stops).
XTOL = 1e-13


def _brackets(f, x: np.ndarray, idx: Sequence[int]) -> tuple[list, dict[int, float]]:
    """For each grid interval ``idx[k]`` the first of ``(i, i+1)``, ``(i-1, i+1)``,
    ``(i, i+2)`` whose end values (one batched evaluation) bracket a root, or None."""
    last = len(x) - 1
    cands = [[(i, i + 1), (max(i - 1, 0), i + 1), (i, min(i + 2, last))] for i in idx]
    pts = sorted({j for c in cands for ab in c for j in ab})
    vals = dict(zip(pts, np.asarray(f(x[pts]), dtype=float), strict=True)) if pts else {}
    out = []
    for c in cands:
        pick = None
        for a, b in c:
            fa, fb = vals[a], vals[b]
            if np.isfinite(fa) and np.isfinite(fb) and (fa == 0 or fb == 0 or fa * fb < 0):
                pick = (a, b)
                break
        out.append(pick)
    return out, vals


def batched_roots(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, idx: Sequence[int],
                  xtol: float = XTOL, max_steps: int = 200) -> list[float | None]:
    """A root of ``f`` in each grid interval ``[x[i], x[i+1]]``, ``i`` in ``idx``, where the
    grid values changed sign.

    ``f`` maps an array of points to an array of values (one batched evaluation per step).
    The grid values a caller found the sign change with may differ from ``f``'s point values
    by rounding: as in the per-crossing Brent searches, when the point values do not bracket
    a root there the interval is widened by one grid point on either side; no bracket ->
    None. A root is returned when its bracket is at most ``2 xtol`` wide (or ``f`` is exactly
    zero there).
    """
    x = np.asarray(x, dtype=float)
    picks, vals = _brackets(f, x, list(idx))
    out: list[float | None] = [None] * len(picks)
    live = [k for k, p in enumerate(picks) if p is not None]
    if not live:
        return out
    a = np.array([x[picks[k][0]] for k in live])
    b = np.array([x[picks[k][1]] for k in live])
    fa = np.array([vals[picks[k][0]] for k in live])
    fb = np.array([vals[picks[k][1]] for k in live])
    root = np.full(len(live), np.nan)
    root[fa == 0] = a[fa == 0]
    root[(fb == 0) & np.isnan(root)] = b[(fb == 0) & np.isnan(root)]
    side = np.zeros(len(live), dtype=int)        # +1: a moved last, -1: b moved last
    width0 = b - a                               # width three steps ago
    age = np.zeros(len(live), dtype=int)
    for _ in range(max_steps):
        act = np.isnan(root) & (b - a > 2.0 * xtol)
        if not act.any():
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            xs = b - fb * (b - a) / (fb - fa)
        bisect = (age >= 3) & (b - a > 0.5 * width0)
        bad = ~np.isfinite(xs) | (xs <= a) | (xs >= b) | bisect
        xs = np.where(bad, 0.5 * (a + b), xs)
        renew = age >= 3
        width0 = np.where(renew, b - a, width0)
        age = np.where(renew, 0, age + 1)
        fx = np.full(len(live), np.nan)
        fx[act] = np.asarray(f(xs[act]), dtype=float)
        zero = act & (fx == 0)
        root[zero] = xs[zero]
        left = act & ~zero & (np.sign(fx) == np.sign(fa))   # root in [xs, b]
        right = act & ~zero & ~left                         # root in [a, xs]
        fb = np.where(left & (side == 1), 0.5 * fb, fb)     # Illinois: a moved twice
        fa = np.where(right & (side == -1), 0.5 * fa, fa)
        a, fa = np.where(left, xs, a), np.where(left, fx, fa)
        b, fb = np.where(right, xs, b), np.where(right, fx, fb)
        side = np.where(left, 1, np.where(right, -1, side))
    done = np.isnan(root)
    root[done] = np.where(np.abs(fa[done]) <= np.abs(fb[done]), a[done], b[done])
    for j, k in enumerate(live):
        out[k] = float(root[j])
    return out
