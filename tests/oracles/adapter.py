"""Glue between the product's laws and the oracles' test harness.

* :class:`TimedLaw` - the pre-refactor controller interface (``evaluate(t, xc, y, z_cmd,
  sched)``, ``output(t, ...)`` with ``y=None`` allowed when the law has no feedthrough,
  ``derivative(t, ...)``) around a product :class:`vfa.controller.runtime.Law`, so
  :mod:`.linear_loop` (``simulate``, ``closed_loop_jacobian``) can drive the product law.
  Every other attribute is the law's own.
* :func:`rel_diff` / :func:`agreement` - the comparison rule of the oracle-agreement checks:
  per array, ``max |a - b| / max |b|`` (``max |b| = 0``: the absolute difference).
"""

from __future__ import annotations

import numpy as np

__all__ = ["TimedLaw", "timed", "rel_diff", "agreement"]


class TimedLaw:
    """A product law behind the old ``(t, xc, y, z_cmd, sched)`` interface (module docstring)."""

    def __init__(self, law):
        self.law = law
        # the old interface let a law without feedthrough be asked for u without y; that is
        # only sound if u does not depend on y structurally
        dep = law.rhs.sparsity_jac("y", "u").nnz() > 0
        if dep != law.feedthrough:
            raise ValueError(f"{law.name}: feedthrough = {law.feedthrough}, but u "
                             f"{'depends' if dep else 'does not depend'} on y")

    def __getattr__(self, name):
        return getattr(self.law, name)

    def _y(self, y):
        if y is None:
            if self.law.feedthrough:
                raise ValueError("a law with feedthrough needs y for u")
            return np.zeros(len(self.law.y_names))
        return y

    def evaluate(self, t, xc, y, z_cmd, sched):
        return self.law.evaluate(xc, self._y(y), z_cmd, sched)

    def output(self, t, xc, y, z_cmd, sched):
        return self.law.output(xc, self._y(y), z_cmd, sched)

    def derivative(self, t, xc, y, z_cmd, sched):
        return self.law.derivative(xc, y, z_cmd, sched)

    def __repr__(self) -> str:
        return f"<TimedLaw {self.law!r}>"


def timed(law) -> TimedLaw:
    """:class:`TimedLaw` of ``law``."""
    return TimedLaw(law)


def rel_diff(a, b) -> float:
    """``max |a - b| / max |b|`` (absolute when ``b`` vanishes)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"shapes differ: {a.shape} vs {b.shape}")
    if a.size == 0:
        return 0.0
    scale = float(np.abs(b).max())
    err = float(np.abs(a - b).max())
    return err / scale if scale > 0 else err


def agreement(law, oracle, points) -> tuple[float, float]:
    """Worst ``(rel_diff(u), rel_diff(xc_dot))`` of the product ``law`` against the NumPy
    ``oracle`` over ``points`` = iterable of ``(xc, y, z_cmd, sched)``."""
    worst_u = worst_x = 0.0
    for xc, y, z, s in points:
        u, dx = law.evaluate(xc, y, z, s)
        uo, dxo = oracle.evaluate(0.0, xc, y, z, s)
        worst_u = max(worst_u, rel_diff(u, uo))
        worst_x = max(worst_x, rel_diff(dx, dxo))
    return worst_u, worst_x
