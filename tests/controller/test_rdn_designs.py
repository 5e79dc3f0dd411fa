"""rd2 / rd3 on the corrected (5.31) / (6.89): certificates, epsilon rule, thesis numbers."""

import numpy as np
import pytest
from vfa.controller.design.certificates import check_spr
from vfa.controller.design.rd2 import design_rd2
from vfa.controller.design.rd3 import design_rd3
from vfa.controller.design.rd_certificate import certificate_exists, kyp_pieces, min_certifiable_eps
from vfa.controller.design.rd_operators import input_paths
from vfa.controller.design.spr_blocks import lyapunov_PI
from vfa.controller.plants.vfa_plant import corrected_5_31, corrected_6_89

# --- thesis numbers (expectations only) -------------------------------------------------
L_5_32 = np.array([
    [-34.23, 64.10, 49.35], [-11.54, 55.96, 2.23], [-5.46, 31.86, -2.82],
    [60.32, -11.47, -33.51], [-49.09, 286.3, -25.20], [-0.118, 20.27, -2.26],
    [30.12, -716, 21.78], [45.32, 138.9, -72.34], [-4.88, 28.50, -2.51],
    [-50.70, -45.95, 218]])
S2_5_32 = np.array([[-0.817, 0, -0.585], [0.585, 0, -0.811]])
L_6_90 = np.array([
    [-44.83, -123.56, 64.29], [1.416, 3.290, 8.712], [-0.339, -0.194, -0.007],
    [529.9, 985.3, -21.85], [14.99, 8.600, 0.329], [-93.98, -8.302, -2.089],
    [-10.93, -105.4, -4.762], [5.970, 51.85, -4.127], [15.32, 147.5, 6.667],
    [-10.82, -74.00, 5.72], [-3.151, -1.806, -0.069], [-20.56, 62.48, 260.0]])
S3_6_90 = np.array([[-0.045, -0.888, -0.457], [0.084, 0.453, -0.887]])


@pytest.fixture(scope="module")
def rd2():
    return design_rd2(corrected_5_31())


@pytest.fixture(scope="module")
def rd3():
    return design_rd3(corrected_6_89())


def _independent_kyp(d):
    """Re-check the certificate with plain numpy (not D1's function)."""
    A, C = d.plant.A, d.plant.C
    Acl = A - d.L @ C
    lyap = np.linalg.eigvalsh(Acl.T @ d.P + d.P @ Acl).max()
    pmin = np.linalg.eigvalsh(d.P).min()
    kyp = np.linalg.norm(d.P @ d.Bbar1 - C.T @ d.S.T) / np.linalg.norm(C.T @ d.S.T)
    return lyap, pmin, kyp


@pytest.mark.parametrize("name", ["rd2", "rd3"])
def test_default_design_is_certified(name, rd2, rd3):
    d = {"rd2": rd2, "rd3": rd3}[name]
    assert d.spr.certified, d.spr.reason
    lyap, pmin, kyp = _independent_kyp(d)
    assert lyap < 0 and pmin > 0 and kyp < 1e-8
    # the bound is unusable, so the smallest certifiable eps was searched
    assert d.eps_rule == "certificate-search"
    assert d.eps == pytest.approx(d.eps_margin * d.eps_min_certified)   # e_min > 1 here
    # L is of the form Bbar^1 X (5.15): columns in range(Bbar^1)
    X, *_ = np.linalg.lstsq(d.Bbar1, d.L, rcond=None)
    assert np.allclose(d.Bbar1 @ X, d.L, atol=1e-8 * np.abs(d.L).max())
    # S_m C B_r^1 symmetric positive definite (necessary for the KYP equality)
    G = d.S_m @ d.plant.C @ d.B_paths[0]
    assert np.allclose(G, G.T) and np.linalg.eigvalsh(G).min() > 0


def test_bound_5_16_is_astronomical(rd2):
    # spec / thesis reproduction notes: (5.16) evaluates to ~1.7e26 on (5.31)
    eb = rd2.extras["eps_bound_detail"]
    assert 1e25 < eb["eps_bar"] < 1e28
    assert rd2.eps_bound == eb["eps_bar"]


def test_bound_6_56_is_unusable(rd3):
    assert rd3.extras["eps_bound_detail"]["eps_bar"] > 1e6


def test_eps_search_is_the_exact_threshold(rd2, rd3):
    for d in (rd2, rd3):
        pc = kyp_pieces(d.plant.A, d.Bbar1, d.plant.C)
        e = d.eps_min_certified
        assert certificate_exists(pc, 1.001 * e)[0]
        assert not certificate_exists(pc, 0.999 * e)[0]
        # every fixed closed-form P (4.34) needs at least this eps
        for q in (0.01, 0.1, 1.0, 10.0):
            W = lyapunov_PI(d.plant.A, pc.M, pc.N, q)
            assert min_certifiable_eps(pc, W) >= 0.999 * e


def test_thesis_epsilons_certify_with_a_general_P_not_with_closed_form():
    P3 = corrected_6_89()
    d = design_rd3(P3, eps=10.0)               # (6.90) uses eps = 10
    assert d.spr.certified
    d_cf = design_rd3(P3, eps=10.0, QI=1.0)     # closed form (4.34), Q_I = I
    assert not d_cf.spr.certified
    assert design_rd2(corrected_5_31(), eps=100.0).spr.certified   # (5.32): eps = 100


def test_perturbed_L_fails_the_certificate(rd3):
    d = rd3
    A, C = d.plant.A, d.plant.C
    bad = d.L - (d.eps - 0.5 * d.eps_min_certified) * d.Bbar1 @ d.S   # eps -> eps_min / 2
    cert = check_spr(A, bad, C, d.Bbar1, d.S, d.P)
    assert not cert.certified
    pc = kyp_pieces(A, d.Bbar1, C)
    assert not certificate_exists(pc, 0.5 * d.eps_min_certified)[0]


def test_printed_S_fail_the_necessary_condition():
    for P, S_printed, a in ((corrected_5_31(), S2_5_32, [0.2, 1.0]),
                            (corrected_6_89(), S3_6_90, [1.0, 2.0, 1.0])):
        B1 = input_paths(P.A, P.B, a)[0]
        G = S_printed @ P.C @ B1
        spd = np.allclose(G, G.T, atol=1e-2 * np.abs(G).max()) and \
            np.linalg.eigvalsh(0.5 * (G + G.T)).min() > 0
        assert not spd


def test_printed_L_are_not_of_the_form_Bbar_X():
    # any Bbar^1 contains B_r^1; the printed L's columns do not span B_r^1
    for P, L_printed, a in ((corrected_5_31(), L_5_32, [0.2, 1.0]),
                            (corrected_6_89(), L_6_90, [1.0, 2.0, 1.0])):
        B1 = input_paths(P.A, P.B, a)[0]
        Q, _ = np.linalg.qr(L_printed)
        resid = np.linalg.norm(B1 - Q @ (Q.T @ B1)) / np.linalg.norm(B1)
        assert resid > 0.1


def test_rd2_rd3_extras_for_the_runtime(rd2, rd3):
    n2, n3 = rd2.plant.n, rd3.plant.n
    assert rd2.extras["dims"]["xi_bar"] == 2 + 2 * n2
    assert np.allclose(rd2.extras["B22"], 0.2 * rd2.plant.B)
    assert rd3.extras["dims"]["xi_bar"] == 2 + 3 * n3
    t = rd3.extras["tuner"]
    A_H, B_H, C_H = (np.array(t[k]) for k in ("A_H", "B_H", "C_H"))
    assert np.allclose(C_H @ np.linalg.solve(A_H, B_H), -np.eye(2))    # (E.58)
    assert rd3.extras["mu_xi"] > 0 and rd3.extras["mu_nu"] > 0
    # (6.84): mu_xi / mu_nu = (m + 3n) / (3m) * Lambda_max
    assert rd3.extras["mu_xi"] / rd3.extras["mu_nu"] == pytest.approx(
        (2 + 3 * n3) / 6 / rd3.extras["Lambda_max"])


def test_record_round_trip(rd3):
    from vfa.controller.design.rd_record import RdDesign

    d2 = RdDesign.from_dict(rd3.to_dict())
    assert np.allclose(d2.L, rd3.L) and np.allclose(d2.P, rd3.P)
    assert d2.spr.certified and d2.eps == rd3.eps and d2.r == 3
    assert d2.extras["mu_xi"] == rd3.extras["mu_xi"]


def test_optional_baseline_margins_and_ltr_direction():
    P = corrected_6_89()
    d = design_rd3(P, margins=True)
    lo, hi = d.extras["margins"]["gm_db"]
    assert lo < 0 < hi and d.extras["margins"]["pm_deg"] > 0
    # (6.91): smaller a with large eps moves the baseline towards the LQR loop
    d2 = design_rd3(P, a=0.2, eps=100.0, margins=True)
    assert d2.spr.certified
    assert d2.extras["margins"]["pm_deg"] > d.extras["margins"]["pm_deg"]
