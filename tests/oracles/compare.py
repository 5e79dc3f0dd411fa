"""Comparison of two simulator records (Python vs compiled backend) to a relative tolerance."""

from __future__ import annotations

import numpy as np

#: The time-series arrays of a SimResult every backend comparison checks.
ARRAYS = ("t", "x", "u", "y", "z", "z_cmd", "params", "delta", "delta_rate", "surf")


def rel(a: np.ndarray, b: np.ndarray) -> float:
    """``max |a - b| / max |a|`` (relative to the first record)."""
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


def assert_records_agree(rp, rc, tol: float, ends: tuple[str, ...] = ("x_final", "xc_final"),
                         arrays: tuple[str, ...] = ARRAYS) -> None:
    """Both records stay inside the envelope, have the same steps and time grid, finite
    arrays, and agree to ``tol`` relative per array and per end state in ``ends``."""
    assert not rp.diverged and not rc.diverged, (rp.reason, rc.reason)
    assert rp.n_steps == rc.n_steps and rp.t[-1] == rc.t[-1]
    for name in arrays:
        a, b = getattr(rp, name), getattr(rc, name)
        assert a.shape == b.shape, name
        if a.size:
            assert np.all(np.isfinite(a)), name
            assert rel(a, b) <= tol, (name, rel(a, b))
    for name in ends:
        assert rel(getattr(rp, name), getattr(rc, name)) <= tol, name
