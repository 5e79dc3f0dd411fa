"""Squaring-up (Lemma 4.2, Appendix C Case I and Case II)."""

import numpy as np
import pytest
from vfa.controller.design.squaring_up import square_up
from vfa.controller.design.system_invariants import transmission_zeros
from vfa.controller.errors import AssumptionError, DesignError
from vfa.controller.plants.thesis_plants import thesis_plant_4_43


def test_case2_zeros_match_ab08nd_and_construction():
    P = thesis_plant_4_43()
    sq = square_up(P.A, P.B, P.C)
    np.testing.assert_allclose(np.sort_complex(sq.zeros), np.sort_complex(sq.zeros_construction),
                               atol=1e-9)
    assert np.linalg.matrix_rank(P.C @ sq.Bbar) == P.p
    # B_s1 has relative degree one: C B_s1 != 0
    assert np.linalg.norm(P.C @ sq.B_s1) > 0.5


def test_case2_forced_lqr_still_stable_and_moves_zeros():
    P = thesis_plant_4_43()
    sq = square_up(P.A, P.B, P.C, lqr=True)
    assert sq.lqr_used
    assert np.all(sq.zeros.real < 0)
    # "any nonzero LQR weighting puts small entries into the alpha, eta, etadot rows"
    assert np.abs(sq.B_s1[[0, 2, 3], 0]).max() > 1e-3


def _plant_with_unstable_A22_star():
    """p = 2, m = 1, n = 3 plant whose squared-up zero without (C.20) is unstable."""
    A = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [1.0, 2.0, 1.5]])
    B = np.array([[1.0], [0.0], [0.0]])
    C = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    return A, B, C


def test_case2_auto_rule_applies_lqr_when_needed():
    A, B, C = _plant_with_unstable_A22_star()
    sq0 = square_up(A, B, C, lqr=True)
    assert sq0.lqr_used
    assert np.max(sq0.A22_star_eigs.real) > 0  # A~22* not Hurwitz
    sq = square_up(A, B, C)  # auto
    assert sq.lqr_used and np.all(sq.zeros.real < 0)
    with pytest.raises(DesignError, match="unstable transmission zero"):
        square_up(A, B, C, lqr=False)


def test_case1_feedthrough_squaring():
    P = thesis_plant_4_43()
    sq = square_up(P.A, P.B, P.C, case="I")
    Dbar = np.hstack([np.zeros((P.p, P.m)), sq.D_s1])
    assert np.linalg.matrix_rank(sq.D_s1) == P.p - P.m
    z = transmission_zeros(P.A, sq.Bbar, P.C, Dbar)
    assert len(z) == P.n - P.m and np.all(z.real < 0)


def test_preexisting_unstable_zero_cannot_be_moved():
    # p = 2, m = 1 plant that already has an unstable transmission zero at +1:
    # the state x3 (eigenvalue +1) is invisible in both outputs and not driven by u
    # in a way that the outputs can see -> undetectable -> Assumption 4.2.
    A = np.array([[-1.0, 0, 0, 0], [0, -2.0, 0, 0], [0, 0, 1.0, 0], [1.0, 0, 0, -3.0]])
    B = np.array([[1.0], [1.0], [1.0], [0.0]])
    C = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
    with pytest.raises(AssumptionError, match=r"Assumption 4\.2 violated"):
        square_up(A, B, C, lqr=True)


def test_square_plant_rejected():
    with pytest.raises(DesignError, match="p > m"):
        square_up(-np.eye(2), np.eye(2)[:, :1], np.eye(2)[:1])
