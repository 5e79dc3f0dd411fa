"""Margins: return-difference and classical margins on loops with known answers."""

import numpy as np
import pytest
from vfa.controller.analysis.loop_gain import LoopGain, lqr_loop, observer_loop
from vfa.controller.analysis.margins import (
    classical_margins,
    input_loop_margins,
    return_difference_margins,
)


def _siso(num, den):
    """Controllable canonical realisation of num/den (deg num < deg den, den monic)."""
    den = np.asarray(den, float)
    n = len(den) - 1
    num = np.concatenate([np.zeros(n - len(num)), np.asarray(num, float)])
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1] = -den[:0:-1]
    B = np.zeros((n, 1))
    B[-1] = 1
    C = num[::-1].reshape(1, n)
    return LoopGain(A, B, C, np.zeros((1, 1)))


def test_classical_margins_k_over_s_s_plus_1():
    # L = 1/(s(s+1)): crossover w^2 (1 + w^2) = 1, PM = 90 - atan(w), GM = inf
    lg = _siso([1.0], [1.0, 1.0, 0.0])
    cm = classical_margins(lg)
    w = np.sqrt((np.sqrt(5) - 1) / 2)
    assert cm.pm_deg == pytest.approx(90 - np.degrees(np.arctan(w)), abs=1e-6)
    assert cm.w_gc == pytest.approx(w, rel=1e-6)
    assert cm.gm_db == (-np.inf, np.inf)


def test_classical_gain_margin_third_order():
    # L = k / (s+1)^3 has phase -180 at w = sqrt(3), |L| = k / 8 there: GM = 8 / k
    k = 2.0
    lg = _siso([k], np.poly([-1, -1, -1]))
    cm = classical_margins(lg)
    assert cm.gm_db[1] == pytest.approx(20 * np.log10(8 / k), abs=1e-6)


def test_return_difference_against_dense_grid():
    lg = _siso([4.0, 2.0], [1.0, 3.0, 1.0, 0.0])
    mg = return_difference_margins(lg)
    w = np.logspace(-3, 3, 200001)
    s = 1j * w
    L = (4 * s + 2) / (s**3 + 3 * s**2 + s)
    rS, rT = np.min(np.abs(1 + L)), np.min(np.abs(1 + 1 / L))
    assert mg.r_S == pytest.approx(rS, abs=1e-6)
    assert mg.r_T == pytest.approx(rT, abs=1e-6)
    assert mg.gm_db[1] == pytest.approx(-20 * np.log10(1 - rS), abs=1e-4)
    lo = 20 * np.log10(1 - rT) if rT < 1 else -np.inf
    assert mg.gm_db[0] == pytest.approx(lo, abs=1e-4)
    assert mg.pm_deg == pytest.approx(np.degrees(2 * np.arcsin(min(rS, rT) / 2)), abs=1e-4)


def test_lqr_loop_kalman_inequality():
    # LQR with R = rho I satisfies |1 + L| >= 1 => r_S >= 1 (up to rounding), PM >= 60
    rng = np.random.default_rng(0)
    A = rng.normal(size=(4, 4))
    B = rng.normal(size=(4, 1))
    from vfa.controller.design.lqr import lqr_gain

    K, _ = lqr_gain(A, B, 1.0, 1.0)
    mg = input_loop_margins(lqr_loop(A, B, K))
    assert mg.r_S >= 1 - 1e-6
    assert mg.gm_db[1] == np.inf
    assert mg.classical.pm_deg >= 60 - 1e-6


def test_mimo_decoupled_loop_at_a_time():
    l1 = _siso([1.0], [1.0, 1.0, 0.0])
    l2 = _siso([2.0], np.poly([-1, -1, -1]))
    A = np.block([[l1.A, np.zeros((2, 3))], [np.zeros((3, 2)), l2.A]])
    B = np.block([[l1.B, np.zeros((2, 1))], [np.zeros((3, 1)), l2.B]])
    C = np.block([[l1.C, np.zeros((1, 3))], [np.zeros((1, 2)), l2.C]])
    lg = LoopGain(A, B, C, np.zeros((2, 2)))
    cm = classical_margins(lg)
    assert cm.method == "loop-at-a-time"
    assert cm.pm_deg == pytest.approx(min(classical_margins(l1).pm_deg,
                                          classical_margins(l2).pm_deg), abs=1e-6)
    assert cm.gm_db[1] == pytest.approx(20 * np.log10(4.0), abs=1e-6)
    rd = return_difference_margins(lg)
    assert rd.r_S == pytest.approx(min(return_difference_margins(l1).r_S,
                                       return_difference_margins(l2).r_S), abs=1e-6)


def test_observer_loop_recovers_lqr_for_large_gain():
    """Lemma 4.6 i): L_u -> L_u* as the observer gain grows along Bbar (here square)."""
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 1.0]])  # zero at -1 (minimum phase)
    K = np.array([[1.0, 0.5]])
    w = np.array([0.1, 1.0, 10.0])
    ref = lqr_loop(A, B, K).freqresp(w)
    errs = []
    for q in (1e1, 1e3, 1e5):
        errs.append(np.abs(observer_loop(A, B, C, K, q * B).freqresp(w) - ref).max())
    assert errs[2] < errs[1] < errs[0] and errs[2] < 1e-3


def test_classical_margins_agree_with_python_control():
    """Independent implementation: python-control's stability_margins on random loops
    k (s + z) / ((s + a)(s + b)(s + c)(s + d)) that have gain and phase crossovers."""
    import control

    rng = np.random.default_rng(11)
    n_pm = n_gm = 0
    for _ in range(8):
        poles = -rng.uniform(0.2, 5.0, size=4)
        zero = rng.uniform(0.5, 10.0)
        dc = rng.uniform(2.0, 30.0)
        k = dc * np.prod(-poles) / zero
        lg = _siso([k, k * zero], np.poly(poles))
        ours = classical_margins(lg)
        gm, pm, _, _, _, _ = control.stability_margins(
            control.ss(lg.A, lg.B, lg.C, lg.D), returnall=True)
        pm = np.atleast_1d(pm)
        pm = pm[np.isfinite(pm)]
        if pm.size:
            ref = np.min(np.abs(((pm + 180) % 360) - 180))
            assert ours.pm_deg == pytest.approx(ref, abs=1e-5)
            n_pm += 1
        g = [x for x in np.atleast_1d(gm) if np.isfinite(x) and x > 1]
        if g:
            assert ours.gm_db[1] == pytest.approx(20 * np.log10(min(g)), abs=1e-5)
            n_gm += 1
    assert n_pm >= 6 and n_gm >= 2


def _integrator_plus_light_resonance(zeta: float = 0.005, w0: float = 6.8) -> LoopGain:
    """``L = 0.1 / (s + 1e-15) + g w0^2 / (s^2 + 2 zeta w0 s + w0^2)``, ``g = 4.8 zeta``: the
    Nyquist circle of the resonance passes near -1 over a band ~zeta w0 wide."""
    g = 4.8 * zeta
    A = np.array([[-1e-15, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -w0**2, -2 * zeta * w0]])
    B = np.array([[1.0], [0.0], [1.0]])
    C = np.array([[0.1, g * w0**2, 0.0]])
    return LoopGain(A, B, C, np.zeros((1, 1)))


def test_default_grid_finds_a_narrow_dip_next_to_a_near_zero_pole():
    # a pole at -1e-15 used to start the grid at 1e-17 rad/s (28 points per decade) and the
    # 0.03 rad/s wide dip at 6.8 rad/s was stepped over (sim/NOTES.md "The injected stress family")
    lg = _integrator_plus_light_resonance()
    mg = return_difference_margins(lg)
    w = np.unique(np.concatenate([np.logspace(-4, 4, 100001), np.linspace(6.0, 7.6, 400001)]))
    s = 1j * w
    L = 0.1 / (s + 1e-15) + 4.8 * 0.005 * 6.8**2 / (s**2 + 2 * 0.005 * 6.8 * s + 6.8**2)
    rS, rT = np.min(np.abs(1 + L)), np.min(np.abs(1 + 1 / L))
    assert rS < 0.5  # the dip is real and deep
    assert mg.r_S == pytest.approx(rS, abs=1e-6)
    assert mg.r_T == pytest.approx(rT, abs=1e-6)
