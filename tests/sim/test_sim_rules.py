"""The rules of the chapter 5/6 scenarios (issue 13, sim/README.md "Rules"), checked on the
shipped scenario files: one rule per quantity, the same in every scenario of a chapter, no
injected uncertainty outside the stress family."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from vfa.sim.loop.controllers import build_controller, gains_mode, law_options
from vfa.sim.scenarios.profile_rule import (
    FACTOR,
    THESIS_SEQUENCE,
    chapter_settling,
    profile_violations,
    schedule_steps,
    segment_length,
    settling_times,
)
from vfa.sim.scenarios.scenario import load_scenario

SCEN = Path(__file__).resolve().parents[2] / "sim" / "scenarios"
THESIS = ["fig5-1a", "fig5-1b", "fig5-1c", "fig6-1a", "fig6-1b", "fig6-1c", "fig6-6"]
INJECTED = [f"{n}-injected" for n in THESIS]


@pytest.fixture(scope="module")
def settle():
    """Slowest nominal settling time per chapter (recomputed from the designs)."""
    return {ch: chapter_settling(load_scenario(f"fig{ch}-1a")) for ch in ("5", "6")}


@pytest.mark.parametrize("name", THESIS + INJECTED)
def test_command_profile_follows_the_settling_rule(name, settle):
    """Every segment >= 3 x the chapter's slowest nominal 5 % settling time, the commands
    change one at a time in the thesis' order, the run ends one segment after the last
    change (sim/scenarios/profile_rule.py)."""
    sc = load_scenario(name)
    ts = settle[name[3]]
    assert profile_violations(sc, ts) == []
    seg = segment_length([ts])
    steps, t_final = schedule_steps(THESIS_SEQUENCE, seg)
    assert sc.t_final == t_final
    for ch, want in steps.items():
        assert [list(s) for s in sc.commands.channel(ch).steps] == want
    # the settled window (last 10 s of a segment) starts > 2 T_s after the change
    assert seg - 10.0 > 2.0 * ts


def test_profile_rule_is_not_vacuous(settle):
    """The thesis-era 600 s profile (segments of 30-70 s) violates the rule; the rule's
    settling time is the slow eta channel of the nominal loop (measured 74.7 / 76.1 s)."""
    from types import SimpleNamespace

    ch = SimpleNamespace
    old = ch(t_final=600.0, commands=ch(channels=(
        ("eta_deg", ch(steps=((30.0, 11.0), (180.0, 12.0), (360.0, 11.0), (480.0, 10.0)))),
        ("az", ch(steps=((90.0, 0.5), (130.0, 0.0), (240.0, -0.5), (290.0, 0.0),
                         (400.0, 0.5), (440.0, 0.0), (530.0, -0.5), (570.0, 0.0)))))))
    bad = profile_violations(old, settle["6"])
    assert len(bad) == 13 and "segment 0-30 s lasts 30 s" in bad[0]
    assert 60.0 < settle["5"] < 90.0 and 60.0 < settle["6"] < 90.0
    assert FACTOR == 3.0


def test_settling_time_of_a_first_order_loop():
    """settling_times on a plant whose reference loop is exactly first order:
    z = 1 - exp(-t) (no prefilter) settles to 5 % at ln(20) s."""
    from types import SimpleNamespace

    plant = SimpleNamespace(A=np.array([[0.0]]), B=np.array([[1.0]]), Bz=np.array([[1.0]]),
                            Cz=np.array([[1.0]]), Dz=None)
    d = SimpleNamespace(plant=plant, K=np.array([[1.0]]), name="first-order")
    assert settling_times(d, 0.0)[0] == pytest.approx(np.log(20.0), abs=0.06)


@pytest.mark.parametrize("name", THESIS)
def test_thesis_scenarios_are_the_nonlinear_model_plus_the_actuator(name):
    """Decision 1: no injected Lambda*, Theta_p*; decision 2: gains scheduled on measured
    eta; one adaptation gain for every law and scenario (no per-law gamma_<kind>)."""
    sc = load_scenario(name)
    assert not sc.uncertainty.Lambda and not sc.uncertainty.Theta
    assert gains_mode(sc) == "scheduled"
    opts = sc.controller_options
    assert opts["gamma"] == 10.0
    assert not [k for k in opts if k.startswith("gamma_")]
    for kind in ("rd1", "rd2", "rd3"):
        assert law_options(sc, kind).get("gamma") == 10.0
    assert "known_wz_zero" not in law_options(sc, "rd3")        # the law as stated


@pytest.mark.parametrize("name", THESIS)
def test_injected_family_differs_only_by_the_uncertainty(name):
    """The stress family: the same file with the printed Lambda*, Theta_p* and a name saying
    so."""
    a, b = (SCEN / f"{n}.toml" for n in (name, f"{name}-injected"))
    la = [x for x in a.read_text().splitlines() if not x.startswith(("name", "description"))]
    lb = [x for x in b.read_text().splitlines() if not x.startswith(("name", "description"))]
    extra = [x for x in lb if x not in la]
    assert extra and all(x.startswith(("[uncertainty]", "Lambda", "Theta", " ", ""))
                         for x in extra)
    sc = load_scenario(f"{name}-injected")
    assert "not the thesis' setup" in sc.description
    np.testing.assert_allclose(sc.uncertainty.Lambda, [[0.91, 0.53], [0.52, 0.79]])


def test_scheduled_law_interpolates_the_model_designs():
    """gains = "scheduled": the rd3 law of fig6-1a is scheduled on the five eta0 points of
    the default grid; at eta0 = 10 deg it equals the fixed-gain law of the reference design
    (the same tuner mu: the scheduled law takes the largest (6.84) over its points)."""
    sc = load_scenario("fig6-1a")
    assert build_controller(sc, "rd3").scheduled
    law = build_controller(sc, "rd3", mu_xi=1e3, mu_nu=1e3)
    fixed = build_controller(sc.replace(controller=tuple(
        (k, v) for k, v in sc.controller if k != "gains")), "rd3", mu_xi=1e3, mu_nu=1e3)
    assert not fixed.scheduled
    rng = np.random.default_rng(3)
    xc = fixed.initial_state() + 0.01 * rng.normal(size=fixed.n_xc)
    y, z = rng.normal(size=3) * 0.01, rng.normal(size=2) * 0.01
    a = law.evaluate(xc, y, z, np.radians(10.0))
    b = fixed.evaluate(xc, y, z, np.radians(10.0))
    for p, q in zip(a, b, strict=True):
        assert np.abs(p - q).max() <= 1e-9 * np.abs(q).max()
    with pytest.raises(ValueError, match="gains"):
        gains_mode(sc.replace(controller=(("gains", "sometimes"),)))
