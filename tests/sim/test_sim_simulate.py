"""Closed loop with a test LQG servo: tracking, divergence, noise reproducibility, wiring."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vfa.sim.metrics import compute_metrics
from vfa.sim.plant import build_plant
from vfa.sim.scenario import SineSpec, UncertaintySpec, load_scenario
from vfa.sim.simulate import envelope_violation, simulate


class Zero:
    name = "zero"
    n_xc = 0
    feedthrough = False
    layout: dict = {}

    def __init__(self, m):
        self.m = m

    def initial_state(self):
        return np.zeros(0)

    def output(self, t, xc, y, z, s):
        return np.zeros(self.m)

    def derivative(self, t, xc, y, z, s):
        return np.zeros(0)

    def adaptive_parameters(self, xc):
        return np.zeros(0)


@pytest.fixture(scope="module")
def ch4_nominal():
    sc = load_scenario("fig4-5a")
    return sc, build_plant(sc)


def test_lqg_servo_tracks_nominal_linear_plant(ch4_nominal, lqg_factory):
    sc, p = ch4_nominal
    res = simulate(sc, lqg_factory(p), plant=p, t_final=120.0)
    m = compute_metrics(res)
    assert not m["diverged"]
    assert m["success"], m["settled_error"]
    assert m["step_size"] == {"az": 1.0}
    # the shaped command is followed: error small well after each step
    late = (res.t > 50.0) & (res.t < 60.0)
    assert np.abs(res.z[late, 0] - 1.0).max() < 0.05


def test_destabilizing_loop_is_flagged(ch4_nominal, lqg_factory):
    sc, p = ch4_nominal
    res = simulate(sc, lqg_factory(p, gain=-3.0), plant=p, t_final=100.0)
    m = compute_metrics(res)
    assert m["diverged"] and not m["success"]
    assert m["diverged_time"] < 100.0 and m["diverged_reason"]
    assert res.t[-1] == pytest.approx(m["diverged_time"])


def test_zero_controller_fails_tracking(ch4_nominal):
    sc, p = ch4_nominal
    m = compute_metrics(simulate(sc, Zero(1), plant=p, t_final=80.0))
    assert not m["diverged"] and not m["success"]
    assert m["settled_error"]["az"] == pytest.approx(1.0, abs=1e-6)


def test_noisy_run_is_bit_reproducible(lqg_factory):
    sc = load_scenario("fig4-5c").replace(t_final=15.0)
    nominal = sc.replace(uncertainty=UncertaintySpec(states=sc.uncertainty.states))
    p = build_plant(nominal)
    c = lqg_factory(p)
    a = simulate(nominal, c, plant=p)
    b = simulate(nominal, c, plant=p)
    other = simulate(nominal, c, plant=p, seed=2)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y)
    assert not np.array_equal(a.x, other.x)
    # the measurement noise has the requested std (0.15 deg/s on q, 0.15 ft/s^2 on A_z)
    y_noise = a.y - np.column_stack([a.x[:, p.index("q")], a.z[:, 0]])
    assert np.std(y_noise[:, 0]) == pytest.approx(math.radians(0.15), rel=0.15)
    assert np.std(y_noise[:, 1]) == pytest.approx(0.15, rel=0.15)


def test_output_sine_reaches_the_controller(ch4_nominal):
    sc, p = ch4_nominal
    sc2 = sc.replace(sine=SineSpec(amplitude=0.2, frequency_rad_s=2.0, inputs=False,
                                   outputs=True, unit="deg"))
    res = simulate(sc2, Zero(1), plant=p, t_final=5.0)
    assert res.y[:, 0] == pytest.approx(math.radians(0.2) * np.sin(2.0 * res.t), abs=1e-15)
    assert res.y[:, 1] == pytest.approx(0.2 * np.sin(2.0 * res.t), abs=1e-15)


@pytest.mark.parametrize(
    ("env", "word"),
    [([30, 0.6, 0, 0.2], "alpha"), ([30, 0.1, 0, 0.8], "eta"), ([30, 0.1, -1.2, 0.2], "q"),
     ([9, 0.1, 0, 0.2], "V"), ([61, 0.1, 0, 0.2], "V"), ([np.nan, 0.1, 0, 0.2], "non-finite")],
)
def test_envelope(env, word):
    assert word in envelope_violation(np.array(env, dtype=float))
    assert envelope_violation(np.array([30.0, 0.1, 0.0, 0.2])) == ""
