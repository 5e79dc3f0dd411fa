"""RK4: fourth-order convergence and the stability limit used to pick dt."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from vfa.sim.integrate import RK4, rk4_stability_limit


def _solve(h: float, T: float = 2.0) -> float:
    s = np.array([1.0, 0.0])
    A = np.array([[0.0, 1.0], [-4.0, -0.4]])
    rk = RK4(2)

    def F(t, x, out):
        out[:] = A @ x + np.array([0.0, np.sin(t)])

    n = int(round(T / h))
    for k in range(n):
        rk.step(F, k * h, s, h)
    return s


def test_fourth_order_convergence():
    ref = _solve(1e-4)
    e1 = np.abs(_solve(0.04) - ref).max()
    e2 = np.abs(_solve(0.02) - ref).max()
    assert 12.0 < e1 / e2 < 20.0  # 2^4 = 16


@given(st.floats(min_value=0.01, max_value=1e3))
def test_stability_limit_real_axis(lam):
    dt = rk4_stability_limit(np.array([-lam]))
    assert abs(dt * lam - 2.785293563) < 1e-6
    z = -lam * dt * 1.01
    assert abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) > 1.0


def test_stability_limit_takes_the_worst_eigenvalue():
    ev = np.array([-1.0, -10.0 + 5j, -10.0 - 5j])
    assert rk4_stability_limit(ev) < rk4_stability_limit(np.array([-1.0]))
