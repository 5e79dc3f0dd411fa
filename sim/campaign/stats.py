"""Small statistics for campaign summaries: Wilson score interval, robust percentiles.

The Wilson 95% interval of a success rate :math:`\\hat p = k/n` (Wilson 1927):

.. math::

    \\frac{\\hat p + z^2/2n}{1 + z^2/n} \\pm \\frac{z}{1 + z^2/n}
    \\sqrt{\\frac{\\hat p (1-\\hat p)}{n} + \\frac{z^2}{4 n^2}}, \\qquad z = 1.959964

Examples
--------
>>> lo, hi = wilson_interval(8, 10)
>>> round(lo, 4), round(hi, 4)
(0.4902, 0.9433)
>>> wilson_interval(0, 0)
(0.0, 1.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["Z95", "percentiles", "wilson_interval"]

#: Two-sided 95% standard normal quantile.
Z95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for ``k`` successes in ``n`` trials (``(0, 1)`` when n = 0)."""
    if n <= 0:
        return (0.0, 1.0)
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n (got k={k}, n={n})")
    p = k / n
    den = 1.0 + z * z / n
    center = (p + z * z / (2 * n)) / den
    half = z / den * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if k == 0 else max(0.0, center - half)  # exact limits (no rounding residue)
    hi = 1.0 if k == n else min(1.0, center + half)
    return (lo, hi)


def percentiles(values: Sequence[float], qs: Sequence[float] = (5, 25, 50, 75, 95)
                ) -> dict[str, float | None]:
    """Percentiles (linear interpolation) and max of the finite values; ``n`` counts them.

    Examples
    --------
    >>> percentiles([1.0, 2.0, 3.0, float("inf")], qs=(50,))
    {'n': 3, 'n_nonfinite': 1, 'p50': 2.0, 'max': 3.0}
    """
    arr = np.asarray([v for v in values if v is not None], dtype=float)
    fin = arr[np.isfinite(arr)]
    out: dict[str, float | None] = {"n": int(fin.size), "n_nonfinite": int(arr.size - fin.size)}
    for q in qs:
        out[f"p{q:g}"] = float(np.percentile(fin, q)) if fin.size else None
    out["max"] = float(fin.max()) if fin.size else None
    return out
