"""The clairvoyant's gains are run-time parameters (``Law.rhs_of_gains``): one compiled
closed loop per loop structure serves every sampled true plant, workers never compile, and
the compiled and Python backends agree."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from vfa.codegen.build import build_inputs
from vfa.controller.runtime import Law
from vfa.sim.campaign import adapter
from vfa.sim.campaign.overrides import apply_overrides
from vfa.sim.campaign.spec import parse_spec
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.compiled import loop_functions
from vfa.sim.loop.controllers import build_controller, build_design, clairvoyant_design
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario


def _linear(t_final=5.0, **params):
    return apply_overrides(dataclasses.replace(load_scenario("fig4-5b"), t_final=t_final),
                           params)


def test_two_true_plants_share_one_loop_and_library_key():
    """Lambda* 0.1 vs 0.3 (and Theta* halved): different designs and gains, one structure:
    the same closed-loop Functions, the same library key; the numeric law is the
    structure at its gains."""
    a, b = _linear(), _linear(lambda_scale=3.0, theta_scale=0.5)
    la, lb = build_controller(a, "clairvoyant"), build_controller(b, "clairvoyant")
    assert la.digest != lb.digest and not np.array_equal(la.gains, lb.gains)
    assert la.structure_digest == lb.structure_digest
    pm = build_plant(a).model
    ca_, cb = closed_loop(pm, la), closed_loop(pm, lb)
    assert ca_.step is cb.step and cb.law is lb
    assert build_inputs(la, loop_functions(ca_)) == build_inputs(lb, loop_functions(cb))
    x, y = np.linspace(-1.0, 1.0, la.n_xc), np.linspace(0.5, -0.5, len(la.y_names))
    want = lb.rhs_of_gains(x, y, [0.2], 0.0, lb.gains)[0]
    np.testing.assert_array_equal(lb.derivative(x, y, [0.2], 0.0), want.full().ravel())


def test_campaign_workers_run_every_true_plant_in_the_parents_library(tmp_path, monkeypatch):
    """The parent builds the clairvoyant's one library; a run of another sampled plant
    loads it without compiling (``build=False``) and equals the Python backend."""
    monkeypatch.chdir(tmp_path)
    spec = parse_spec({"campaign": {"scenario": "fig4-5b", "controllers": ["clairvoyant"],
                                    "runs": 3, "seed": 3, "backend": "compiled",
                                    "t_final": 5.0},
                       "parameters": {"lambda_scale": {"dist": "uniform", "low": 1.0,
                                                       "high": 5.0}}})
    prep = adapter.prepare_backend(spec)
    assert prep.backend == "compiled", prep.note
    lib = prep.context["libraries"]["clairvoyant"]
    libs = {lib}
    for i in (1, 2):
        params = spec.parameters_of(i)
        sc = adapter.scenario_for(spec.scenario, params)
        res = adapter._simulate(sc, "clairvoyant", "compiled", prep.context)
        libs.add(res.extra["library"])
        ref = simulate(sc, build_controller(sc, "clairvoyant"), check_dt=False)
        np.testing.assert_allclose(res.x, ref.x, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(res.u, ref.u, rtol=1e-12, atol=1e-12)
    assert len(libs) == 1 and len(list((tmp_path / "build" / "codegen").glob(
        "clairvoyant-*"))) == 1


def test_vfa_design_skips_the_margins_like_the_baseline_run():
    """The run's design is the baseline's run design (``SIM_DESIGN_OVERRIDES``: no
    input-loop margins, which cost ~85 % of a design's CPU time and change no gain)."""
    sc = dataclasses.replace(load_scenario("fig6-1a"), controller=(("gamma", 10.0),))
    c, b = clairvoyant_design(sc), build_design(sc, "baseline")
    assert c.params["margins"] is False and b.params["margins"] is False
    for f in ("K", "L"):
        np.testing.assert_array_equal(getattr(c, f), getattr(b, f))


def test_law_refuses_inconsistent_run_time_gains():
    law = build_controller(_linear(), "clairvoyant")
    with pytest.raises(ValueError, match="with 3 gains"):
        dataclasses.replace(law, gains=np.zeros(3))
    with pytest.raises(ValueError, match="need rhs_of_gains"):
        dataclasses.replace(law, rhs_of_gains=None)
    assert isinstance(law, Law) and law.rhs_of_gains.name_in()[-1] == "gains"


def test_equals_the_baseline_on_a_moving_design_plant_run(name="fig6-1a"):
    """True plant = design plant, the eta and A_z steps moved to 2 s and 10 s (the shipped
    profile's first step is at 230 s, so a short run there never moves): the clairvoyant
    with its gains from the run parameters flies the baseline's run to round-off."""
    sc = load_scenario(name)
    ch = dict(sc.commands.channels)
    sc = dataclasses.replace(sc, t_final=30.0, commands=dataclasses.replace(
        sc.commands, channels=(
            ("eta_deg", dataclasses.replace(ch["eta_deg"], steps=((2.0, 11.0),))),
            ("az", dataclasses.replace(ch["az"], steps=((10.0, 0.5),))))))
    c = simulate(sc, build_controller(sc, "clairvoyant"), check_dt=False)
    b = simulate(sc, build_controller(sc, "baseline"), check_dt=False)
    assert np.abs(b.u).max() > 0.1 and c.extra.get("backend", "python") == "python"
    for f in ("x", "u", "z"):
        a, r = getattr(c, f), getattr(b, f)
        np.testing.assert_allclose(a, r, rtol=1e-12, atol=1e-12 * np.abs(r).max())
