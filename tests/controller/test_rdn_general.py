"""Chapter 7 machinery: pi polynomials, B_r^i, F_r^i, filters, tuner, and rd2/rd3 as cases."""

import numpy as np
import pytest
from vfa.controller.design.filters import Filter, high_order_tuner, rd_filters
from vfa.controller.design.rd2 import design_rd2
from vfa.controller.design.rd3 import design_rd3
from vfa.controller.design.rd_general import design_rd
from vfa.controller.design.rd_operators import (
    f_operator,
    filter_coefficients,
    input_paths,
    pi_poly,
    pi_under,
)
from vfa.controller.plants.vfa_plant import corrected_5_31, corrected_6_89


def _tf(A, B, C, s):
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B)


def test_filter_coefficients_expand_as_s_plus_1_power():
    assert filter_coefficients(1.0, 4).tolist() == [1.0, 3.0, 3.0, 1.0]
    assert filter_coefficients(0.5, 3).tolist() == [0.25, 1.0, 1.0]
    assert filter_coefficients(None, 2).tolist() == [0.2, 1.0]          # (5.32)
    assert filter_coefficients(None, 3).tolist() == [1.0, 2.0, 1.0]     # (6.90)
    with pytest.raises(ValueError):
        filter_coefficients([1.0, -1.0, 1.0], 3)                         # not Hurwitz


def test_pi_polynomials_6_49_and_recursion_3_2():
    c = [1.0, 2.0, 1.0]
    assert pi_poly(c, 0).tolist() == [1.0]
    assert pi_poly(c, 1).tolist() == [1.0, 2.0]
    assert pi_poly(c, 2).tolist() == [1.0, 2.0, 1.0]
    c4 = [2.0, 3.0, 5.0, 7.0]
    r = 4
    for i in range(r - 1):
        # pi^i(s) s^(r-1-i) + pi_under^(r-2-i)(s) = pi^(r-1)(s)
        lhs = np.polyadd(np.polymul(pi_poly(c4, i), [1.0] + [0.0] * (r - 1 - i)),
                         pi_under(c4, r - 2 - i))
        assert np.allclose(lhs, c4)


def test_input_paths_match_5_12_and_6_60(rd_plants):
    P2, P3 = rd_plants
    A, B = P2.A, P2.B
    B1, B2 = input_paths(A, B, [0.2, 1.0])
    assert np.allclose(B1, 0.2 * A @ B + B) and np.allclose(B2, 0.2 * B)       # (5.12), (5.21)
    A, B = P3.A, P3.B
    B1, B2, B3 = input_paths(A, B, [1.0, 2.0, 1.0])
    assert np.allclose(B1, A @ A @ B + 2 * A @ B + B)                          # (6.60)
    assert np.allclose(B2, A @ B + 2 * B) and np.allclose(B3, B)
    # (B.1): B_r^i = A B_r^(i+1) + B_r a^(i-1)
    assert np.allclose(B1, A @ B2 + 1.0 * B) and np.allclose(B2, A @ B3 + 2.0 * B)


def test_lemma_3_3_and_proposition_3_1(rd_plants):
    """C (sI - A)^-1 B_r^i = pi^(r-i)(s) C (sI - A)^-1 B_r (so the zeros of pi are added)."""
    _, P = rd_plants
    c = [0.5, 1.3, 0.9]
    paths = input_paths(P.A, P.B, c)
    for s in (0.3 + 1.1j, -2.0 + 0.5j, 4.0j):
        G = _tf(P.A, P.B, P.C, s)
        for i, Bi in enumerate(paths, start=1):
            assert np.allclose(_tf(P.A, Bi, P.C, s), np.polyval(pi_poly(c, 3 - i), s) * G)


def test_f_operator_6_59(rd_plants):
    _, P = rd_plants
    A, B = P.A, P.B
    c = [1.0, 2.0, 1.0]
    G2 = f_operator(A, B, c, 2)                                 # F_3^2 = B_3^2 s + B_3 a_2^0
    assert np.allclose(G2[1], A @ B + 2 * B) and np.allclose(G2[0], B)
    G3 = f_operator(A, B, c, 3)                                 # F_3^3 = B_3 pi_2^2(s)
    assert np.allclose(G3[2], B) and np.allclose(G3[1], 2 * B) and np.allclose(G3[0], B)


def test_filter_realization_and_derivatives():
    f = Filter((2.0, 1.0), (1.0, 3.0, 2.0, 5.0))
    for s in (0.7j, 1.0 + 2.0j):
        G = (f.C @ np.linalg.solve(s * np.eye(3) - f.A, f.B))[0, 0] + f.D
        assert G == pytest.approx(np.polyval([2.0, 1.0], s) / np.polyval([1.0, 3.0, 2.0, 5.0], s))
        for j in (1, 2):
            cj, dj = f.C_der(j)
            Gj = (cj @ np.linalg.solve(s * np.eye(3) - f.A, f.B))[0, 0] + dj
            assert Gj == pytest.approx(s**j * G)
    with pytest.raises(ValueError):
        f.C_der(3)
    filt = rd_filters([1.0, 2.0, 1.0])
    assert filt["w[1]"].num == (1.0, 2.0) and filt["w[2]"].num == (1.0,)


@pytest.mark.parametrize("coeffs", [[1.0, 2.0, 1.0], [0.3, 1.1, 0.7], [1.0, 3.0, 3.0, 1.0]])
def test_high_order_tuner_6_81(coeffs):
    t = high_order_tuner(coeffs, 1)
    k = len(coeffs) - 1
    for s in (0.4j, 1.0 + 1.0j):
        g = (t["c_h"] @ np.linalg.solve(s * np.eye(k) - t["A_h"], t["b_h"]))[0, 0]
        assert g == pytest.approx(coeffs[-1] / np.polyval(coeffs, s))
        # the last derivative row + feedthrough is s^k times the output
        gk = (t[f"c_h{k}"] @ np.linalg.solve(s * np.eye(k) - t["A_h"], t["b_h"]))[0, 0] \
            + t[f"d_h{k}"][0, 0]
        assert gk == pytest.approx(s**k * g)


def test_rd2_rd3_are_cases_of_the_general_design(rd_plants):
    P2, P3 = rd_plants
    for P, r, f in ((P2, 2, design_rd2), (P3, 3, design_rd3)):
        g, d = design_rd(P, r), f(P)
        for k in ("L", "S", "Rinv", "P", "Bbar1", "K"):
            assert np.allclose(getattr(g, k), getattr(d, k)), k
        assert g.eps == d.eps


@pytest.fixture(scope="module")
def rd_plants():
    return corrected_5_31(), corrected_6_89()
