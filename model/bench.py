"""Benchmarks of the model layer (``make bench``); speed is never asserted in tests.

``run()`` returns ``(label, value, unit)`` rows: model build time, wall time of the default
25-point thesis trim grid (trims + linearizations, target < 5 s on 2 cores), and the cost of
single numeric calls of ``f``, ``jac`` and ``rk4``.

Examples
--------
>>> rows = run()  # doctest: +SKIP
"""

from __future__ import annotations

import time

import numpy as np

from .dynamics import build_model
from .grid import trim_grid
from .trim import trim


def _per_call(fn, n: int) -> float:
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n


def run() -> list[tuple[str, float, str]]:
    """Run the model benchmarks and return ``(label, value, unit)`` rows."""
    rows: list[tuple[str, float, str]] = []
    t = time.perf_counter()
    m = build_model("thesis")
    rows.append(("model: build_model('thesis') (SX graph + Jacobians)",
                 time.perf_counter() - t, "s"))
    t = time.perf_counter()
    grid = trim_grid(m)
    rows.append((f"model: default trim grid ({len(grid)} points, trim + linearize)",
                 time.perf_counter() - t, "s"))
    tp = trim(m)
    x, u, d = np.array(tp.x0), np.array(tp.u0), np.zeros(m.n_d)
    rows.append(("model: f(x, u, d) numeric call", 1e6 * _per_call(lambda: m.f(x, u, d), 5000),
                 "us"))
    rows.append(("model: jac(x, u, d) numeric call (A, B, Bd)",
                 1e6 * _per_call(lambda: m.jac(x, u, d), 2000), "us"))
    rows.append(("model: rk4(x, u, d, dt) one step",
                 1e6 * _per_call(lambda: m.rk4(x, u, d, 0.01), 5000), "us"))
    return rows


if __name__ == "__main__":
    for label, value, unit in run():
        print(f"{label:<60s} {value:12.4g} {unit}")
