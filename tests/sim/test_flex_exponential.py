"""The flex closed loop's exponential step: phi-functions, exactness on stiff linear modes,
and the modal form of a plant."""

import math

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sla
from vfa.sim.flex.exponential import ETDGroups, check_h, etd_step, matrix_phis, scalar_phis
from vfa.sim.flex.modal import modal_form


def test_scalar_phis_match_their_definitions_on_both_branches():
    z = np.array([-1e4 + 3e3j, -2.0 + 1.0j, 0.3 - 0.2j, 1e-9 + 0j])
    p0, p1, p2, p3 = scalar_phis(z)
    big = np.abs(z) >= 0.5
    e = np.exp(z)
    assert np.allclose(p1[big], ((e - 1) / z)[big], rtol=1e-13)
    assert np.allclose(p3[big], ((e - 1 - z - z**2 / 2) / z**3)[big], rtol=1e-12)
    assert p1[-1] == pytest.approx(1.0) and p2[-1] == pytest.approx(0.5)
    assert p3[-1] == pytest.approx(1.0 / 6.0)
    assert np.allclose(p2[2], sum(z[2]**i / math.factorial(i + 2) for i in range(30)), rtol=1e-14)


def test_matrix_phis_equal_the_scalar_ones_on_a_diagonal_matrix():
    lam = np.array([-50.0, -0.3, -4000.0])
    M = matrix_phis(np.diag(lam), 0.01)
    s = scalar_phis(0.01 * lam)
    assert np.allclose(np.diag(M["E"]), s[0], rtol=1e-12)
    assert np.allclose(np.diag(M["F2"]), 0.01 * (s[2] - 2 * s[3]), rtol=1e-9)


def _stiff_system():
    A = np.array([[-3000.0, 2000.0, 0.0], [-2000.0, -3000.0, 0.0], [0.0, 0.0, -1e5]])
    T = np.array([[1.0, 0.2, 0.1], [0.0, 1.0, 0.3], [0.2, 0.0, 1.0]])
    return T @ A @ np.linalg.inv(T)


def test_step_is_exact_for_a_stiff_linear_plant_far_beyond_the_rk4_limit():
    """x' = A x + b (constant input): ETDRK4 is exact (N is constant), at h |lambda| = 1e3."""
    A = _stiff_system()
    mf = modal_form(A, ignorable=())
    assert mf.residual < 1e-14 and sorted(b.kind for b in mf.blocks) == ["pair", "real"]
    h = 0.01
    g = ETDGroups.build(mf, 0, np.zeros(0, dtype=int), np.zeros((0, 0)), h)
    bm = mf.Vinv @ np.array([1.0, -2.0, 0.5])
    X, r, n, p = ca.SX.sym("X", 3), ca.SX.sym("r", 1), ca.SX.sym("n", 1), ca.SX.sym("p", 1)
    rhs_N = ca.Function("N", [X, r, n, p], [ca.DM(bm) + 0 * X])
    step = etd_step(rhs_N, 3, g)
    x0 = np.array([1.0, 0.0, 2.0])
    xn = np.array(step(x0, 0, 0, 0, 0, 0, h)[0]).ravel()
    Lam = mf.Lam
    want = sla.expm(Lam * h) @ x0 + np.linalg.solve(Lam, (sla.expm(Lam * h) - np.eye(3)) @ bm)
    assert np.abs(xn - want).max() <= 1e-12 * max(1.0, np.abs(want).max())
    k1 = np.array(step(x0, 0, 0, 0, 0, 0, h)[1]).ravel()
    assert np.allclose(k1, Lam @ x0 + bm, rtol=1e-12)


def test_dense_group_is_exact_and_the_step_size_is_checked():
    A = _stiff_system()
    h = 0.02
    g = ETDGroups.build(modal_form(np.zeros((0, 0)), ()), 0, np.arange(3), A, h)
    X, r, n, p = ca.SX.sym("X", 3), ca.SX.sym("r", 1), ca.SX.sym("n", 1), ca.SX.sym("p", 1)
    rhs_N = ca.Function("N", [X, r, n, p], [0 * X])  # the dense group's rest: none
    xn = np.array(etd_step(rhs_N, 3, g)([1.0, 1.0, 1.0], 0, 0, 0, 0, 0, h)[0]).ravel()
    assert np.abs(xn - sla.expm(A * h) @ np.ones(3)).max() <= 1e-12
    check_h(g, h)
    with pytest.raises(ValueError, match="coefficients are for dt = 0.02 s"):
        check_h(g, 0.01)
