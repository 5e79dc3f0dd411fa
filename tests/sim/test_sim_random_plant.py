"""Random plants of the class (2.2) in the simulator (``[plant] kind = "random"``,
``vfa.sim.scenarios.random_plant``) and in a campaign (``sim/campaigns/random_r*.toml``)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from vfa.sim.campaign.execute import run_campaign
from vfa.sim.campaign.journal import read_journal
from vfa.sim.campaign.overrides import apply_overrides
from vfa.sim.campaign.spec import load_spec, parse_spec
from vfa.sim.loop.controllers import build_design, design_for
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.random_step import DT_FLOOR, random_plant_step
from vfa.sim.loop.stepsize import StepSizeError
from vfa.sim.scenarios.random_plant import random_plant, true_uncertainty
from vfa.sim.scenarios.scenario import ScenarioError, load_scenario, parse_scenario


def _sc(order, seed=0, **kw):
    return apply_overrides(load_scenario("random-class"),
                           {"actuator.order": order, "plant.seed": seed, **kw})


@pytest.mark.parametrize("order", [0, 1, 2, 3])
def test_simulated_plant_is_the_true_design_plant(order):
    """The simulator's plant (airframe, true actuators, Lambda*, Theta*) linearised at the
    origin is exactly the clairvoyant's true plant of the draw (without the integral
    errors): what is flown is what the reference designs on."""
    sc = _sc(order, seed=3)
    plant = build_plant(sc)
    x, u = ca.DM.zeros(plant.n_x), ca.DM.zeros(plant.m)
    X, U = ca.SX.sym("x", plant.n_x), ca.SX.sym("u", plant.m)
    xdot = plant.f(X, U, ca.DM.zeros(plant.n_d, 1))[0]
    J = ca.Function("J", [X, U], [ca.jacobian(xdot, X), ca.jacobian(xdot, U)])
    A, B = (np.array(v) for v in J(x, u))
    T = random_plant(sc).true_plant()
    n = plant.n_x
    np.testing.assert_allclose(A, T.A[:n, :n], atol=1e-12)
    np.testing.assert_allclose(B, T.B[:n], atol=1e-12)
    assert plant.z_names == ("z0", "z1") and plant.y_names == ("y0", "y1", "y2", "z0", "z1")


def test_baseline_is_the_design_of_the_true_relative_degree():
    for order in range(4):
        assert design_for("baseline", order, "random") == f"rd{order + 1}"
    d = build_design(_sc(1, seed=2), "rd1")      # rd1: the airframe without actuators
    assert d.plant.n == 4 + 2


def test_uncertainty_from_the_draw_unless_given():
    sc = _sc(1, seed=4)
    lam, theta = true_uncertainty(sc)
    np.testing.assert_array_equal(lam, random_plant(sc).Lambda)
    sc2 = apply_overrides(sc, {"lambda.u0": 0.5})       # one entry: the other stays the draw's
    lam2, _ = true_uncertainty(sc2)
    assert lam2[0, 0] == 0.5 and lam2[1, 1] == lam[1, 1]


@pytest.mark.parametrize("plant, msg", [
    ({"kind": "random", "inputs": 3, "outputs": 2}, "inputs <= outputs"),
    ({"kind": "random", "file": "x.json"}, "drawn from"),
    ({"kind": "random", "seed": -1}, "seed must be >= 0"),
])
def test_bad_random_plant_specs_are_refused(plant, msg):
    with pytest.raises(ScenarioError, match=msg):
        parse_scenario({"name": "r", "t_final": 5.0, "plant": plant,
                        "commands": {"z0": {}, "z1": {}}})


def test_run_step_follows_the_design_with_a_floor():
    sc = _sc(1)
    assert random_plant_step(sc, {"rk4_dt_max": 1.0}).dt == sc.dt
    assert random_plant_step(sc, {"rk4_dt_max": 0.004}).dt == pytest.approx(0.0032)
    with pytest.raises(StepSizeError, match="below the floor"):
        random_plant_step(sc, {"dt": sc.dt, "rk4_dt_max": 0.5 * DT_FLOOR,
                               "max_abs_eig": 5e3})


@pytest.mark.parametrize("r", [1, 2, 3, 4])
def test_shipped_campaigns(r):
    spec = load_spec(f"campaigns/random_r{r}.toml")
    assert spec.runs == 500 and spec.controllers == ("baseline", "clairvoyant", f"rd{r}")
    seeds = {spec.parameters_of(i)["plant.seed"] for i in range(20)}
    assert len(seeds) == 20                        # a new plant per run


def test_small_random_campaign(tmp_path):
    """Two plants of relative degree one, baseline / clairvoyant / rd1, 40 s: every run is
    a judged controller outcome or a named design / step refusal (never a crash of the
    machinery), and the plant seeds differ."""
    spec = parse_spec({"campaign": {
        "name": "random-small", "scenario": "random-class", "runs": 2, "seed": 11,
        "controllers": ["baseline", "clairvoyant", "rd1"], "backend": "python",
        "timeout": 120.0, "t_final": 40.0},
        "parameters": {"plant.seed": {"dist": "seed"}, "actuator.order": 0}})
    run_campaign(spec, tmp_path, workers=1, progress=False, write_plots=False)
    recs = read_journal(tmp_path / "journal.jsonl")
    assert len(recs) == 6
    assert {r["status"] for r in recs.values()} <= {"ok", "diverged", "error"}
    for r in recs.values():
        if r["status"] == "error":
            assert r["message"].startswith(("DesignError", "StepSizeError")), r["message"]
    assert all(r["metrics"].get("success") is not None for r in recs.values()
               if r["status"] == "ok")
    assert len({r["params"]["plant.seed"] for r in recs.values()}) == 2


def test_plant_seed_read_back_as_a_float_is_the_same_plant():
    """A campaign table (parquet / csv) gives an integer seed back as a float; the override
    turns it into the same integer (the worst-run re-simulation uses it)."""
    a, b = _sc(1, seed=123456), apply_overrides(load_scenario("random-class"),
                                               {"actuator.order": 1, "plant.seed": 123456.0})
    assert b.plant.seed == 123456 and isinstance(b.plant.seed, int)
    np.testing.assert_array_equal(random_plant(a).Ap, random_plant(b).Ap)


def test_seed_distribution_is_per_run_and_deterministic():
    spec = parse_spec({"campaign": {"name": "s", "scenario": "random-class", "runs": 5,
                                    "seed": 3, "controllers": ["baseline"]},
                       "parameters": {"plant.seed": {"dist": "seed"}}})
    seeds = [spec.parameters_of(i)["plant.seed"] for i in range(5)]
    assert seeds == [spec.parameters_of(i)["plant.seed"] for i in range(5)]
    assert len(set(seeds)) == 5 and all(isinstance(s, int) and s >= 0 for s in seeds)


def test_nominal_scenario_of_a_random_plant_is_its_design_plant():
    """The snapshots' nominal scenario: the draw's known actuators, Lambda* = I, Theta* = 0
    (not the draw's uncertainty); its simulated plant is the rd-r design plant."""
    from vfa.sim.analysis.snapshot import nominal_scenario

    sc = nominal_scenario(_sc(2, seed=5))
    lam, theta = true_uncertainty(sc)
    np.testing.assert_array_equal(lam, np.eye(2))
    assert not theta.any() and sc.actuators == _sc(2, seed=5).actuators
    plant = build_plant(sc)
    X, U = ca.SX.sym("x", plant.n_x), ca.SX.sym("u", plant.m)
    J = ca.Function("J", [X, U], [ca.jacobian(plant.f(X, U, ca.DM.zeros(plant.n_d, 1))[0], X)])
    A = np.array(J(np.zeros(plant.n_x), np.zeros(plant.m)))
    np.testing.assert_allclose(A, random_plant(sc).design_plant().A[:plant.n_x, :plant.n_x],
                               atol=1e-12)
