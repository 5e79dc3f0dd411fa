"""Chapter 4 reproduced from the printed model (4.43)/(4.44) with the thesis' parameters.

Expected numbers are the thesis' printed ones (4.45)-(4.53) and Section 4.3.1 text; the
conventions are those of shared/spec/thesis-reproduction.md (see controller/NOTES.md).
"""

import numpy as np
import pytest
from vfa.controller.analysis.closed_loop import (
    frozen_adaptive_controller,
    observer_controller,
    snapshot,
    spr_frequency_check,
)
from vfa.controller.design.certificates import check_spr
from vfa.controller.design.designs import design_obltr, design_rd1
from vfa.controller.design.obltr import min_trace_P0
from vfa.controller.plants.thesis_plants import thesis_plant_4_43, thesis_plant_4_44

RTOL = 0.006  # 0.6 %

THESIS_PARAMS = dict(Q=[1, 1, 0.01, 0.01, 0.01], R=10, eps=10, shift=0.2, pshift=0.0, QI=80,
                     rho=5, Lambda_max=1.1, Theta_max=32)

K_4_45 = [[-0.9154, 0.2534, 0.1382, 0.5614, -0.0316]]
B2_4_46 = [[0], [0.9699], [0], [0], [0.2437]]
S_4_47 = [[0.2437, -0.9699], [0.9699, 0.2437]]
L_4_48 = [[-4.116, 6.949], [41.94, -52.53], [0, 0], [1.011, -1.708], [-120.74, 208.44]]
S1_4_49 = [[0.2437, -0.9699]]
_P = [
    [82.71, 0.689, -139.7, -19.21, -2.741],
    [0, 0.9489, -1.372, -0.2030, 0.2036],
    [0, 0, 963.9, 140.3, 5.462],
    [0, 0, 0, 26.70, 0.8079],
    [0, 0, 0, 0, 0.1898],
]
P_4_50 = np.triu(_P) + np.triu(_P, 1).T
L_RHO_4_51 = [[-5.084, 10.80], [53.94, -80.40], [0, 0], [1.249, -2.655], [-148.6, 324.37]]
# (4.52) with the sign typo of entry (3,1) corrected (+0.286 printed, see NOTES.md)
L_V_4_52 = [[-3.200, 12.41], [42.07, -94.32], [-0.286, -0.109], [1.325, -3.187],
            [-94.32, 382.3]]
W1_4_53 = [[0.2437, -0.9699]]
_P0 = [
    [41.72, 0.3328, -1.5328, -2.162, -1.325],
    [0, 0.9457, -0.0177, -0.0194, 0.2161],
    [0, 0, 16.35, 2.881, 0.0703],
    [0, 0, 0, 1.215, 0.0772],
    [0, 0, 0, 0, 0.1398],
]
P0_4_55 = np.triu(_P0) + np.triu(_P0, 1).T


def assert_close_entrywise(actual, printed, rtol=RTOL):
    """Each printed nonzero entry within rtol; printed zeros within rtol * max|printed|."""
    a = np.asarray(actual, dtype=float)
    t = np.asarray(printed, dtype=float)
    assert a.shape == t.shape
    tol = np.where(t != 0, rtol * np.abs(t), rtol * np.abs(t).max())
    bad = np.abs(a - t) > tol
    assert not bad.any(), f"entries {np.argwhere(bad).tolist()}: got {a[bad]}, printed {t[bad]}"


@pytest.fixture(scope="module")
def rd1():
    return design_rd1(thesis_plant_4_44(), **THESIS_PARAMS)


@pytest.fixture(scope="module")
def obltr():
    return design_obltr(thesis_plant_4_44(), Q=[1, 1, 0.01, 0.01, 0.01], R=10, v=6e-4, Qv0=1,
                        Rv0=1e4)


def test_lqr_gain_4_45(rd1):
    assert_close_entrywise(rd1.K, K_4_45)


def test_squaring_up_4_46_and_zeros(rd1):
    assert_close_entrywise(rd1.B_s1, B2_4_46)
    assert rd1.squaring.case == "II" and not rd1.squaring.lqr_used  # A~22* already Hurwitz
    np.testing.assert_allclose(np.sort(rd1.squaring.zeros.real), [-6.515, -0.662, -0.0506],
                               rtol=2e-3)
    assert np.all(np.abs(rd1.squaring.zeros.imag) < 1e-9)


def test_mixing_4_47_4_49(rd1):
    assert_close_entrywise(rd1.S, S_4_47)
    assert_close_entrywise(rd1.S1, S1_4_49)
    # "C-bar B-bar = (C-bar B-bar)^T > 0"; diag(24.58, 1) up to rotation
    CB = rd1.Cbar @ rd1.Bbar
    np.testing.assert_allclose(CB, CB.T, atol=1e-12)
    np.testing.assert_allclose(np.linalg.eigvalsh(CB), [1.0, 24.58], rtol=1e-3)


def test_observer_gains_4_48_4_51(rd1):
    assert_close_entrywise(rd1.L, L_4_48)
    assert_close_entrywise(rd1.L_rho, L_RHO_4_51)


def test_P_4_50_and_certificates(rd1):
    assert_close_entrywise(rd1.P, P_4_50)
    assert rd1.spr_L.certified and rd1.spr.certified
    # "The same P as in (4.50) guarantees the SPR properties of {A + B L* T*^T - L_rho C, ...}"
    assert rd1.spr_uncertain is not None and rd1.spr_uncertain.certified
    # the thesis' printed P itself certifies the nominal design (to its printed precision)
    Ly = (rd1.plant.A - rd1.L @ rd1.plant.C).T @ P_4_50
    assert np.max(np.linalg.eigvalsh(Ly + Ly.T)) < 0


def test_margins_section_4_3_1(rd1):
    mg = rd1.margins
    lo, hi = mg.gm_db
    assert abs(lo - (-44)) < 1.0 and abs(hi - 42) < 1.0
    assert abs(mg.pm_deg - 59) < 1.0
    assert mg.classical.pm_deg == pytest.approx(100.8, abs=0.05)
    assert mg.classical.gm_db == (-np.inf, np.inf)


def test_obltr_4_52_4_53(obltr):
    assert_close_entrywise(obltr.L_v, L_V_4_52)
    assert_close_entrywise(obltr.W1, W1_4_53)
    # the printed (+0.286) entry would put an eigenvalue of A - L_v C in the right half plane
    P = thesis_plant_4_43()
    Lp = np.array(L_V_4_52)
    Lp[2, 0] = +0.286
    assert np.max(np.linalg.eigvals(P.A - Lp @ P.C).real) > 0
    assert np.max(np.linalg.eigvals(P.A - obltr.L_v @ P.C).real) < 0
    assert obltr.spr.certified


def test_uncertain_plant_baseline_unstable_adaptive_ideal_stable(rd1):
    """(4.44): baseline SPR/LTR loses stability; the ideal adaptive snapshot
    (Lambda = 1/Lambda*, Theta = Theta*) has the separation eigenvalues
    eig(A - BK) U eig(A + B Lambda* Theta*^T - L_rho C)."""
    P = thesis_plant_4_44()
    base = observer_controller(P.A, P.B, P.C, rd1.K, rd1.L_rho)
    assert not snapshot(P.uncertain_A(), P.uncertain_B(), P.C, base, margins=False).stable
    assert snapshot(P.A, P.B, P.C, base, margins=False).stable
    ideal = frozen_adaptive_controller(P.A, P.B, P.C, rd1.K, rd1.L_rho,
                                       np.linalg.inv(P.lambda_star()), P.theta_star())
    snap = snapshot(P.uncertain_A(), P.uncertain_B(), P.C, ideal, margins=False)
    assert snap.stable
    expect = np.concatenate([np.linalg.eigvals(P.A - P.B @ rd1.K),
                             np.linalg.eigvals(P.uncertain_A() - rd1.L_rho @ P.C)])
    np.testing.assert_allclose(np.sort_complex(snap.eigs), np.sort_complex(expect), atol=1e-8)


def test_spr_phase_fig_4_2(rd1):
    P = thesis_plant_4_43()
    chk = spr_frequency_check(P.A - rd1.L_rho @ P.C, P.B, rd1.S1 @ P.C)
    assert chk.passes and chk.max_abs_phase_deg < 90


def test_printed_eps_violates_bound_but_certifies(rd1):
    """eps = 10 is below (4.22) (~17.9 at Q_I = 80 I) yet P certifies (NOTES.md)."""
    assert rd1.params["eps"] == 10
    assert rd1.bounds["eps_bar"] > 10
    assert any("does not satisfy the bound (4.22)" in n for n in rd1.notes)
    assert rd1.spr_L.certified


def test_lambda_min_P_below_one(rd1):
    """(C.29) claims P > I; with the design's P, lambda_min(P) ~ 0.0406."""
    assert rd1.bounds["lambda_min_P"] < 1
    assert check_spr(rd1.plant.A, rd1.L, rd1.plant.C, rd1.Bbar, rd1.S, rd1.P).p_min_eig < 0.05


def test_min_trace_P0_4_55(obltr):
    """(4.54): the minimum-trace P0* reproduces (4.55) and sits on the boundary."""
    P = thesis_plant_4_43()
    P0, lmax, _ = min_trace_P0(P.A, obltr.L_v, P.C, obltr.Bbar1, obltr.W)
    assert_close_entrywise(P0, P0_4_55)
    assert abs(lmax) < 1e-4 * np.linalg.norm(P0, 2)
    np.testing.assert_allclose(P0 @ obltr.Bbar1, P.C.T @ obltr.W.T, atol=1e-9)
