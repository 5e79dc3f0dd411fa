"""Assumption checks: bad plants are refused with the assumption named."""

import numpy as np
import pytest
from vfa.controller.design.assumptions import (
    check_no_zero_at_origin,
    check_rd1_assumptions,
    check_uniform_relative_degree,
)
from vfa.controller.design.designs import DESIGNS
from vfa.controller.design.system_invariants import input_relative_degree, transmission_zeros
from vfa.controller.errors import AssumptionError
from vfa.controller.plants.plant import Plant, augment_integral_error
from vfa.controller.plants.thesis_plants import thesis_plant_4_43


def _sorted(z):
    z = np.asarray(z, dtype=complex)
    return z[np.lexsort((np.round(z.imag, 6), np.round(z.real, 6)))]


def _companion(poles):
    c = np.poly(poles)
    n = len(poles)
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1] = -c[:0:-1]
    return A


def test_transmission_zeros_known_siso():
    # G(s) = (s + 3)(s - 2) / ((s+1)(s+4)(s+5)) in controllable canonical form
    A = _companion([-1, -4, -5])
    B = np.array([[0.0], [0.0], [1.0]])
    num = np.poly([-3, 2])  # s^2 + s - 6
    C = np.array([num[::-1]])
    z = transmission_zeros(A, B, C)
    np.testing.assert_allclose(np.sort(z.real), [-3, 2], atol=1e-9)


def test_transmission_zeros_similarity_invariant():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 6))
    B = rng.normal(size=(6, 2))
    C = rng.normal(size=(2, 6))
    T = rng.normal(size=(6, 6)) + 3 * np.eye(6)
    Ti = np.linalg.inv(T)
    z1 = transmission_zeros(A, B, C)
    z2 = transmission_zeros(T @ A @ Ti, T @ B, C @ Ti)
    assert len(z1) == 4  # n - m r for uniform relative degree one (Corollary 3.1)
    np.testing.assert_allclose(_sorted(z1), _sorted(z2), atol=1e-7)


def test_lemma_3_1_zero_dynamics_match_ab08nd():
    rng = np.random.default_rng(5)
    n, m = 5, 2
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(m, n))
    # (3.10)-(3.11) with r = 1
    import scipy.linalg as sla

    Mf = sla.null_space(C)
    Nf = np.linalg.solve(Mf.T @ Mf, Mf.T @ (np.eye(n) - B @ np.linalg.solve(C @ B, C)))
    Z = Nf @ A @ Mf
    np.testing.assert_allclose(_sorted(np.linalg.eigvals(Z)), _sorted(transmission_zeros(A, B, C)),
                               atol=1e-8)


def test_thesis_plant_passes_step_4_1():
    rep = check_rd1_assumptions(thesis_plant_4_43())
    assert rep.ok
    assert {c.assumption for c in rep.checks} >= {"4.1", "4.2", "4.4"}


def test_rank_deficient_CB_refused():
    P = thesis_plant_4_43()
    # two inputs with the same direction -> rank(CB) = 1 < 2
    B = np.hstack([P.B, 2 * P.B + np.array([[1.0], [0], [0], [0], [0]])])
    C = P.C
    bad = Plant(A=P.A, B=B, C=C)
    assert np.linalg.matrix_rank(C @ B) == 1
    for name in ("rd1", "obltr"):
        with pytest.raises(AssumptionError,
                           match=r"Assumption 4\.4 violated: rank\(CB\) = 1 < m = 2"):
            DESIGNS[name](bad)


def test_unstable_transmission_zero_refused():
    # square SISO plant with a zero at +2: p = m = 1
    A = _companion([-1, -4, -5])
    B = np.array([[0.0], [0.0], [1.0]])
    C = np.array([[-2.0, 1.0, 0.0]])  # s - 2
    with pytest.raises(AssumptionError, match=r"Assumption 4\.2 violated.*unstable transmission"):
        DESIGNS["rd1"](Plant(A=A, B=B, C=C))


def test_wrong_relative_degree_refused():
    # relative degree two in every output (double integrator chains): CB = 0
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1.0
    A[1, 2] = 0.3
    B = np.array([[0.0], [1.0], [0.0], [0.5]])
    C = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    assert input_relative_degree(A, B, C) == (2,)
    with pytest.raises(AssumptionError, match=r"Assumption 4\.4 violated: rank\(CB\) = 0 < m = 1"):
        DESIGNS["rd1"](Plant(A=A, B=B, C=C))
    with pytest.raises(AssumptionError, match=r"not uniform 1"):
        check_uniform_relative_degree(A, B, C, 1, assumption="4.4")
    assert check_uniform_relative_degree(A, B, C, 2, assumption="5.4").holds


def test_uncontrollable_refused():
    A = np.diag([-1.0, -2.0, 1.0])
    B = np.array([[1.0], [1.0], [0.0]])  # the unstable mode at +1 is not reachable
    C = np.array([[1.0, 0, 1.0], [0, 1.0, 1.0]])
    with pytest.raises(AssumptionError, match=r"Assumption 4\.1/4\.3 violated.*not controllable"):
        check_rd1_assumptions(Plant(A=A, B=B, C=C))


def test_unobservable_refused():
    A = np.diag([-1.0, -2.0, 1.0])
    B = np.array([[1.0], [1.0], [1.0]])
    C = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    with pytest.raises(AssumptionError, match=r"Assumption 4\.1 violated.*not observable"):
        check_rd1_assumptions(Plant(A=A, B=B, C=C))


def test_zero_at_origin_4_3():
    # Ap = -1, Bp = 1, Cpz = s / (s + 1) realised with D: z = -x + u -> zero at s = 0
    with pytest.raises(AssumptionError, match=r"Assumption 4\.3 violated"):
        check_no_zero_at_origin([[-1.0]], [[1.0]], [[-1.0]], [[1.0]])
    # and then the augmented plant is not controllable (the integral state)
    P = augment_integral_error(np.diag([-1.0, -2.0]), [[1.0], [1.0]], [[1.0, 0.0]],
                               [[-1.0, 0.0]], [[1.0]])
    with pytest.raises(AssumptionError, match=r"Assumption 4\.1/4\.3 violated"):
        check_rd1_assumptions(P)


def test_error_is_value_error():
    err = AssumptionError("4.4", "rank(CB) = 1 < m = 2")
    assert isinstance(err, ValueError) and err.assumption == "4.4"
