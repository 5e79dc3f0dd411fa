"""The exponential step of the simulator (issue 13): phi-functions of ``theta A``
(``vfa.model.phi_functions``) against SciPy, and ETDRK4 (``vfa.model.integrate.etdrk4``)
against exact solutions and classical RK4."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st
from vfa.model.integrate import LinearGroup, etdrk4, rk4
from vfa.model.phi_functions import MatrixPhi, phi

#: companion matrices of pi(s): (s + 1)^2 (the thesis' tuner), (s + 5)^2, (s + 1)(s + 2),
#: (s + 1)^3 (a chapter-7 tuner of order 3)
MATS = {"(s+1)^2": [[0.0, 1.0], [-1.0, -2.0]], "(s+5)^2": [[0.0, 1.0], [-25.0, -10.0]],
        "(s+1)(s+2)": [[0.0, 1.0], [-2.0, -3.0]],
        "(s+1)^3": [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, -3.0, -3.0]]}


def ref_phis(M: np.ndarray, kmax: int) -> list[np.ndarray]:
    """phi_0..phi_kmax of M from SciPy: expm of the augmented matrix (small ||M||), the
    inverse recursion phi_{k+1} = M^-1 (phi_k - I/k!) (large ||M||)."""
    k = M.shape[0]
    if np.abs(M).max() <= 2.0:
        n = k * (kmax + 1)
        W = np.zeros((n, n))
        W[:k, :k] = M
        for j in range(kmax):
            W[j * k:(j + 1) * k, (j + 1) * k:(j + 2) * k] = np.eye(k)
        E = sla.expm(W)
        return [E[:k, :k]] + [E[:k, j * k:(j + 1) * k] for j in range(1, kmax + 1)]
    out = [sla.expm(M)]
    for j in range(kmax):
        out.append(np.linalg.solve(M, out[-1] - np.eye(k) / math.factorial(j)))
    return out


@pytest.mark.parametrize("name", list(MATS))
@pytest.mark.parametrize("theta", [1e-7, 1e-3, 0.3, 0.99, 1.01, 3.0, 40.0, 1e3, 1e7, 1e12])
def test_matrix_phi_functions_equal_scipy(name, theta):
    """phi_0..phi_3 (theta A) to 1e-13 relative, from tiny to huge theta (the tuner's g h
    reaches 1e10 on the VFA); phi_0 = e^(theta A) also to 1e-15 absolute (it multiplies the
    state; SciPy's expm itself is only ~1e-11 relative on the tiny e^(-200) entries)."""
    A = np.array(MATS[name])
    op = MatrixPhi(A)
    assert op.kind == ("distinct" if name == "(s+1)(s+2)" else "repeated")
    th = ca.SX.sym("th")
    f = ca.Function("f", [th], [op.matrix({k: 1.0}, th) for k in range(4)])
    got = [np.array(v) for v in f(theta)]
    for k, (a, b) in enumerate(zip(got, ref_phis(theta * A, 3), strict=True)):
        scale = max(np.abs(b).max(), 1e-300)
        atol = 1e-15 if k == 0 else 1e-300
        assert np.abs(a - b).max() <= 1e-13 * scale + atol, (k, np.abs(a - b).max() / scale)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(k=st.integers(0, 4), j=st.integers(0, 3), z=st.floats(-1e6, 0.0))
def test_scalar_phi_derivatives(k, j, z):
    """phi_k^(j)(z) equals the j-th derivative of the exact phi_k, from its series / closed
    form: d^j/dz^j sum_i z^i/(i+k)! (mpmath-free: an expm of the (k + j + 1) Jordan block)."""
    # phi_k^(j)(z) = j! * [phi_k(J)]_{0, j} for the Jordan block J = z I + N of size j + 1
    n = j + 1
    J = z * np.eye(n) + np.eye(n, k=1)
    want = math.factorial(j) * ref_phis(J, k)[k][0, j]
    got = float(phi(k, z, j))
    assert abs(got - want) <= 1e-12 * max(abs(want), 1e-300) + 1e-300


def test_matrix_phi_refuses_unsupported_structures():
    """Complex and partly repeated eigenvalues are refused with the reason."""
    with pytest.raises(ValueError, match="complex"):
        MatrixPhi([[0.0, 1.0], [-4.0, -1.0]])
    with pytest.raises(ValueError, match="partly repeated"):
        MatrixPhi(np.diag([-1.0, -1.0, -2.0]) + np.diag([1.0, 0.0], 1))


def _tuner_step(g: float, h: float, forcing):
    """One ETDRK4 step of D' = g A D + [f(t); 0] (2 entries per row) as a CasADi Function of
    (D, h) with the forcing given at the three stage times."""
    A = np.array(MATS["(s+1)^2"])
    D, hs = ca.SX.sym("D", 4), ca.SX.sym("h")
    idx = np.array([[0, 1], [2, 3]])          # rows (D1, D2) of two entries
    grp = LinearGroup(idx, A, g)

    def f(v, r):
        out = [g * (A[i, 0] * v[idx[0, e]] + A[i, 1] * v[idx[1, e]]) for i in (0, 1)
               for e in (0, 1)]
        return ca.vertcat(out[0] + r[0], out[1] + r[1], out[2], out[3])

    stages = tuple(ca.DM(forcing(t)) for t in (0.0, 0.5 * h, h))
    return ca.Function("s", [D, hs], [etdrk4(f, D, hs, [grp], stages)])


@pytest.mark.parametrize("g", [1.0, 37.0, 1e4, 1e9, 1e12])
def test_etdrk4_is_exact_for_the_tuner_with_g_frozen(g):
    """The tuner deviation D' = g A_h D - [omega'_dot; 0] with g frozen: one ETDRK4 step equals
    the exact solution, for a constant and for a linear-in-time omega'_dot (ETDRK4 is exact
    for forcing polynomials of degree <= 1 up to round-off), for g h from 5e-3 to 5e9."""
    A, h = np.array(MATS["(s+1)^2"]), 5e-3
    D0 = np.array([0.3, -0.2, 0.1, 0.05])
    for a, b in ((-0.7, 0.0), (-0.7, 3.0)):        # omega'_dot(t) = -(a + b t) per entry
        step = _tuner_step(g, h, lambda t, a=a, b=b: [a + b * t, 2 * a - b * t])
        got = np.array(step(D0, h)).ravel()
        # exact: augmented system [D; 1; t] with the forcing as a linear function of t
        for e, (c0, c1) in enumerate(((a, b), (2 * a, -b))):
            M = np.zeros((4, 4))
            M[:2, :2] = g * A
            M[0, 2], M[0, 3] = c0, c1
            M[3, 2] = 1.0
            want = (sla.expm(M * h) @ np.array([D0[e], D0[2 + e], 1.0, 0.0]))[:2]
            scale = max(np.abs(want).max(), abs(c0) / g)
            np.testing.assert_allclose(got[[e, 2 + e]], want, rtol=0, atol=1e-12 * scale)


def test_etdrk4_is_rk4_outside_the_groups_and_agrees_where_rk4_is_stable():
    """On entries outside the groups ETDRK4 is classical RK4 bit for bit; on a coupled
    nonlinear system with a moderate linear part both methods agree to their truncation
    error, which falls by >= 12x when h halves (fourth order in the smooth regime)."""
    A = np.array(MATS["(s+1)(s+2)"])
    x, h = ca.SX.sym("x", 3), ca.SX.sym("h")

    def f(v):        # v[0], v[1]: linear part 3 A plus coupling; v[2]: nonlinear, not in a group
        return ca.vertcat(3.0 * (A[0, 0] * v[0] + A[0, 1] * v[1]) + ca.sin(v[2]),
                          3.0 * (A[1, 0] * v[0] + A[1, 1] * v[1]) + 0.1 * v[2] ** 2,
                          -0.5 * v[2] + 0.2 * v[0])

    grp = LinearGroup(np.array([[0], [1]]), A, 3.0)
    e_fun = ca.Function("e", [x, h], [etdrk4(f, x, h, [grp])])
    r_fun = ca.Function("r", [x, h], [rk4(f, x, h)])
    nogrp = ca.Function("n", [x, h], [etdrk4(f, x, h, [])])
    x0 = np.array([0.4, -0.3, 1.2])
    assert np.array_equal(np.array(nogrp(x0, 0.01)), np.array(r_fun(x0, 0.01)))

    def run(fun, dt, T=2.0):
        v = x0.copy()
        for _ in range(int(round(T / dt))):
            v = np.array(fun(v, dt)).ravel()
        return v

    diffs = [np.abs(run(e_fun, dt) - run(r_fun, dt)).max() for dt in (0.04, 0.02, 0.01)]
    assert diffs[0] < 1e-4
    assert diffs[0] / diffs[1] > 12.0 and diffs[1] / diffs[2] > 12.0, diffs
