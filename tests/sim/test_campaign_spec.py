"""Campaign spec: validation, deterministic sampling, overrides onto scenarios, statistics."""

from __future__ import annotations

import doctest
import importlib
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from vfa.sim.campaign.distributions import run_rng
from vfa.sim.campaign.errors import CampaignSpecError
from vfa.sim.campaign.overrides import apply_overrides
from vfa.sim.campaign.spec import load_spec, parse_spec, resolve_spec_path
from vfa.sim.campaign.stats import wilson_interval
from vfa.sim.scenarios.scenario import load_scenario


def _spec(params=None, **camp):
    c = {"scenario": "fig6-1a", "controllers": ["baseline", "rd3"], "runs": 10, "seed": 11}
    c.update(camp)
    return parse_spec({"campaign": c, "parameters": params or {}})


MODULES = ["distributions", "spec", "stats", "journal", "progress", "results", "report",
           "overrides", "watchdog", "plots", "cli", "job", "synthetic", "adapter", "identity",
           "interrupt", "write", "spec_schema"]


@pytest.mark.parametrize("name", MODULES)
def test_campaign_docstring_examples(name):
    mod = importlib.import_module(f"vfa.sim.campaign.{name}")
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
    assert result.attempted > 0


# --------------------------------------------------------------------------- sampling
def test_parameters_depend_only_on_seed_and_run():
    params = {"actuator": {"omega_n": {"dist": "log-uniform", "low": 0.3, "high": 3.0},
                           "zeta": {"dist": "uniform", "low": 0.3, "high": 2.5}}}
    a = _spec(params, runs=10)
    b = _spec(params, runs=1000)
    # adding another parameter must not move the existing ones (per-name streams)
    c = _spec({**params, "theta_scale": {"dist": "normal", "mean": 1.0, "std": 0.2}}, runs=3)
    for i in range(3):
        pa, pb, pc = a.parameters_of(i), b.parameters_of(i), c.parameters_of(i)
        assert pa == pb
        assert pa["actuator.omega_n"] == pc["actuator.omega_n"]
        assert pa["actuator.zeta"] == pc["actuator.zeta"]
    # order of evaluation does not matter
    fwd = [a.parameters_of(i) for i in range(10)]
    bwd = [a.parameters_of(i) for i in reversed(range(10))][::-1]
    assert fwd == bwd
    # different runs and different seeds differ
    assert fwd[0]["actuator.zeta"] != fwd[1]["actuator.zeta"]
    assert _spec(params, seed=12).parameters_of(0) != fwd[0]
    # per-run noise seeds differ between runs
    assert len({p["noise.seed"] for p in fwd}) == 10


def test_run_streams_are_seedsequence_spawns_keyed_by_run():
    """SeedSequence(seed, spawn_key=(i, k)) is the k-keyed child of spawn()[i]."""
    seed, i = 2024, 7
    child = np.random.SeedSequence(seed).spawn(i + 1)[i]
    assert child.spawn_key == (i,)
    g1 = run_rng(seed, i, "x")
    from vfa.sim.campaign.distributions import name_key

    g2 = np.random.default_rng(np.random.SeedSequence(child.entropy,
                                                      spawn_key=(*child.spawn_key, name_key("x"))))
    assert g1.random() == g2.random()


@given(low=st.floats(0.01, 10.0), ratio=st.floats(1.01, 100.0), run=st.integers(0, 10**6))
def test_bounded_laws_stay_in_bounds(low, ratio, run):
    high = low * ratio
    s = _spec({"u": {"dist": "uniform", "low": low, "high": high},
               "l": {"dist": "log-uniform", "low": low, "high": high},
               "n": {"dist": "normal", "mean": low, "std": high, "low": low, "high": high}})
    p = s.parameters_of(run)
    for k in ("u", "l", "n"):
        assert low <= p[k] <= high


def test_law_shapes_statistically():
    """2000 draws: log-uniform median = geometric mean of the bounds, normal mean/std,
    choice weights - each within 4 standard errors."""
    s = _spec({"l": {"dist": "log-uniform", "low": 0.3, "high": 3.0},
               "n": {"dist": "normal", "mean": 1.0, "std": 0.1},
               "c": {"dist": "choice", "values": ["a", "b"], "weights": [3, 1]}}, runs=2000)
    draws = [s.parameters_of(i) for i in range(2000)]
    logs = np.log([d["l"] for d in draws])
    # log x uniform on [log .3, log 3]: mean log(.3*3)/2, sd (log 10)/sqrt(12)
    sd = math.log(10.0) / math.sqrt(12.0)
    assert abs(logs.mean() - 0.5 * math.log(0.9)) < 4 * sd / math.sqrt(2000)
    n = np.array([d["n"] for d in draws])
    assert abs(n.mean() - 1.0) < 4 * 0.1 / math.sqrt(2000)
    assert abs(n.std() - 0.1) < 0.01
    frac_a = np.mean([d["c"] == "a" for d in draws])
    assert abs(frac_a - 0.75) < 4 * math.sqrt(0.75 * 0.25 / 2000)


def test_grid_is_cartesian_product_cycled_by_run_index():
    s = _spec({"actuator": {"omega_n": {"dist": "grid", "values": [0.5, 1.0, 2.0]},
                            "zeta": {"dist": "grid", "low": 0.5, "high": 2.0, "num": 2}}},
              runs=12)
    pts = [(s.parameters_of(i)["actuator.omega_n"], s.parameters_of(i)["actuator.zeta"])
           for i in range(12)]
    assert s.grid_size == 6
    assert sorted(set(pts)) == sorted({(w, z) for w in (0.5, 1.0, 2.0) for z in (0.5, 2.0)})
    assert pts[:6] == pts[6:]
    log = parse_spec({"campaign": {"scenario": "x", "controllers": ["rd1"], "runs": 1,
                                   "seed": 0},
                      "parameters": {"g": {"dist": "grid", "low": 0.3, "high": 3.0, "num": 3,
                                           "scale": "log"}}})
    pts = log.distribution("g").points
    assert pts[1] == pytest.approx(math.sqrt(0.9))


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize("data, needle", [
    ({"campaign": {"controllers": ["rd1"], "runs": 1, "seed": 0}}, "campaign.scenario"),
    ({"campaign": {"scenario": "s", "controllers": ["rd9"], "runs": 1, "seed": 0}}, "rd9"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 0, "seed": 0}},
     "campaign.runs"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 1, "seed": -1}},
     "campaign.seed"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 1, "seed": 0,
                   "workers": 3}}, "workers"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 1, "seed": 0},
      "paramters": {}}, "paramters"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 1, "seed": 0},
      "parameters": {"actuator": {"zeta": {"dist": "uniform", "low": 2.5, "high": 0.3}}}},
     "parameters.actuator.zeta"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 1, "seed": 0},
      "parameters": {"x": {"dist": "log-uniform", "low": 0.0, "high": 1.0}}}, "> 0"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 1, "seed": 0},
      "parameters": {"x": {"dist": "beta", "a": 1}}}, "unknown dist"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 1, "seed": 0},
      "parameters": {"x": {"dist": "choice", "values": [1, 2], "weights": [1]}}}, "weights"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 1, "seed": 0},
      "parameters": {"x": {"dist": "normal", "mean": 0, "std": 0}}}, "'std'"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 1, "seed": 0,
                   "t_final": 5.0}, "parameters": {"t_final": 6.0}}, "t_final"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 1, "seed": 0,
                   "t_final": -5.0}}, "t_final"),
    ({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 1, "seed": 0},
      "parameters": {"x": {"dist": "uniform", "low": 0, "high": 1}},
      "regions": {"r": {"bounds": {"y": [0, 1]}}}}, "unknown parameter"),
])
def test_invalid_specs_name_the_key(data, needle):
    with pytest.raises(CampaignSpecError, match=None) as exc:
        parse_spec(data, source="t.toml")
    assert needle in str(exc.value)


def test_overrides_runs_and_t_final():
    s = _spec({"actuator": {"tau": {"dist": "uniform", "low": 0.5, "high": 5.0}}}, t_final=600.0)
    s2 = s.with_overrides(runs=40, t_final=60.0)
    assert s2.runs == 40 and s2.parameters_of(0)["t_final"] == 60.0
    assert s.parameters_of(0)["t_final"] == 600.0
    assert s.parameters_of(3)["actuator.tau"] == s2.parameters_of(3)["actuator.tau"]
    assert s.with_overrides(runs=40).identity() == s.identity()  # more runs extend a campaign
    assert s2.identity() != s.identity()  # another horizon is another campaign
    with pytest.raises(CampaignSpecError, match="--runs"):
        s.with_overrides(runs=0)


# --------------------------------------------------------------------------- files
def test_default_campaigns_resolve_and_fit_their_scenarios():
    from vfa.sim.campaign.adapter import validate_parameters

    for given_path in ("campaigns/actuators.toml", "actuators", "actuators_first_order"):
        p = resolve_spec_path(given_path)
        assert p.is_file()
    s = load_spec("campaigns/actuators.toml")
    assert s.runs == 1000 and set(s.controllers) >= {"baseline", "rd1", "rd3"}
    lo_hi = {n: (d.low, d.high) for n, d in s.parameters if hasattr(d, "low")}
    assert lo_hi["actuator.omega_n"] == (0.3, 3.0) and lo_hi["actuator.zeta"] == (0.3, 2.5)
    validate_parameters(s)
    f = load_spec("campaigns/actuators_first_order.toml")
    assert {n: (d.low, d.high) for n, d in f.parameters if hasattr(d, "low")}[
        "actuator.tau"] == (0.5, 5.0)
    validate_parameters(f)
    with pytest.raises(CampaignSpecError, match="not found"):
        resolve_spec_path("campaigns/nope.toml")


def test_a_whole_commands_table_replaces_the_base_scenarios_commands():
    """``commands = {...}`` as one parameter: parsed with the declared schema, checked against
    the base scenario's tracked outputs (a table without ``eta_deg`` on the VFA names the
    missing channel; a bad value names its key)."""
    base = load_scenario("fig6-1a")
    table = {"shaping_tau": 2.0, "eta_deg": {"initial": 11.0, "steps": [[5.0, 11.5]]},
             "az": {"steps": [[7.0, 0.5]]}}
    sc = apply_overrides(base, {"commands": table})
    assert sc.commands.channel("eta_deg").steps == ((5.0, 11.5),)
    assert sc.commands.channel("az").steps == ((7.0, 0.5),) and sc.commands.shaping_tau == 2.0
    with pytest.raises(CampaignSpecError, match=r"\[commands.eta_deg\] is required"):
        apply_overrides(base, {"commands": {"az": {"steps": [[7.0, 0.5]]}}})
    with pytest.raises(CampaignSpecError, match=r"parameter 'commands'.*az.*steps"):
        apply_overrides(base, {"commands": {"az": {"steps": "soon"}}})


def test_overrides_reach_the_scenario_record():
    base = load_scenario("fig6-1a-injected")  # has a Theta_p* to scale
    sc = apply_overrides(base, {
        "actuator.omega_n": 2.0, "actuator.zeta": 0.5, "lambda.u_a": 0.3,
        "lambda_scale.u_e": 0.5, "theta_scale": 2.0, "eta0": 11.0, "noise.output_std": 0.1,
        "noise.seed": 99, "commands.az.steps": [[10.0, 1.0]], "t_final": 50.0,
    })
    assert (sc.actuators.omega_n, sc.actuators.zeta) == (2.0, 0.5)
    lam0 = base.uncertainty.Lambda
    assert sc.uncertainty.Lambda[0] == pytest.approx([0.5 * v for v in lam0[0]])
    assert sc.uncertainty.Lambda[1] == pytest.approx([lam0[1][0], 0.3])
    assert np.allclose(sc.uncertainty.Theta, 2.0 * np.array(base.uncertainty.Theta))
    assert sc.plant.eta0_deg == 11.0 and sc.noise.output_std == 0.1 and sc.seed == 99
    assert sc.commands.channel("az").steps == ((10.0, 1.0),) and sc.t_final == 50.0
    assert base.actuators.omega_n == 1.0  # the base record is untouched (frozen)
    fine = apply_overrides(base, {"dt": 0.0003})
    k = fine.log_dt / fine.dt
    assert fine.dt == 0.0003 and abs(k - round(k)) < 1e-9 and abs(fine.log_dt - base.log_dt) < 3e-4
    with pytest.raises(CampaignSpecError, match="no field 'omega'"):
        apply_overrides(base, {"actuator.omega": 1.0})
    with pytest.raises(CampaignSpecError, match="channel"):
        apply_overrides(base, {"lambda.u_x": 1.0})
    with pytest.raises(CampaignSpecError, match="zeta"):
        apply_overrides(base, {"actuator.zeta": -1.0})  # rejected by the scenario schema


# --------------------------------------------------------------------------- statistics
def test_wilson_interval_literature_values():
    """Newcombe (1998), Stat. Med. 17:857, Table I: Wilson score intervals."""
    assert wilson_interval(81, 263) == pytest.approx((0.2553, 0.3662), abs=1e-4)
    assert wilson_interval(15, 148) == pytest.approx((0.0624, 0.1605), abs=1e-4)
    assert wilson_interval(0, 20) == pytest.approx((0.0, 0.1611), abs=1e-4)
    assert wilson_interval(1, 29) == pytest.approx((0.0061, 0.1718), abs=1e-4)


@given(n=st.integers(1, 5000), data=st.data())
def test_wilson_interval_properties(n, data):
    k = data.draw(st.integers(0, n))
    lo, hi = wilson_interval(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0
    lo2, hi2 = wilson_interval(n - k, n)
    assert lo2 == pytest.approx(1 - hi, abs=1e-12) and hi2 == pytest.approx(1 - lo, abs=1e-12)


# --------------------------------------------------------------------------- backend
def test_compiled_backend_falls_back_loudly(monkeypatch):
    from vfa.sim.campaign import adapter

    s = parse_spec({"campaign": {"scenario": "fig6-1a", "controllers": ["rd3"], "runs": 3,
                                 "seed": 0, "backend": "compiled"},
                    "parameters": {"eta0": {"dist": "uniform", "low": 10.0, "high": 11.0}}})
    prep = adapter.prepare_backend(s)
    assert prep.backend == "python" and "change the controller design" in prep.note

    def broken(*a, **k):
        raise RuntimeError("no C compiler found")

    monkeypatch.setattr(adapter, "loop_library", broken)
    monkeypatch.setattr(adapter, "closed_loop", lambda pm, law: None)
    monkeypatch.setattr(adapter, "_build_controller", lambda sc, kind: object())
    checked = []  # the step-size check needs real controllers; here only that it runs
    monkeypatch.setattr(adapter, "check_step_sizes", lambda spec, *a: checked.append(spec))
    s2 = parse_spec({"campaign": {"scenario": "fig6-1a", "controllers": ["rd3"], "runs": 3,
                                  "seed": 0, "backend": "compiled"}})
    prep = adapter.prepare_backend(s2)
    assert prep.backend == "python"
    assert "compiled backend unavailable" in prep.note and "no C compiler" in prep.note
    assert adapter.prepare_backend(s2.with_overrides(backend="python")).note == ""
    assert len(checked) == 2


def test_workers_never_recompile_when_sources_changed(tmp_path):
    """A worker that does not find the library the parent built (the law, the plant or the
    code generator changed) refuses instead of compiling."""
    from vfa.sim.campaign.adapter import run

    ctx = {"build_dir": str(tmp_path), "libraries": {}}
    with pytest.raises(RuntimeError, match="no current build .* restart the campaign"):
        run("fig6-1a", {"t_final": 1.0}, "rd3", "compiled", ctx)
    assert not any(tmp_path.iterdir()) or all(p.suffix == ".lock" or p.name.startswith(".")
                                              for p in tmp_path.iterdir())
