"""Why some chapter 5/6 labels differ from the thesis (sim/NOTES.md "Chapter 5 labels", "Chapter
6 labels"):
the frozen loop of each law at its initial parameters, on the true plant (the nonlinear
model with the scenario's actuators) linearized at the trim of each commanded dihedral.

Measured (closed-loop eigenvalue of largest real part, 1/s, at its frequency, rad/s):

============  ===============  ==================  ==================
case          eta0 = 10 deg    11 deg              12 deg
============  ===============  ==================  ==================
fig5-1b rd1   -0.033           -0.0077 @ 1.82      +0.033 @ 1.84
fig5-1c rd1   -0.030 @ 1.77    +0.0035 @ 1.78      +0.044 @ 1.80
fig5-1b base  -0.089 @ 1.42    -0.085 @ 1.42       -0.085 @ 1.42
fig6-1a rd1   +0.016 @ 1.78    +0.059 @ 1.80       +0.110 @ 1.81
fig6-1a base  -0.032           -0.032              -0.032
fig6-1b base  -0.0038 @ 1.60   +0.041 @ 1.54       +0.104 @ 1.44
fig6-1b rd1   +0.0030 @ 2.04   +0.059 @ 2.08       +0.125 @ 2.12
fig6-1c base  -0.031           -0.0062 @ 1.75      +0.025 @ 1.76
fig6-1c rd1   -0.021 @ 1.75    +0.013 @ 1.76       +0.055 @ 1.77
============  ===============  ==================  ==================

(rd2's and rd3's initial loops are their baselines'.) Every baseline and rd1 label of
chapters 5 and 6 follows this table: a law whose initial loop is unstable at a commanded
dihedral fails, except rd1 on fig6-1b (bounded, settled A_z error 0.13 ft/s^2: fails on
the 5 % rule) - and rd3 on fig6-1b, whose adaptation stabilises the baseline's unstable
11 and 12 deg loops (the thesis' main claim, reproduced).

rd1 is designed for the actuator-free plant (Lemma 4.2 needs rank(CB) = m); with the slowed
first-order actuators at 12 deg, and with the nominal second-order actuators already at
10 deg, its initial loop has an unstable ~1.8 rad/s oscillation that gamma = 10 adaptation
does not remove (the parameters move by < 0.2 % before the loop leaves the envelope:
fig5-1b rd1 at 1006 s, 86 s after the 12 deg command; fig6-1a rd1 at 363 s). The
chapter-5 baseline (the rd2 design's observer-based loop) stays stable with tau = 2 and
4 s on the nonlinear truth, so it cannot fail as in the thesis; with the injected Lambda*,
Theta_p* of the stress family its short period is unstable (+0.057 at 6.9 rad/s,
fig5-1b-injected).
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
from vfa.sim.analysis.snapshot import snapshot_loop
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.scenarios.scenario import load_scenario


def _max_re(name: str, kind: str, eta0_deg: float) -> tuple[float, float]:
    """(largest real part, |imaginary part| there) of the frozen loop at its initial state."""
    sc = load_scenario(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        law = build_controller(sc, kind)
    plant = build_plant(sc.replace(plant=dataclasses.replace(sc.plant, eta0_deg=eta0_deg)))
    ev = snapshot_loop(plant, law, law.initial_state(), "t=0", margins=False).closed_loop_eigs
    ev = ev[np.abs(ev) > 1e-9]          # the held / integrator modes at the origin
    i = int(np.argmax(ev.real))
    return float(ev[i].real), abs(float(ev[i].imag))


def test_rd1_on_slow_first_order_actuators_is_unstable_at_12_deg_only():
    """fig5-1b: rd1's initial loop is stable at the reference trim, unstable at the 12 deg
    command (a ~1.8 rad/s oscillation): the divergence after 920 s is that, not drift."""
    at10, _ = _max_re("fig5-1b", "rd1", 10.0)
    at12, w12 = _max_re("fig5-1b", "rd1", 12.0)
    assert at10 < -0.01
    assert at12 > 0.01 and 1.5 < w12 < 2.2


def test_chapter5_baseline_is_stable_on_the_truth_but_not_with_the_injected_uncertainty():
    """fig5-1b: the baseline's loop is stable at 10 and 12 deg on the nonlinear truth (so it
    tracks, unlike the thesis); with the injected Lambda*, Theta_p* its short period
    (~7 rad/s) is unstable at the reference trim."""
    for eta in (10.0, 12.0):
        assert _max_re("fig5-1b", "baseline", eta)[0] < -0.05
    re_inj, w_inj = _max_re("fig5-1b-injected", "baseline", 10.0)
    assert re_inj > 0.02 and 6.0 < w_inj < 8.0


@pytest.mark.parametrize("kind", ["rd1", "baseline"])
def test_fig6_1a_rd1_starts_on_an_unstable_loop(kind):
    """fig6-1a (nominal second-order actuators 1 rad/s, 0.7): rd1's initial loop is unstable
    at the reference trim, the chapter-6 baseline's (the rd3 design) is not."""
    re, w = _max_re("fig6-1a", kind, 10.0)
    if kind == "rd1":
        assert re > 0.005 and 1.5 < w < 2.2
    else:
        assert re < -0.01


def test_fig6_1c_initial_loop_is_unstable_at_12_deg():
    """fig6-1c (slow actuators 0.5 rad/s, 2): the chapter-6 baseline's loop - rd3's initial
    loop - is stable at 10 deg and unstable at 12 deg (~1.76 rad/s). The baseline leaves the
    envelope (1237 s); rd3 stays bounded but oscillates in the 12 deg segments (eta
    0.89 deg peak-to-peak in the last 10 s of 1150-1380 s): its "fails" label."""
    assert _max_re("fig6-1c", "baseline", 10.0)[0] < -0.01
    re12, w12 = _max_re("fig6-1c", "baseline", 12.0)
    assert re12 > 0.01 and 1.5 < w12 < 2.0

