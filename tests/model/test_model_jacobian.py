"""Exact CasADi Jacobians against central finite differences (1e-6 relative)."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from vfa.model import build_model, linearize, trim

MODELS = {v: build_model(v) for v in ("thesis", "corrected")}
TRIMS = {v: trim(m, eta0=math.radians(10.0)) for v, m in MODELS.items()}
# characteristic scale of every variable (finite-difference steps are 1e-5 of these)
X_SCALE = np.array([30.0, 0.1, 1000.0, 0.1, 0.1, 0.1, 0.1])
U_SCALE = np.array([100.0, 0.1, 0.1, 0.1, 0.1])
D_SCALE = np.array([1.0, 1.0])


def _fd(fun, args, k, scale):
    """Central differences of fun(*args) w.r.t. argument k."""
    base = [np.asarray(a, dtype=float) for a in args]
    out = []
    for j in range(base[k].size):
        h = 1e-5 * scale[j]
        plus = [a.copy() for a in base]
        minus = [a.copy() for a in base]
        plus[k][j] += h
        minus[k][j] -= h
        out.append((np.asarray(fun(*plus)).ravel() - np.asarray(fun(*minus)).ravel()) / (2 * h))
    return np.array(out).T


def _check(J, F, col_scale):
    """Every entry to 1e-6 relative; entries that are tiny compared with their row (where
    finite differences only resolve ~eps |f| / h) must instead agree to 1e-8 of the row's
    largest entry of the scaled Jacobian J diag(col_scale)."""
    err = np.abs(J - F)
    scaled_row_max = np.abs(J * col_scale).max(axis=1, keepdims=True)
    ok = (err <= 1e-6 * np.abs(J)) | (err * col_scale <= 1e-8 * scaled_row_max)
    assert ok.all(), (np.argwhere(~ok), J[~ok], F[~ok])


def _check_all(m, x, u, d):
    A, B, Bd = (np.array(v) for v in m.jac(x, u, d))
    _check(A, _fd(m.f, (x, u, d), 0, X_SCALE), X_SCALE)
    _check(B, _fd(m.f, (x, u, d), 1, U_SCALE), U_SCALE)
    _check(Bd, _fd(m.f, (x, u, d), 2, D_SCALE), D_SCALE)
    C, D = (np.array(v) for v in m.accel_jac(x, u, d))
    _check(C, _fd(m.accel, (x, u, d), 0, X_SCALE), X_SCALE)
    _check(D, _fd(m.accel, (x, u, d), 1, U_SCALE), U_SCALE)


def test_jacobians_at_trim_match_finite_differences():
    for v, m in MODELS.items():
        tp = TRIMS[v]
        _check_all(m, tp.x0, tp.u0, np.zeros(2))
        lin = linearize(m, tp)  # what the rest of the project uses, against differences
        _check(np.asarray(lin.A), _fd(m.f, (tp.x0, tp.u0, np.zeros(2)), 0, X_SCALE), X_SCALE)


@given(
    variant=st.sampled_from(sorted(MODELS)),
    dx=st.lists(st.floats(-1.0, 1.0), min_size=7, max_size=7),
    du=st.lists(st.floats(-1.0, 1.0), min_size=5, max_size=5),
    d=st.lists(st.floats(-2.0, 2.0), min_size=2, max_size=2),
)
def test_jacobians_off_trim_match_finite_differences(variant, dx, du, d):
    m, tp = MODELS[variant], TRIMS[variant]
    x = tp.x0 + np.array(dx) * np.array([3.0, 0.05, 500.0, 0.05, 0.2, 0.05, 0.05])
    u = tp.u0 + np.array(du) * np.array([20.0, 0.05, 0.05, 0.05, 0.05])
    _check_all(m, x, u, np.array(d))
