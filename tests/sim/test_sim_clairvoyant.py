"""The clairvoyant reference (``vfa.sim.loop.clairvoyant``, kind ``clairvoyant``): the baseline's
design procedure on the run's true plant."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from vfa.controller.plants.plant import Plant
from vfa.controller.runtime import KINDS
from vfa.sim.campaign.overrides import apply_overrides
from vfa.sim.loop.clairvoyant import true_plant_key
from vfa.sim.loop.controllers import build_controller, build_design
from vfa.sim.loop.plant import load_plant_file
from vfa.sim.loop.simulate import simulate
from vfa.sim.loop.stepsize import closed_loop_step_limit
from vfa.sim.scenarios.scenario import load_scenario


def _run(sc, kind):
    return simulate(sc, build_controller(sc, kind), check_dt=False)


def _same_run(a, b):
    for f in ("t", "x", "u", "y", "z", "delta"):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-12, atol=1e-12)


def test_registered_kind_is_the_baseline_law():
    assert "clairvoyant" in KINDS and KINDS["clairvoyant"].relative_degree is None
    assert KINDS["clairvoyant"].config is None


@pytest.mark.parametrize("name", ["fig6-1a", "fig5-1a"])
def test_equals_baseline_when_truth_is_the_design_plant(name):
    """Nominal actuators, no injected uncertainty: the true plant is the design plant, so
    the clairvoyant's design (through the true-plant path) and run equal the baseline's."""
    sc = dataclasses.replace(load_scenario(name), t_final=60.0)
    c, b = build_design(sc, "clairvoyant"), build_design(sc, "baseline")
    assert len(c.points) == len(b.points) == 5                 # the scheduled designs
    for pc, pb in zip(c.points, b.points, strict=True):
        for f in ("A", "B", "C", "Bz", "K", "L"):
            np.testing.assert_allclose(getattr(pc, f), getattr(pb, f), rtol=1e-12, atol=1e-12)
    _same_run(_run(sc, "clairvoyant"), _run(sc, "baseline"))


def test_equals_baseline_on_the_linear_plant_without_uncertainty():
    base = load_scenario("fig4-5b")
    sc = dataclasses.replace(base, t_final=30.0, uncertainty=dataclasses.replace(
        base.uncertainty, Lambda=None, Theta=None))
    _same_run(_run(sc, "clairvoyant"), _run(sc, "baseline"))


def test_linear_design_plant_is_the_uncertain_plant_4_44():
    """(4.44): A + B Lambda* Theta*^T, B Lambda*, with Theta* on the named states."""
    sc = load_scenario("fig4-5b")
    P = load_plant_file(sc)
    theta = np.zeros((P.n, P.m))
    for j, s in enumerate(sc.uncertainty.states):
        theta[P.state_names.index(s), 0] = sc.uncertainty.Theta[0][j]
    truth = Plant(A=P.A, B=P.B, C=P.C, Theta=theta, Lambda=np.array([[0.1]]))
    d = build_design(sc, "clairvoyant")
    np.testing.assert_allclose(d.plant.A, truth.uncertain_A(), rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(d.plant.B, truth.uncertain_B(), rtol=1e-14)
    assert not np.allclose(build_design(sc, "baseline").plant.B, d.plant.B)


def test_vfa_design_sees_true_actuators_and_lambda():
    """omega_n = 2 rad/s, zeta = 0.5, Lambda*_ue = 0.5 (fixed gains, reference trim): the
    actuator rows are the true ones, the surfaces enter the airframe (and A_z) through
    Lambda*, and the airframe block is the baseline's."""
    sc = apply_overrides(load_scenario("fig6-1a"), {"actuator.omega_n": 2.0,
                                                    "actuator.zeta": 0.5, "lambda.u_e": 0.5})
    sc = dataclasses.replace(sc, controller=(("gamma", 10.0),))       # fixed gains
    d, b = build_design(sc, "clairvoyant").plant, build_design(sc, "baseline").plant
    ix = {s: i for i, s in enumerate(d.state_names)}
    assert d.state_names == b.state_names
    act = [ix["d_ao"], ix["d_ec"]]
    air = [ix[s] for s in ("V", "alpha", "theta", "q", "eta", "etadot", "w_Az")]
    rate = [ix["d_ao_dot"], ix["d_ec_dot"]]
    np.testing.assert_allclose(d.A[np.ix_(rate, act)], -4.0 * np.eye(2))   # -omega_n^2
    np.testing.assert_allclose(d.A[np.ix_(rate, rate)], -2.0 * np.eye(2))  # -2 zeta omega_n
    np.testing.assert_allclose(d.B[rate], 4.0 * np.eye(2))
    np.testing.assert_allclose(d.A[np.ix_(air, act)],
                               b.A[np.ix_(air, act)] @ np.diag([0.5, 1.0]), rtol=1e-14)
    np.testing.assert_array_equal(d.A[np.ix_(air, air)], b.A[np.ix_(air, air)])


def test_design_cache_key_is_the_true_plant():
    sc = load_scenario("fig6-1a")
    same = apply_overrides(sc, {"actuator.omega_n": 1.0})
    other = apply_overrides(sc, {"actuator.omega_n": 1.5})
    lam = apply_overrides(sc, {"lambda.u_a": 0.7})
    assert true_plant_key(sc) == true_plant_key(same)
    assert len({true_plant_key(s) for s in (sc, other, lam)}) == 3
    assert build_design(same, "clairvoyant") is build_design(sc, "clairvoyant")


def test_recovers_the_fig6_1b_case_the_baseline_loses():
    """Fig. 6-1b (omega_n = 2 rad/s, zeta = 0.5): the baseline designed for 1 rad/s, 0.7
    leaves the envelope within 400 s; the same procedure on the true actuators does not."""
    sc = dataclasses.replace(load_scenario("fig6-1b"), t_final=400.0)
    assert _run(sc, "baseline").diverged
    law = build_controller(sc, "clairvoyant")
    dt = 0.8 * closed_loop_step_limit(sc, law)["rk4_dt_max"]
    res = simulate(dataclasses.replace(sc, dt=min(sc.dt, dt)), law, backend="compiled")
    assert not res.diverged


def test_campaign_step_check_leaves_the_clairvoyant_its_own_step():
    """Fast first-order actuators (tau = 0.1 s): the clairvoyant's observer needs a step
    below 5 ms; the campaign's run-0 check does not refuse the campaign for it (the other
    controllers are still checked), and its runs take the largest log_dt / k <= 0.8 x its limit."""
    from vfa.sim.campaign.adapter import check_step_sizes
    from vfa.sim.campaign.spec import parse_spec
    from vfa.sim.loop.clairvoyant import clairvoyant_step

    spec = parse_spec({"campaign": {"scenario": "fig5-1a", "runs": 1, "seed": 0,
                                    "controllers": ["baseline", "clairvoyant"],
                                    "backend": "python"},
                       "parameters": {"actuator": {"tau": 0.1}}})
    check_step_sizes(spec)                                        # no StepSizeError
    sc = apply_overrides(load_scenario("fig5-1a"), {"actuator.tau": 0.1})
    limit = closed_loop_step_limit(sc, build_controller(sc, "clairvoyant"))
    assert limit["rk4_dt_max"] < sc.dt
    dt = clairvoyant_step(sc, limit).dt
    k = sc.log_dt / dt                      # the logging grid stays a multiple of the step
    assert k == pytest.approx(round(k), abs=1e-9)
    assert sc.log_dt / (round(k) - 1) > 0.8 * limit["rk4_dt_max"] >= dt   # the largest such


def test_clairvoyant_step_keeps_the_scenario_valid():
    """A step that does not divide ``log_dt`` (0.8 x 2.08 ms = 1.664 ms) is rounded down to
    ``log_dt / 31``, and the scenario it returns passes every check again (a later
    ``replace`` used to raise "log_dt must be a positive multiple of dt")."""
    from vfa.sim.loop.clairvoyant import clairvoyant_step

    sc = clairvoyant_step(load_scenario("fig6-1b"), {"rk4_dt_max": 0.00208})
    assert sc.dt == pytest.approx(0.05 / 31, rel=1e-15)
    assert sc.replace(t_final=10.0).dt == sc.dt


def test_vfa_sim_runs_the_clairvoyant_at_its_own_step(tmp_path):
    """fig6-1b: the clairvoyant's observer needs dt < 5 ms; ``vfa sim`` takes the largest
    log_dt / k <= 0.8 x its limit instead of refusing (an explicit --dt is still checked)."""
    import json

    from vfa.sim.cli import main

    out = tmp_path / "run"
    assert main(["sim", "fig6-1b", "--controller", "clairvoyant", "--t-final", "20",
                 "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    target = 0.8 * m["step_limit"]["rk4_dt_max"]          # 1.66 ms: 0.05 / 31 = 1.61 ms
    assert m["dt"] < 0.005 and m["dt"] == pytest.approx(0.05 / math.ceil(0.05 / target))
    assert main(["sim", "fig6-1b", "--controller", "clairvoyant", "--t-final", "20",
                 "--dt", "0.005", "--out", str(tmp_path / "x")]) == 2
