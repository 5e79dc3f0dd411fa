"""Closed loop with a test LQG servo (a Law written in tests/sim/conftest.py): tracking,
divergence, noise reproducibility, wiring, and agreement with the NumPy oracle loop
(tests/oracles/loop.py: the pre-refactor simulator, around NumPy laws)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles.factory import make_oracle
from oracles.loop import oracle_simulate
from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.loop.controllers import build_controller, build_design, law_options
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import BACKENDS, apply_overrides, simulate
from vfa.sim.scenarios.scenario import ScenarioError, SineSpec, UncertaintySpec, load_scenario


class NumpyLQG:
    """The LQG servo's NumPy equations behind the oracle loop's interface."""

    def __init__(self, servo):
        self.servo = servo
        self.n_xc = servo.n_xc

    def initial_state(self):
        return np.zeros(self.n_xc)

    def evaluate(self, t, xc, y, z_cmd, sched):
        return self.servo.output(xc, y, z_cmd, sched), self.servo.derivative(xc, y, z_cmd,
                                                                           sched)

    def adaptive_parameters(self, xc):
        return np.zeros(0)


@pytest.fixture(scope="module")
def ch4_nominal():
    sc = load_scenario("fig4-5a")
    return sc, build_plant(sc)


def test_lqg_law_is_its_numpy_equations(ch4_nominal, lqg_factory):
    sc, p = ch4_nominal
    servo = lqg_factory(p)
    law = servo.law
    assert (law.n_xc, law.feedthrough, law.layout.names) == (6, False, ("w_z", "x_m"))
    rng = np.random.default_rng(0)
    for _ in range(3):
        xc, y, zc = rng.normal(size=6), rng.normal(size=2), rng.normal(size=1)
        u, xc_dot = law.evaluate(xc, y, zc, 0.0)
        assert u == pytest.approx(servo.output(xc, y, zc, 0.0), rel=1e-12, abs=1e-14)
        assert xc_dot == pytest.approx(servo.derivative(xc, y, zc, 0.0), rel=1e-12, abs=1e-13)


def test_lqg_servo_tracks_nominal_linear_plant(ch4_nominal, lqg_factory):
    sc, p = ch4_nominal
    res = simulate(sc, lqg_factory(p).law, plant=p, t_final=120.0)
    m = compute_metrics(res)
    assert not m["diverged"]
    assert m["success"], m["settled_error"]
    assert m["step_size"] == {"Az": 1.0}
    # the shaped command is followed: error small well after each step
    late = (res.t > 50.0) & (res.t < 60.0)
    assert np.abs(res.z[late, 0] - 1.0).max() < 0.05
    assert res.controller_name == "lqg" and res.extra["backend"] == "python"
    assert res.t[-1] == 120.0 and res.n_steps == 24000 and res.dt == sc.dt
    assert res.params.shape == (res.t.size, 0)


def test_simulate_is_the_numpy_oracle_loop(lqg_factory):
    """The product's closed loop (CasADi Functions) against the pre-refactor NumPy loop
    around the LQG's NumPy equations, on the uncertain plant with noise (same run inputs)."""
    sc = load_scenario("fig4-5c").replace(t_final=20.0)
    p = build_plant(sc)
    servo = lqg_factory(build_plant(load_scenario("fig4-5a")))  # nominal design
    res = simulate(sc, servo.law, plant=p)
    ora = oracle_simulate(sc, NumpyLQG(servo), plant=p)
    assert res.diverged == ora.diverged
    assert np.array_equal(res.t, ora.t)
    scale = np.abs(ora.x).max(axis=0) + 1e-12
    assert np.all(np.abs(res.x - ora.x).max(axis=0) / scale < 1e-12)
    for key in ("u", "y", "z", "surf", "delta_rate"):
        a, b = getattr(res, key), getattr(ora, key)
        assert np.abs(a - b).max() <= 1e-12 * (np.abs(b).max() + 1e-12), key


def test_rd1_run_is_the_oracle_rd1_run():
    """rd1 on (4.44): the product law (one CasADi definition) in the product loop against
    the NumPy rd1 of tests/oracles in the NumPy loop, same design and options."""
    sc = load_scenario("fig4-5b").replace(t_final=15.0)
    p = build_plant(sc)
    d = build_design(sc, "rd1")
    law = build_controller(sc, "rd1", design=d)
    res = simulate(sc, law, plant=p)
    ora = oracle_simulate(sc, make_oracle("rd1", d, **law_options(sc, "rd1")), plant=p)
    assert not res.diverged and not ora.diverged
    assert res.params.shape == ora.params.shape and res.params.shape[1] > 0
    for key in ("x", "u", "z", "params"):
        a, b = getattr(res, key), getattr(ora, key)
        assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max(), key  # measured ~2e-15


def test_destabilizing_loop_is_flagged(ch4_nominal, lqg_factory):
    sc, p = ch4_nominal
    res = simulate(sc, lqg_factory(p, gain=-3.0).law, plant=p, t_final=100.0)
    m = compute_metrics(res)
    assert m["diverged"] and m["success"] is False
    assert m["diverged_time"] < 100.0 and m["diverged_reason"]
    assert res.t[-1] == pytest.approx(m["diverged_time"])
    # the reason is the envelope check of the last logged state
    assert res.reason == p.model.envelope.violation(np.array(p.g(res.x[-1], [])[1]).ravel())
    assert res.t_diverged == res.n_steps * res.dt


def test_zero_controller_fails_tracking(ch4_nominal, zero_factory):
    sc, p = ch4_nominal
    m = compute_metrics(simulate(sc, zero_factory(p), plant=p, t_final=80.0))
    assert not m["diverged"] and not m["success"]
    assert m["settled_error"]["Az"] == pytest.approx(1.0, abs=1e-6)


def test_noisy_run_is_bit_reproducible(lqg_factory):
    sc = load_scenario("fig4-5c").replace(t_final=15.0)
    nominal = sc.replace(uncertainty=UncertaintySpec(states=sc.uncertainty.states))
    p = build_plant(nominal)
    c = lqg_factory(p).law
    a = simulate(nominal, c, plant=p)
    b = simulate(nominal, c, plant=p)
    other = simulate(nominal, c, plant=p, seed=2)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y)
    assert not np.array_equal(a.x, other.x)
    # the measurement noise has the requested std (0.15 deg/s on q, 0.15 ft/s^2 on A_z)
    y_noise = a.y - np.column_stack([a.x[:, p.index("q")], a.z[:, 0]])
    assert np.std(y_noise[:, 0]) == pytest.approx(math.radians(0.15), rel=0.15)
    assert np.std(y_noise[:, 1]) == pytest.approx(0.15, rel=0.15)


def test_output_sine_reaches_the_controller(ch4_nominal, zero_factory):
    sc, p = ch4_nominal
    sc2 = sc.replace(sine=SineSpec(amplitude=0.2, frequency_rad_s=2.0, inputs=False,
                                   outputs=True, unit="deg"))
    res = simulate(sc2, zero_factory(p), plant=p, t_final=5.0)
    assert res.y[:, 0] == pytest.approx(math.radians(0.2) * np.sin(2.0 * res.t), abs=1e-15)
    assert res.y[:, 1] == pytest.approx(0.2 * np.sin(2.0 * res.t), abs=1e-15)


def test_run_settings_and_backends(ch4_nominal, zero_factory):
    sc, p = ch4_nominal
    law = zero_factory(p)
    res = simulate(sc, law, plant=p, t_final=1.0, dt=0.004)
    assert res.dt == 0.004 and res.scenario.log_dt == pytest.approx(0.048)  # 12 steps
    assert apply_overrides(sc, dt=0.01).log_dt == pytest.approx(0.05)
    with pytest.raises(ScenarioError, match="t_final must be a positive finite number"):
        apply_overrides(sc, t_final=float("nan"))
    assert BACKENDS == ("python", "compiled")
    with pytest.raises(ValueError, match="unknown backend 'fortran'"):
        simulate(sc, law, plant=p, backend="fortran")
    with pytest.raises(ValueError, match="initial state has 2 entries, the closed loop 5"):
        simulate(sc, law, plant=p, t_final=1.0, x0=np.zeros(2))


@pytest.fixture(scope="module")
def cc_build(tmp_path_factory):
    from vfa.codegen.toolchain import ToolchainError, find_compiler

    try:
        find_compiler()
    except ToolchainError as exc:  # pragma: no cover - machines without gcc
        pytest.skip(f"no C compiler: {exc}")
    return tmp_path_factory.mktemp("cg")


def test_order_0_actuators_on_the_vfa_both_backends(cc_build):
    """No actuator states (``xa`` empty): the chapter-4 baseline (rd1 design, "pretends
    the actuator dynamics is not present") flies the VFA; both backends agree bit for bit."""
    import dataclasses

    sc = load_scenario("fig5-1a")
    sc = sc.replace(t_final=5.0, actuators=dataclasses.replace(sc.actuators, order=0,
                                                               max_deflection_deg=40.0))
    p = build_plant(sc)
    law = build_controller(sc, "baseline")
    py = simulate(sc, law, plant=p)
    cc = simulate(sc, law, plant=p, backend="compiled", build_dir=cc_build)
    assert not py.diverged and py.x.shape == (py.t.size, 7)
    assert np.array_equal(py.delta_rate, np.zeros_like(py.delta_rate))
    for key in ("x", "u", "y", "z", "surf", "delta"):
        assert np.array_equal(getattr(py, key), getattr(cc, key)), key


def test_stateless_law_on_the_compiled_backend(ch4_nominal, zero_factory, cc_build):
    sc, p = ch4_nominal
    law = zero_factory(p)
    res = simulate(sc, law, plant=p, t_final=1.0, backend="compiled", build_dir=cc_build)
    assert np.array_equal(res.x, simulate(sc, law, plant=p, t_final=1.0).x)
