"""The ideal-parameter reference (``vfa.sim.ideal_reference``, ``vfa sim --ideal``): rd1 at
Theta*, Lambda*^-1 with adaptation off where the matching conditions hold, else the failing
condition by name."""

from __future__ import annotations

import numpy as np
import pytest
from vfa.sim.campaign.overrides import apply_overrides
from vfa.sim.cli import main
from vfa.sim.controllers import build_controller, build_design
from vfa.sim.ideal_reference import ideal_parameters
from vfa.sim.metrics import compute_metrics
from vfa.sim.scenario import load_scenario
from vfa.sim.simulate import simulate


def _ideal(ov):
    sc = apply_overrides(load_scenario("fig4-5b"), ov)
    return sc, ideal_parameters(sc, "rd1", build_design(sc, "rd1"))


def test_fig4_5b_ideal_rd1_flies_where_the_baseline_diverges():
    """(4.44), Lambda* = 0.1: the ideal values are Theta*, 1 / Lambda*; at gamma = 0 they stay
    there and the law tracks the whole Fig. 4-5 profile; the baseline leaves the envelope."""
    sc, r = _ideal({})
    assert r["failed"] is None and r["spr_true"]["certified"]
    assert r["initial"]["Lambda0"] == [[pytest.approx(10.0)]]
    np.testing.assert_allclose(np.ravel(r["initial"]["Theta0"]), [-31.94, 0.91, 9.1, -9.28])
    law = build_controller(sc, "rd1", gamma=0.0, **r["initial"])
    res = simulate(sc, law)
    assert compute_metrics(res)["success"]
    assert np.ptp(res.params, axis=0).max() == 0.0             # adaptation off
    assert simulate(sc, build_controller(sc, "baseline")).diverged


@pytest.mark.parametrize("ov,why", [
    ({"theta_scale": 30.0}, "SPR of the true error model (Lemma 4.1)"),
    ({"lambda_scale": -1.0}, "Assumption 4.5: Lambda* = [[-0.1]] is not diagonal positive"),
])
def test_failing_condition_is_named(ov, why):
    assert _ideal(ov)[1]["failed"].startswith(why)


def test_other_laws_and_unmatched_plants_say_why():
    sc = load_scenario("fig5-1a")                          # first-order actuators, tau = 1 s
    assert ideal_parameters(sc, "rd1", None)["failed"].startswith(
        "matching: relative degree 1 (no actuator model)")
    assert "not derived" in ideal_parameters(sc, "rd2", None)["failed"]


def test_cli_ideal_refuses_with_the_condition_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["sim", "fig5-1a", "--controller", "rd1", "--ideal", "--out", str(out)]) == 2
    assert "--ideal: matching: relative degree 1" in capsys.readouterr().err
    assert not out.exists()
