"""Metrics: settled errors per segment, success threshold, step sizes."""

from __future__ import annotations

import numpy as np
from vfa.sim.metrics import settled_errors


def test_settled_error_uses_last_window_of_each_segment():
    t = np.arange(0.0, 60.0, 0.05)
    zc = np.where(t >= 30.0, 1.0, 0.0)[:, None]
    z = zc.copy()
    # a transient right after the step must not count, an offset at the end of segment 1 must
    z[(t >= 30.0) & (t < 35.0)] += 0.5
    z[(t >= 25.0) & (t < 30.0)] += 0.2
    se = settled_errors(t, zc, z, np.array([30.0]), 60.0)
    assert abs(se[0] - 0.1) < 1e-9  # 0.2 over half of the last 10 s of [0, 30)


def test_settled_error_channels_independent():
    t = np.arange(0.0, 20.0, 0.1)
    zc = np.zeros((t.size, 2))
    z = np.column_stack([np.full(t.size, 0.01), np.full(t.size, -0.3)])
    se = settled_errors(t, zc, z, np.array([]), 20.0)
    assert np.allclose(se, [0.01, 0.3])
