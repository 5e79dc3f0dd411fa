"""Property tests: random plants of uniform relative degree one.

Plants are drawn at random and kept only when the assumptions of Step 4.1 hold
(controllable, observable, rank(CB) = m, no unstable transmission zeros - generic
for p > m; square plants p = m are included in the design test, kept when minimum
phase); then the default rd1 design must verify its certificate, and a perturbed
observer gain that breaks the Lyapunov inequality must be detected.
"""

import numpy as np
from hypothesis import assume, example, given
from hypothesis import strategies as st
from vfa.controller.analysis.closed_loop import spr_frequency_check
from vfa.controller.design.assumptions import check_rd1_assumptions
from vfa.controller.design.certificates import check_spr
from vfa.controller.design.designs import design_rd1
from vfa.controller.design.squaring_up import square_up
from vfa.controller.errors import AssumptionError
from vfa.controller.plants.plant import Plant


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


#: A plant hypothesis found (CI, session 2) on which the closed-form P (4.34) verifies for
#: no eps (lambda_max of its Lyapunov expression stays ~ -4e-6 while the expression's norm
#: grows with eps); the design now falls back to the bounded-real certificate.
_MARGINAL_4_34 = Plant(
    A=np.array([[0.00269, -0.47841, 0.86463, -0.29477, -1.01223, -1.24611],
                [0.23295, 0.79269, 0.39921, 0.03466, 0.67760, 1.41809],
                [-0.49040, -0.10947, -0.72582, -0.97023, 0.47425, 0.90569],
                [-1.66156, 0.93607, -0.29289, -1.19503, -0.07487, 1.00679],
                [-0.04737, -0.15357, 0.04636, -3.38652, 1.26839, -0.48343],
                [0.14282, 1.37334, 0.49315, 0.33749, -1.47339, 0.62992]]),
    B=np.array([[1.43080, 1.89103], [-0.05707, 0.83334], [0.28653, -1.18477],
                [0.95966, 0.76115], [0.01730, 0.23200], [-1.54383, 0.55931]]),
    C=np.array([[0.89115, -0.55941, 0.49344, -1.61409, -0.35755, -0.28106],
                [-1.32314, 1.48989, -1.14875, -1.30540, -0.94430, 0.53246],
                [0.87561, -1.19216, -1.01583, -0.22197, 0.16733, 2.28973]]))


def test_closed_form_failure_falls_back_to_the_bounded_real_certificate():
    d = design_rd1(_MARGINAL_4_34, margins=False)
    assert d.spr.certified and d.spr_L.certified
    assert d.params["eps_rule"].startswith("min_certified")
    assert "fell back to 'min_certified'" in d.notes[0]


@given(rd1_plants(square_ok=True))
@example(_MARGINAL_4_34)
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
