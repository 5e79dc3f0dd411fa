"""RK4 (``vfa.model.integrate``): the symbolic step is the classical RK4 (fourth-order
convergence, the pre-refactor NumPy step's arithmetic, stage-time convention) and the
stability limit used to pick dt."""

from __future__ import annotations

import casadi as ca
import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from oracles.loop import RK4
from vfa.model.fastcall import FastFunction
from vfa.model.integrate import rk4, rk4_stability_limit

A_OSC = np.array([[0.0, 1.0], [-4.0, -0.4]])


def _step_function(f, n: int) -> ca.Function:
    """``(x, r0, rh, r1, h) -> (x_next, k1)`` of ``x' = f(x, r)``."""
    x = ca.SX.sym("x", n)
    r0, rh, r1 = (ca.SX.sym(f"r{j}") for j in "0h1")
    h = ca.SX.sym("h")
    xn, k1 = rk4(f, x, h, (r0, rh, r1), with_k1=True)
    return ca.Function("step", [x, r0, rh, r1, h], [xn, k1])


def _solve(h: float, T: float = 2.0) -> np.ndarray:
    """Forced oscillator ``x' = A x + [0, sin t]`` with the forcing at the stage times."""
    step = FastFunction(_step_function(
        lambda x, r: ca.mtimes(ca.DM(A_OSC), x) + ca.vertcat(0.0, r), 2))
    s = np.array([1.0, 0.0])
    n = int(round(T / h))
    for k in range(n):
        t = k * h
        s = step(s, np.sin(t), np.sin(t + 0.5 * h), np.sin(t + h), h)[0].copy()
    return s


def test_fourth_order_convergence():
    ref = _solve(1e-4)
    e1 = np.abs(_solve(0.04) - ref).max()
    e2 = np.abs(_solve(0.02) - ref).max()
    assert 12.0 < e1 / e2 < 20.0  # 2^4 = 16


def test_symbolic_step_is_the_numpy_rk4_bit_for_bit():
    """Elementwise dynamics (no matrix products whose summation order could differ): the
    symbolic step reproduces the pre-refactor NumPy RK4 (tests/oracles) exactly, with the
    time-varying argument at ``t``, ``t + h/2`` (stages 2 and 3) and ``t + h``."""
    def f_sym(x, r, c):
        return -x * x * x * c + r

    step = FastFunction(_step_function(lambda x, r: f_sym(x, r, 0.7), 3))
    rk = RK4(3)

    def F(t, x, out):
        out[:] = -x * x * x * 0.7 + np.cos(3.0 * t)

    s_np = np.array([0.3, -1.2, 2.0])
    s_cs = s_np.copy()
    h = 0.013
    for k in range(200):
        t = k * h
        xn, k1 = step(s_cs, np.cos(3.0 * t), np.cos(3.0 * (t + 0.5 * h)),
                      np.cos(3.0 * (t + h)), h)
        F(t, s_np, rk.k1)
        assert np.array_equal(k1, rk.k1)
        rk.step(F, t, s_np, h, k1_done=True)
        s_cs = xn.copy()
        assert np.array_equal(s_cs, s_np), k
    assert np.all(np.abs(s_np) < 3.0)  # bounded: the comparison is on finite numbers


def test_held_arguments_are_not_staged():
    """A non-tuple stage argument is held over the step (the noise of the closed loop)."""
    x, h, w = ca.SX.sym("x"), ca.SX.sym("h"), ca.SX.sym("w")
    xn = rk4(lambda s, ww: ww * ca.DM.ones(1, 1), x, h, w)
    f = ca.Function("f", [x, w, h], [xn])
    assert float(f(1.0, 2.0, 0.5)) == 2.0  # exact: x + h w


@given(st.floats(min_value=0.01, max_value=1e3))
def test_stability_limit_real_axis(lam):
    dt = rk4_stability_limit(np.array([-lam]))
    assert abs(dt * lam - 2.785293563) < 1e-6
    z = -lam * dt * 1.01
    assert abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) > 1.0


def test_stability_limit_takes_the_worst_eigenvalue():
    ev = np.array([-1.0, -10.0 + 5j, -10.0 - 5j])
    assert rk4_stability_limit(ev) < rk4_stability_limit(np.array([-1.0]))


def test_stability_limit_skips_unstable_and_zero_modes():
    assert rk4_stability_limit(np.array([0.0, 0.5, -1.0])) == rk4_stability_limit(
        np.array([-1.0]))
    assert rk4_stability_limit(np.array([0.5])) == float("inf")
