"""The shipped scenario ``vfa-rd4``: the nonlinear VFA with third-order actuators (relative
degree 4) under the fig6-1 rules.

* it validates and follows the rules of the chapter 5/6 scenarios (``[controller]`` as fig6-1b,
  the thesis' command sequence, segments of 3 x the slowest nominal settling time of its
  designs: 77.1 s for rd4 / its baseline -> 240 s);
* the simulator's plant is the VFA with the actuator model of ``controller/plants/actuated.py`` in
  front: its linearization's actuator block is the exact :func:`actuator_chain` of the
  scenario's constants and ``u -> (q, w_eta, w_Az)`` has relative degree 4;
* the baseline (the rd4 design's observer-based controller) is the rd4 law with adaptation
  off: both give the same closed loop at t = 0.

The outcomes of the full 3120 s runs (rd4 and rd3 leave the envelope ~60 s after the first
dihedral step, the baseline succeeds) take minutes and are documented in sim/NOTES.md
section 15, not asserted here.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
from vfa.controller.plants.actuated import actuator_chain
from vfa.sim.analysis.snapshot import plant_linearization, snapshot_loop
from vfa.sim.loop.controllers import build_controller, design_for, law_options
from vfa.sim.loop.plant import build_plant
from vfa.sim.scenarios.profile_rule import (
    THESIS_SEQUENCE,
    chapter_settling,
    profile_violations,
    schedule_steps,
    segment_length,
)
from vfa.sim.scenarios.scenario import load_scenario, scenario_names


def test_vfa_rd4_validates_and_follows_the_fig6_1_rules():
    sc = load_scenario("vfa-rd4")
    ref = load_scenario("fig6-1b")
    assert "vfa-rd4" in scenario_names()
    assert sc.plant == ref.plant and sc.actuators.order == 3
    assert (sc.actuators.tau, sc.actuators.omega_n, sc.actuators.zeta) == (1.0, 1.0, 0.7)
    assert sc.controller == ref.controller and sc.commands.shaping_tau == ref.commands.shaping_tau
    assert sc.uncertainty == ref.uncertainty and sc.dt == ref.dt and sc.seed == ref.seed
    assert law_options(sc, "rd4") == law_options(ref, "rd3") == {"gamma": 10.0}
    ts = chapter_settling(sc)
    assert 77.0 < ts < 77.2                                # rd4's baseline, eta channel
    seg = segment_length([ts])
    assert seg == 240.0 and profile_violations(sc, ts) == []
    steps, t_final = schedule_steps(THESIS_SEQUENCE, seg)
    assert sc.t_final == t_final == 3120.0
    for ch, want in steps.items():
        assert [list(s) for s in sc.commands.channel(ch).steps] == want
    assert design_for("baseline", 3, "nonlinear") == "rd4"
    assert design_for("rd3", 3, "nonlinear") == "rd3"


def test_vfa_rd4_plant_has_relative_degree_4():
    """The simulator's linearization at the trim: the actuator block is the exact third-order
    chain of the scenario's constants; ``q`` and ``A_z`` (so ``w_Az``) see ``u`` first through
    ``A^3 B`` and ``A^2 B``, the integral errors' measurement ``[C_q A^3 B; C_Az A^2 B]`` has
    rank 2: uniform relative degree 4 of ``u -> (q, w_eta, w_Az)``."""
    sc = load_scenario("vfa-rd4")
    plant = build_plant(sc)
    A, B, C, _ = plant_linearization(plant)                   # exact Jacobians, h dropped
    names = [n for n in plant.state_names if n != "h"]
    ia = [names.index(s) for s in ("delta_0", "delta_1", "delta_dot_0", "delta_dot_1",
                                   "delta_c_0", "delta_c_1")]
    Aa, Ba, _ = actuator_chain(2, 3, tau=1.0, omega_n=1.0, zeta=0.7)
    assert np.allclose(A[np.ix_(ia, ia)], Aa, rtol=0, atol=1e-12)
    assert np.allclose(B[ia], Ba, rtol=0, atol=1e-12)
    assert not np.any(np.delete(B, ia, axis=0))
    iq, iaz = plant.y_names.index("q"), plant.y_names.index("Az")
    mk = [C @ np.linalg.matrix_power(A, j) @ B for j in range(4)]
    for j in range(3):
        assert np.abs(mk[j][iq]).max() < 1e-12, j
    for j in range(2):
        assert np.abs(mk[j][iaz]).max() < 1e-12, j
    assert np.linalg.matrix_rank(np.vstack([mk[3][iq], mk[2][iaz]])) == 2


def test_vfa_rd4_baseline_is_rd4_with_adaptation_off():
    """The scenario's baseline and rd4 with ``gamma = 0`` are the same loop at t = 0 (same
    ``u`` and state rates at the initial state for a step of both commands)."""
    sc = load_scenario("vfa-rd4").replace(controller=(("gamma", 10.0),))   # fixed gains
    base = build_controller(sc, "baseline")
    rd4 = build_controller(sc, "rd4", gamma=0.0)
    y = np.array([0.01, 0.02, 0.1])
    z = np.array([np.radians(1.0), 0.5])
    ub, _ = base.evaluate(base.initial_state(), y, z, np.radians(10.0))
    ur, _ = rd4.evaluate(rd4.initial_state(), y, z, np.radians(10.0))
    assert np.allclose(ub, ur, rtol=1e-12, atol=1e-15)


def _max_re(sc, law, eta0_deg: float) -> tuple[float, float]:
    """(largest real part, |imaginary part| there) of ``law``'s frozen initial loop on the
    true plant linearized at the trim of ``eta0_deg`` (as test_sim_label_mechanisms)."""
    plant = build_plant(sc.replace(plant=dataclasses.replace(sc.plant, eta0_deg=eta0_deg)))
    ev = snapshot_loop(plant, law, law.initial_state(), "t=0", margins=False).closed_loop_eigs
    ev = ev[np.abs(ev) > 1e-9]
    i = int(np.argmax(ev.real))
    return float(ev[i].real), abs(float(ev[i].imag))


def test_vfa_rd4_initial_loops_per_commanded_dihedral():
    """Frozen initial loops on the third-order truth (measured, 1/s @ rad/s): the rd4 design's
    baseline (= rd4's initial loop) -0.032, -0.032, -0.032 at 10, 11, 12 deg; rd3's (its
    design lacks the 1 s lag) -0.032, -0.011 @ 1.78, +0.017 @ 1.80: rd3 starts from a loop
    that is unstable at 12 deg and lightly damped at 11 deg."""
    sc = load_scenario("vfa-rd4")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        laws = {k: build_controller(sc, k) for k in ("baseline", "rd3")}
    base = [_max_re(sc, laws["baseline"], e)[0] for e in (10.0, 11.0, 12.0)]
    assert all(-0.034 < v < -0.030 for v in base), base
    rd3 = [_max_re(sc, laws["rd3"], e) for e in (10.0, 11.0, 12.0)]
    assert -0.034 < rd3[0][0] < -0.030
    assert -0.013 < rd3[1][0] < -0.009 and abs(rd3[1][1] - 1.78) < 0.01
    assert 0.015 < rd3[2][0] < 0.019 and abs(rd3[2][1] - 1.80) < 0.01


def test_vfa_rd4_11deg_is_vfa_rd4_inside_the_stable_region():
    """The variant of sim/NOTES.md ("where rd4 applies"): vfa-rd4's plant, actuators and rules, the
    Psi rows on w_z held at 0 (known_wz_zero) and only the 10-11 deg part of the profile."""
    sc, ref = load_scenario("vfa-rd4-11deg"), load_scenario("vfa-rd4")
    assert sc.plant == ref.plant and sc.actuators == ref.actuators and sc.dt == ref.dt
    assert law_options(sc, "rd4") == {"gamma": 10.0, "known_wz_zero": True}
    eta = [v for _, v in sc.commands.channel("eta_deg").steps]
    assert max(eta) == 11.0 and sc.t_final == 1200.0
    assert [list(s) for s in sc.commands.channel("az").steps] == [[480.0, 0.5], [720.0, 0.0]]
