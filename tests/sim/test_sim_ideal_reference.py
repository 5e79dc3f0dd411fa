"""The ideal-parameter reference (``vfa.sim.loop.ideal_reference``, ``vfa sim --ideal``): rd1 at
Theta*, Lambda*^-1, rd2 / rd3 at their nominal values on their design plant, with adaptation
off where the matching conditions hold, else the failing condition by name."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.campaign.overrides import apply_overrides
from vfa.sim.cli import main
from vfa.sim.loop.controllers import build_controller, build_design
from vfa.sim.loop.ideal_reference import ideal_parameters
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario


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
    assert ideal_parameters(sc, "rd3", None)["failed"].startswith("matching: ")
    assert "not derived" in ideal_parameters(sc, "rd4", None)["failed"]


def _stepped(name, t_final=30.0):
    """``name`` with its eta and A_z steps moved to 2 s and 10 s (a short run that moves)."""
    sc = load_scenario(name)
    ch = dict(sc.commands.channels)
    cmd = dataclasses.replace(sc.commands, channels=(
        ("eta_deg", dataclasses.replace(ch["eta_deg"], steps=((2.0, 11.0),))),
        ("az", dataclasses.replace(ch["az"], steps=((10.0, 0.5),)))))
    return dataclasses.replace(sc, t_final=t_final, commands=cmd)


@pytest.mark.parametrize("name,kind", [("fig5-1a", "rd2"), ("fig6-1a", "rd3")])
def test_on_the_design_plant_the_ideal_law_is_the_baseline(name, kind):
    """True plant = design plant (nominal actuators, no Lambda*, Theta*): the ideal values
    are the nominal Omega* = [I; 0], psi* = 0 / Phi* = [0; 0; I]; with gamma = 0 the law's
    pi(s) returns the filtered u_bl exactly, so the run is the baseline's to round-off."""
    sc = _stepped(name)
    r = ideal_parameters(sc, kind, build_design(sc, kind))
    assert r["failed"] is None
    om = np.asarray(r["initial"]["Omega0"])
    m = om.shape[1]
    np.testing.assert_array_equal(om[:m], np.eye(m))
    assert not om[m:].any()
    if kind == "rd2":
        assert not np.asarray(r["initial"]["psi0"]).any()
    else:
        np.testing.assert_array_equal(np.asarray(r["initial"]["Phi0"])[2 * m:], np.eye(m))
    law = build_controller(sc, kind, gamma=0.0, **r["initial"])
    res, base = simulate(sc, law, check_dt=False), simulate(
        sc, build_controller(sc, "baseline"), check_dt=False)
    assert np.abs(base.u).max() > 0.1                       # the commands move the surfaces
    assert np.ptp(res.params, axis=0).max() == 0.0
    for f in ("x", "u", "z"):
        a, b = getattr(res, f), getattr(base, f)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())


def test_rd3_on_fig6_1b_names_the_true_actuators():
    sc = load_scenario("fig6-1b")
    why = ideal_parameters(sc, "rd3", build_design(sc, "rd3"))["failed"]
    assert why.startswith("ideal parameters of rd3 are derived only where the true plant is "
                          "its design plant")
    assert "true actuators {'omega_n': 2.0, 'zeta': 0.5}" in why and "not derived" in why


def test_cli_ideal_refuses_with_the_condition_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["sim", "fig5-1a", "--controller", "rd1", "--ideal", "--out", str(out)]) == 2
    assert "--ideal: matching: relative degree 1" in capsys.readouterr().err
    assert not out.exists()
    assert main(["sim", "fig6-1b", "--controller", "rd3", "--ideal", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--ideal: ideal parameters of rd3 are derived only where" in err
    assert "Traceback" not in err and not out.exists()
