"""The design Riccati solver (controller/design/riccati.py): scipy's QZ below the size threshold,
Laub's Hamiltonian Schur + one Kleinman step above it, the same stabilising solution."""

import numpy as np
import pytest
import scipy.linalg as sla
from vfa.controller.bench import vfa_like_plant
from vfa.controller.design.riccati import SCHUR_MIN_N, _residual, care


def test_small_plants_are_solved_by_scipy_bit_for_bit():
    P = vfa_like_plant(20)
    Q, R = np.eye(P.n), np.eye(P.m)
    assert P.n < SCHUR_MIN_N
    assert np.array_equal(care(P.A, P.B, Q, R), sla.solve_continuous_are(P.A, P.B, Q, R))


@pytest.mark.parametrize("indefinite", [False, True])
def test_large_plants_get_the_stabilising_solution(indefinite):
    """LQR (R > 0) and a bounded-real equation (R = -gamma^2 I, the certificate search's form):
    residual at rounding, the closed loop Hurwitz, the same X as QZ to 1e-8."""
    P = vfa_like_plant(SCHUR_MIN_N + 10)
    A, B = P.A - 0.5 * np.eye(P.n), P.B   # stable, H-inf norm below 100 (gamma^2 = 1e4)
    Q = np.eye(P.n)
    R = -1e4 * np.eye(P.m) if indefinite else np.eye(P.m)
    X = care(A, B, Q, R)
    X0 = sla.solve_continuous_are(A, B, Q, R)
    G = B @ np.linalg.solve(R, B.T)
    assert _residual(A, G, Q, X)[1] < 1e-12
    assert np.all(np.linalg.eigvals(A - G @ X).real < 0)
    assert np.abs(X - X0).max() <= 1e-8 * np.abs(X0).max()


def test_no_stabilising_solution_is_refused():
    """Eigenvalues of the Hamiltonian on the imaginary axis (an undamped mode that Q does
    not see and B does not reach): LinAlgError."""
    n = SCHUR_MIN_N
    A = -np.eye(n)
    A[:2, :2] = [[0.0, 1.0], [-1.0, 0.0]]
    B = np.zeros((n, 1))
    B[2:] = 1.0
    Q = np.eye(n)
    Q[:2, :2] = 0.0
    with pytest.raises((np.linalg.LinAlgError, ValueError)):
        care(A, B, Q, np.eye(1))
