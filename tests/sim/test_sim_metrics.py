"""Metrics: settled errors per segment, success threshold, step sizes."""

from __future__ import annotations

import numpy as np
from vfa.sim.analysis.metrics import settled_errors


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


def test_unjudged_reason_needs_a_complete_command_segment():
    from vfa.sim.analysis.metrics import unjudged_reason

    steps = np.array([30.0, 90.0, 130.0])
    # before the first step, and between the first step and the next change: not judged
    for t_end in (20.0, 29.9, 60.0, 89.9):
        why = unjudged_reason(steps, t_end)
        assert why is not None and why.startswith(f"run ends at {t_end:g} s before the first")
        assert "first command step at 30 s, segment complete at 90 s" in why
    assert unjudged_reason(steps, 90.0) is None and unjudged_reason(steps, 600.0) is None
    # a single step: complete after the 10 s settling window
    assert unjudged_reason(np.array([10.0]), 19.0) is not None
    assert unjudged_reason(np.array([10.0]), 20.0) is None
    assert "commands no step" in unjudged_reason(np.array([]), 100.0)
    assert "commands no step" in unjudged_reason(np.array([0.0]), 100.0)


def test_run_that_ends_before_the_first_command_segment_is_not_judged(tmp_path, capsys):
    """`vfa sim fig6-1b --t-final 20` used to report success: true (nothing commanded yet)."""
    import json

    from vfa.sim.cli import main

    out = tmp_path / "run"
    assert main(["sim", "fig6-1b", "--controller", "baseline", "--t-final", "20",
                 "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert not m["diverged"] and m["success"] is None
    assert m["success_reason"].startswith("run ends at 20 s before the first command segment "
                                          "is complete (first command step at 230 s")
    assert json.loads(capsys.readouterr().out.splitlines()[0])["success"] is None


def test_integral_abs_error_is_the_exact_integral_of_a_sampled_ramp_and_step():
    """|e| = |t - 5| on [0, 10] integrates to 25 exactly (piecewise linear: trapezoid exact);
    the second channel holds |e| = 0.3 after t = 4 (a kink on a sample): 0.3 * 6."""
    from vfa.sim.analysis.metrics import integral_abs_error

    t = np.linspace(0.0, 10.0, 101)
    zc = np.zeros((t.size, 2))
    z = np.column_stack([t - 5.0, np.where(t >= 4.0, -0.3, 0.0)])
    z[:, 1] = np.where(t >= 4.0, -0.3, (t - 3.9) * -3.0 * (t > 3.9))
    iae = integral_abs_error(t, zc, z)
    assert abs(iae[0] - 25.0) < 1e-12
    assert abs(iae[1] - (0.3 * 6.0 + 0.5 * 0.1 * 0.3)) < 1e-12
