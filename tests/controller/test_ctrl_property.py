"""Property tests: random plants of uniform relative degree one.

Plants are drawn at random and kept only when the assumptions of Step 4.1 hold
(controllable, observable, rank(CB) = m, no unstable transmission zeros - generic
for p > m; square plants p = m are included in the design test, kept when minimum
phase); then the default rd1 design must verify its certificate, and a perturbed
observer gain that breaks the Lyapunov inequality must be detected.
"""

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st
from vfa.controller.analysis import spr_frequency_check
from vfa.controller.assumptions import check_rd1_assumptions
from vfa.controller.certificates import check_spr
from vfa.controller.designs import design_rd1
from vfa.controller.errors import AssumptionError
from vfa.controller.plant import Plant
from vfa.controller.squaring_up import square_up


@st.composite
def rd1_plants(draw, square_ok=False):
    m = draw(st.integers(1, 2))
    p = draw(st.integers(m if square_ok else m + 1, m + 2))
    n = draw(st.integers(p + 1, p + 3))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(p, n))
    assume(np.linalg.svd(C @ B, compute_uv=False)[-1] > 0.2)
    plant = Plant(A=A, B=B, C=C)
    try:
        check_rd1_assumptions(plant)
    except AssumptionError:
        assume(False)
    return plant


@given(rd1_plants())
def test_squared_up_zeros_stable(plant):
    sq = square_up(plant.A, plant.B, plant.C)
    assert sq.Bbar.shape == (plant.n, plant.p)
    assert np.all(sq.zeros.real < 0)
    assert len(sq.zeros) == plant.n - plant.p  # square, uniform relative degree one
    assert np.linalg.matrix_rank(plant.C @ sq.Bbar) == plant.p


@given(rd1_plants(square_ok=True))
def test_default_design_certifies_and_perturbation_detected(plant):
    d = design_rd1(plant, margins=False)
    A, C = plant.A, plant.C
    assert d.spr.certified, d.spr.reason
    assert d.spr_L.certified, d.spr_L.reason
    # independent check of what was certified: KYP equality and Lyapunov inequality
    np.testing.assert_allclose(d.P @ d.Bbar, C.T @ d.S.T, atol=1e-8 * np.abs(C.T @ d.S.T).max())
    Ly = (A - d.L @ C).T @ d.P + d.P @ (A - d.L @ C)
    assert np.max(np.linalg.eigvalsh(0.5 * (Ly + Ly.T))) < 0
    assert np.all(np.linalg.eigvalsh(d.P) > 0)
    # KYP lemma: certified => G(jw) + G(jw)^H > 0 (necessary SPR condition in frequency)
    assert spr_frequency_check(A - d.L @ C, plant.B, d.S1 @ C).passes
    # perturb L along -Bbar S: (A - L'C)^T P + P(A - L'C) = Ly + 2k Cbar^T Cbar, which is
    # indefinite once k exceeds ||Ly|| s_max(Cbar)^2 / (2 s_min(Cbar)^4)
    sv = np.linalg.svd(d.Cbar, compute_uv=False)
    k = 2.0 * np.linalg.norm(Ly, 2) * sv[0] ** 2 / (2 * sv[-1] ** 4) + 1.0
    Lbad = d.L - k * d.Bbar @ d.S
    bad = check_spr(A, Lbad, C, d.Bbar, d.S, d.P)
    assert not bad.certified and bad.lyap_max_eig > 0
    assert "not negative definite" in bad.reason
    # breaking the KYP equality (wrong mixing) is detected too
    wrong = check_spr(A, d.L, C, d.Bbar, -d.S, d.P)
    assert not wrong.certified and wrong.kyp_residual > 1
