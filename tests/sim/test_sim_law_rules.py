"""The rules for the adaptive laws' parameters (vfa.sim.loop.law_rules, issue 25 section 3): the
mathematics of the Gamma rule, the sigma / projection rules, and that a run records them."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from vfa.sim.cli import main
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.law_rules import (
    SEPARATION,
    adaptation_time,
    compact,
    gamma_for_rate,
    probe_times,
    projection_rule,
    reduced_rate,
    reference_decay_rate,
    sigma_rule,
)
from vfa.sim.scenarios.scenario import load_scenario


def _mrac(c: float, a: float = 2.0, n_phi: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Jacobian pieces of a scalar model-reference error loop with a constant regressor of
    size ``c`` (per entry): e' = -a e + phi^T th~, th~' = -gamma phi e; states (e, th~)."""
    phi = np.full(n_phi, c)
    n = 1 + n_phi
    J0 = np.zeros((n, n))
    J0[0, 0] = -a
    J0[0, 1:] = phi
    D = np.zeros((n, n))
    D[1:, 0] = -phi
    return J0, D


def test_reduced_rate_is_the_averaged_adaptation_rate() -> None:
    # singular perturbation: th~' = -gamma |phi|^2 / a th~ -> rate |phi|^2 / a per unit gamma
    J0, D = _mrac(3.0, a=2.0)
    assert reduced_rate(J0, D) == pytest.approx(9.0 / 2.0, rel=1e-12)
    # and it is the slow eigenvalue of the full loop for small gamma (first order in gamma)
    g = 1e-4
    slow = np.abs(np.linalg.eigvals(J0 + g * D)).min()
    assert slow / g == pytest.approx(4.5, rel=1e-3)


def test_normalised_gain_gives_the_same_time_scale_for_scaled_regressors() -> None:
    t_a = 75.0
    slow = []
    for c in (0.1, 1.0, 30.0):
        J0, D = _mrac(c, n_phi=3)
        g = gamma_for_rate(reduced_rate(J0, D), t_a)
        # the fastest adaptation mode: all but the one fast error mode (two directions of
        # the 3-vector are not excited: eigenvalue 0)
        slow.append(np.sort(np.abs(np.linalg.eigvals(J0 + g * D)))[-2])
    # the same adaptation mode whatever the regressor's size (up to the 3 digits of g) ...
    assert np.allclose(slow, slow[0], rtol=1e-3)
    # ... and it is 1 / t_a up to the averaging's next order, 1 / (a t_a) = 0.7 % here
    assert slow[0] == pytest.approx(1.0 / t_a, rel=1e-2)


def test_no_regressor_no_rate_and_the_rule_refuses() -> None:
    J0, D = _mrac(0.0)
    assert reduced_rate(J0, D) == 0.0
    with pytest.raises(ValueError, match="no regressor excitation"):
        gamma_for_rate(0.0, 10.0)


def test_reference_time_scale() -> None:
    # A - BK of a double integrator with K = [2, 3]: poles -1, -2 -> slowest rate 1
    om = reference_decay_rate([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[2.0, 3.0]])
    assert om == pytest.approx(1.0)
    assert adaptation_time(om) == pytest.approx(SEPARATION)
    with pytest.raises(ValueError, match="not Hurwitz"):
        reference_decay_rate([[1.0]], [[1.0]], [[0.0]])


def test_probe_reaches_the_largest_excursion_of_every_command() -> None:
    sc = load_scenario("fig5-1a")
    times = probe_times(sc)
    # changes at 230, 460, ... s; eta reaches 12 deg (its largest excursion from 10) at
    # 920 s: the probe ends with that segment, one sample 1 s before each segment's end
    assert times == [459.0, 689.0, 919.0, 1149.0]
    assert probe_times(sc.replace(t_final=1500.0)) == times


def test_sigma_and_projection_rules() -> None:
    assert sigma_rule(load_scenario("fig6-1b"))[:2] == (0.0, "noise-free")
    assert sigma_rule(load_scenario("fig4-5c"))[:2] == (1e-3, "noise")   # 0.15 noise
    assert projection_rule("rd1", {"Theta_max": 4.0})[0] is True
    assert projection_rule("rd1", {})[0] is None
    assert projection_rule("rd2", {"Theta_max": 4.0})[0] is None


def test_an_explicit_gain_wins_and_is_recorded_as_given() -> None:
    sc = load_scenario("fig4-5b")                  # [controller] gamma = 1000
    law = build_controller(sc, "rd1")
    rules = law.options["rules"]
    assert rules["gamma"] == {"value": 1000.0, "rule": "given"}
    assert law.config.gamma_theta == 1000.0
    assert compact(rules)["gamma_rule"] == "given"
    law = build_controller(sc, "rd1", gamma=3.0)
    assert law.options["rules"]["gamma"]["value"] == 3.0 and law.config.gamma_theta == 3.0
    assert "rules" not in build_controller(sc, "baseline").options
    # the rule on request, from the option
    law = build_controller(sc.replace(controller=tuple((k, v) for k, v in sc.controller
                                                       if k != "gamma")), "rd1", gamma="rule")
    assert law.options["rules"]["gamma"]["rule"] == "time-scale"


def test_rule_gain_on_request() -> None:
    sc = load_scenario("fig4-5b")
    sc = sc.replace(controller=tuple((k, "rule" if k == "gamma" else v)
                                     for k, v in sc.controller))
    law = build_controller(sc, "rd1")
    g = law.options["rules"]["gamma"]
    assert g["rule"] == "time-scale"
    assert law.config.gamma_theta == g["value"] == law.config.gamma_lambda
    # (2): gamma x rate per gamma = 1 / T_a, T_a = SEPARATION / omega_m (3 digits of gamma)
    assert g["t_adapt_s"] == pytest.approx(SEPARATION / g["omega_m_1_s"])
    assert g["value"] * g["rate_per_gamma_1_s"] * g["t_adapt_s"] == pytest.approx(1.0,
                                                                                   rel=5e-3)


def test_vfa_sim_run_record_carries_the_rules(tmp_path) -> None:
    out = tmp_path / "run"
    assert main(["sim", "fig4-5b", "--controller", "rd1", "--t-final", "1", "--out",
                 str(out)]) == 0
    rec = json.loads((out / "metrics.json").read_text())["rules"]
    assert rec["gamma"] == {"value": 1000.0, "rule": "given"}
    # no rule asked for: nothing is evaluated, the record names the law's own default
    assert rec["dt"]["rule"] == "scenario-step" and rec["sigma"]["rule"] == "law-default"


def test_results_section_names_each_laws_recorded_gain(tmp_path) -> None:
    from vfa.sim.campaign.payoff_results import law_gammas

    (tmp_path / "runs.csv").write_text(
        "run,controller,rules.gamma,rules.gamma_rule\n0,baseline,,\n0,rd3,0.591,time-scale\n"
        "1,rd3,0.591,time-scale\n0,rd2,,\n")
    assert law_gammas(tmp_path) == {"baseline": "-", "rd3": "0.591 (time-scale)", "rd2": "-"}


# -- the divergence term (vfa.sim.loop.divergence_rule, rule v2 (3), (4)) -----------------

def test_divergence_rule_on_a_scalar_loop_with_a_known_unstable_rate() -> None:
    from vfa.sim.loop.divergence_rule import (
        DIVERGENCE_SEPARATION,
        corners,
        fastest_divergence,
        gamma_for_divergence,
        stiffness_cap,
    )

    # x' = a x + b u, u = -k x with b in the declared set [0.5, 2]: the loop's only
    # eigenvalue is a - b k, so the fastest divergence is at the low corner, a - 0.5 k
    a, k = 1.0, 1.2
    eigs = {f"b={c['b']:g}": [a - c["b"] * k] for c in corners({"b": (0.5, 2.0)})}
    lam_u, at = fastest_divergence(eigs)
    assert (lam_u, at) == (pytest.approx(0.4), "b=0.5")
    # the reduced rate of the scalar MRAC (|phi|^2 / a_e, phi^2 = 10, a_e = 20): rho = 0.5
    # per unit gamma; (3) asks gamma rho = DIVERGENCE_SEPARATION lambda_u
    J0, D = _mrac(10.0 ** 0.5, a=20.0)
    rho = reduced_rate(J0, D)
    g = gamma_for_divergence(lam_u, rho)
    assert g * rho == pytest.approx(DIVERGENCE_SEPARATION * 0.4, rel=1e-3)
    # and the full loop's adaptation mode at that gain is that fast, up to the averaging's
    # next order (gamma rho / a_e = 2 % here: s^2 + 20 s + 10 g = 0 gives 0.408)
    slow = np.abs(np.linalg.eigvals(J0 + g * D)).min()
    assert slow == pytest.approx(DIVERGENCE_SEPARATION * 0.4, rel=0.03)
    # a stable initial loop on every corner: no divergence term
    assert gamma_for_divergence(fastest_divergence({"b=2": [a - 2 * k]})[0], rho) == 0.0
    # the cap: the adaptation mode -gamma rho at 0.8 x the RK4 real-axis limit
    cap = stiffness_cap(rho, 0.005)
    assert cap * rho * 0.005 == pytest.approx(0.8 * 2.785, rel=2e-3)


def test_divergence_rate_of_the_vfa_is_the_frozen_initial_loop_at_the_corner() -> None:
    from vfa.sim.analysis.snapshot import nominal_scenario, snapshot_loop
    from vfa.sim.loop.divergence_rule import command_levels, corner_scenario, divergence_rate
    from vfa.sim.loop.plant import build_plant

    sc = nominal_scenario(load_scenario("fig6-1a"))
    law = build_controller(sc, "baseline")
    dset = {"actuator.omega_n": (2.0, 2.0), "actuator.zeta": (0.5, 0.5)}
    d = divergence_rate(sc, law, dset)
    assert d["at"] == "actuator.omega_n=2, actuator.zeta=0.5, eta=12 deg"
    # independently: fig6-1b's own scenario trimmed at 12 deg, the law at its initial state
    fig = load_scenario("fig6-1b")
    fig = fig.replace(plant=dataclasses.replace(fig.plant, eta0_deg=12.0))
    ev = snapshot_loop(build_plant(fig), law, np.asarray(law.initial_state()), "x",
                       margins=False).closed_loop_eigs
    assert d["lambda_u_1_s"] == pytest.approx(float(ev.real.max()), rel=1e-9)
    assert d["lambda_u_1_s"] > 0.05                  # fig6-1b's baseline diverges at 12 deg
    assert command_levels(sc) == [10.0, 11.0, 12.0]
    c = corner_scenario(sc, {"lambda_scale": 0.5, "actuator.omega_n": 3.0})
    assert c.uncertainty.Lambda == ((0.5, 0.0), (0.0, 0.5)) and c.actuators.omega_n == 3.0


def test_the_rule_does_not_read_the_sampled_truth(monkeypatch, tmp_path) -> None:
    """Two samples of a campaign (other actuators, Lambda*) get the same rule value
    and record: the rule sees the base scenario's declaration only. The probe run (15-40 s)
    is replaced by a stub that records which scenario it was given."""
    import vfa.sim.loop.law_rules as lr

    seen = []

    def probe(nom, make_law):
        seen.append(nom)
        return {"rate_per_gamma": 0.3, "at_t": 1149.0, "rates": {"1149": 0.3}}

    monkeypatch.setattr(lr, "adaptation_rate", probe)
    monkeypatch.setattr(lr, "CACHE_DIR", tmp_path / "rules")
    base = load_scenario("fig5-1a")
    base = base.replace(controller=(("gamma", "rule"), ("gains", "scheduled"),
                                    ("uncertainty_set", (("actuator.tau", (0.3, 3.0)),))))
    recs = []
    for tau, lam in ((0.31, 0.3), (2.9, 1.0)):
        sc = base.replace(actuators=dataclasses.replace(base.actuators, tau=tau),
                          uncertainty=dataclasses.replace(
                              base.uncertainty, Lambda=((lam, 0.0), (0.0, lam))))
        lr._CACHE.clear()
        recs.append(build_controller(sc, "rd2").options["rules"])
    assert recs[0] == recs[1]
    g = recs[0]["gamma"]
    assert g["declared_set"] == {"actuator.tau": [0.3, 3.0]}
    # the probe ran on the design plant both times, never on a sample's actuator or Lambda*
    assert all(s.actuators.tau == 1.0 and s.uncertainty.Lambda is None for s in seen)
    # the corner tau = 0.3 at 12 deg is where the nominal loop diverges (the box's edge)
    assert g["divergence_at"].startswith("actuator.tau=0.3") and g["lambda_u_1_s"] > 0
    assert g["value"] == max(g["gamma_time_scale"], g["gamma_divergence"])
    # the second process reads the record from the content cache: no probe
    lr._CACHE.clear()
    n = len(seen)
    assert build_controller(base, "rd2").options["rules"] == recs[0]
    assert len(seen) == n


def test_declared_set_is_checked() -> None:
    from vfa.sim.loop.divergence_rule import declared_set

    sc = load_scenario("fig5-1a")
    assert declared_set(sc) == {"actuator.tau": (1.0, 4.0)}       # Fig. 5-1a-c
    assert declared_set(load_scenario("fig4-5b")) == {}
    for bad, msg in (({"actuator.tauu": (1, 2)}, "unknown name"),
                     ({"actuator.tau": (2, 1)}, "0 < low <= high")):
        with pytest.raises(ValueError, match=msg):
            declared_set(sc.replace(controller=(("uncertainty_set", tuple(bad.items())),)))
