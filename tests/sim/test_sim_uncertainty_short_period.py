"""Why the chapter-5 baseline leaves the envelope on fig5-1a (sim/NOTES.md "The injected stress
family").

The injected Lambda*, Theta_p* (text after (5.31), applied after the actuators as in
``vfa.sim.loop.plant``: ``Lambda* (delta + Theta_p*^T (x_p - x_p0))``) turn the short-period
mode from well damped into almost undamped - on the printed (5.31) model as on ours - and
the table baseline K then destabilises it. These are the measured mechanisms behind a
thesis label we do not reproduce; the tests pin them so that a model or design change that
alters the explanation is noticed.
"""

from __future__ import annotations

import numpy as np
import pytest
from vfa.controller.plants.vfa_plant import corrected_5_31
from vfa.sim.analysis.snapshot import plant_linearization, snapshot_loop
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.scenarios.scenario import UncertaintySpec, load_scenario


def _short_period(A: np.ndarray) -> complex:
    """The open-loop pair with the largest imaginary part (the short period here)."""
    ev = np.linalg.eigvals(A)
    return ev[np.argmax(ev.imag)]


def _damping(lam: complex) -> float:
    return -lam.real / abs(lam)


def test_injected_uncertainty_removes_short_period_damping_on_printed_5_31():
    unc = load_scenario("fig5-1a-injected").uncertainty
    Lam, ThT = np.asarray(unc.Lambda, float), np.asarray(unc.Theta, float)
    P = corrected_5_31()
    names = list(P.state_names)
    xp = [names.index(s) for s in ("V", "alpha", "theta", "q", "eta", "etadot")]
    dd = [names.index(s) for s in names if s.startswith("d_")]
    A8 = P.A[np.ix_(xp + dd, xp + dd)]
    S = A8[:6, 6:8]  # surface columns of the x_p rows
    At = A8.copy()  # d_surf = Lambda* (delta + Theta_p*^T x_p)
    At[:6, 6:8] = S @ Lam
    At[:6, :6] = A8[:6, :6] + S @ Lam @ ThT
    nom, unc_ = _short_period(A8), _short_period(At)
    assert nom.real == pytest.approx(-1.683, abs=0.01)
    assert nom.imag == pytest.approx(5.797, abs=0.01)
    assert _damping(nom) > 0.25
    assert -0.2 < unc_.real < 0.0 and 6.5 < unc_.imag < 7.0
    assert _damping(unc_) < 0.02


def test_injected_uncertainty_removes_short_period_damping_on_the_simulator_plant():
    """The same on the simulator's plant (nonlinear VFA linearized at the reference trim,
    true first-order actuators): nominal pair as printed, injected pair nearly undamped."""
    sc = load_scenario("fig5-1a-injected")
    nominal = sc.replace(uncertainty=UncertaintySpec(states=sc.uncertainty.states))
    nom = _short_period(plant_linearization(build_plant(nominal))[0])
    unc = _short_period(plant_linearization(build_plant(sc))[0])
    assert nom.real == pytest.approx(-1.683, abs=0.01)
    assert nom.imag == pytest.approx(5.797, abs=0.01)
    assert -0.2 < unc.real < 0.0 and 6.5 < unc.imag < 7.0
    assert _damping(unc) < 0.02


def test_fig5_1a_baseline_frozen_loop_unstable_only_with_the_injection():
    sc = load_scenario("fig5-1a-injected")
    ctrl = build_controller(sc, "baseline")
    nominal = sc.replace(uncertainty=UncertaintySpec(states=sc.uncertainty.states))
    ev_unc = snapshot_loop(build_plant(sc), ctrl, ctrl.initial_state(), "unc").closed_loop_eigs
    ev_nom = snapshot_loop(build_plant(nominal), ctrl, ctrl.initial_state(), "nom").closed_loop_eigs
    assert ev_nom.real.max() < -0.05
    top = ev_unc[np.argmax(ev_unc.real)]
    # measured +0.196 +- 7.10j; the compiled run without commands grows at the same rate
    assert 0.1 < top.real < 0.3 and 6.5 < abs(top.imag) < 7.5
