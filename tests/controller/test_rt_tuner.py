"""High-order tuner (6.80)-(6.83) and the zero-adding filters (5.11), (6.61), (6.66)."""

from __future__ import annotations

import numpy as np
import pytest
from vfa.controller.runtime.filters import FirstOrderFilter, SecondOrderFilter
from vfa.controller.runtime.tuner import HighOrderTuner

COEFFS = [(1.0, 2.0, 1.0), (0.5, 1.5, 1.0), (0.04, 0.4, 1.0)]


def rk4(f, x, t, dt):
    k1 = f(t, x)
    k2 = f(t + dt / 2, x + dt / 2 * k1)
    k3 = f(t + dt / 2, x + dt / 2 * k2)
    k4 = f(t + dt, x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("coeffs", COEFFS)
@pytest.mark.parametrize("mu", [0.0, 0.8])
def test_tuner_derivatives_are_exact(coeffs, mu):
    """omega_dot, omega_ddot of HighOrderTuner.derivatives equal finite differences of the
    integrated tuner output, with a time-varying gain g = 1 + mu |xi(t)|^2 and target."""
    tun = HighOrderTuner(*coeffs, mu=mu)
    xi = lambda t: np.array([np.sin(1.3 * t), 0.5 * np.cos(0.7 * t)])  # noqa: E731
    xi_d = lambda t: np.array([1.3 * np.cos(1.3 * t), -0.35 * np.sin(0.7 * t)])  # noqa: E731
    tgt = lambda t: np.array([np.sin(t) + 0.3 * t, np.cos(2 * t)])  # noqa: E731

    def f(t, X):
        dX1, dX2 = tun.rhs(X[:2], X[2:], tgt(t), tun.gain(xi(t)))
        return np.concatenate([dX1, dX2])

    dt = 1e-3
    X = np.zeros(4)
    traj = [X]
    for k in range(3000):
        X = rk4(f, X, k * dt, dt)
        traj.append(X)
    traj = np.array(traj)
    for k in (800, 1500, 2900):
        t = k * dt
        w, wd, wdd = tun.derivatives(traj[k, :2], traj[k, 2:], tgt(t), tun.gain(xi(t)),
                                     tun.gain_rate(xi(t), xi_d(t)))
        fd1 = (traj[k + 1, :2] - traj[k - 1, :2]) / (2 * dt)
        fd2 = (traj[k + 1, :2] - 2 * traj[k, :2] + traj[k - 1, :2]) / dt**2
        np.testing.assert_allclose(w, traj[k, :2])
        np.testing.assert_allclose(wd, fd1, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(wdd, fd2, rtol=1e-3, atol=1e-4)
        if mu > 0:  # (6.82) as printed (C_H^1 X) is not the derivative when g != 1
            assert np.abs(traj[k, 2:] - fd1).max() > 1e-3


@pytest.mark.parametrize("coeffs", COEFFS)
def test_tuner_transfer_function_and_error_coordinate(coeffs):
    """c_h (sI - A_h)^-1 b_h = pi(0)/pi(s) (6.81); C_H A_H^-1 B_H = -1 (E.58); rest: X1 = target."""
    a2, a1, a0 = coeffs
    tun = HighOrderTuner(*coeffs)
    for s in (0.0, 0.7j, 2.0 + 1.0j):
        G = np.array([1.0, 0.0]) @ np.linalg.solve(s * np.eye(2) - tun.A_h, tun.b_h)
        assert abs(G - a0 / (a2 * s**2 + a1 * s + a0)) < 1e-12
    assert abs(np.array([1.0, 0.0]) @ np.linalg.solve(tun.A_h, tun.b_h) + 1.0) < 1e-12
    X1, X2 = tun.steady_state(np.array([2.5]))
    assert all(np.all(v == 0) for v in tun.rhs(X1, X2, np.array([2.5]), g=3.0))
    Z1, Z2 = tun.error_coordinate(X1 + 0.1, X2, np.array([2.5]))
    assert np.allclose(Z1, 0.1) and np.all(Z2 == 0)


@pytest.mark.parametrize("coeffs", COEFFS)
def test_second_order_filter_outputs_and_derivatives(coeffs):
    """out1 = pi^1/pi, out2 = pi^0/pi (transfer functions) and their derivative helpers equal
    finite differences along a simulated response to w(t) = sin(1.1 t) + 0.2 t."""
    a2, a1, a0 = coeffs
    flt = SecondOrderFilter(*coeffs)
    Af = np.array([[0.0, 1.0], [-a0 / a2, -a1 / a2]])
    Bf = np.array([0.0, 1.0 / a2])
    for s in (0.3j, 1.0 + 2.0j):
        H = np.linalg.solve(s * np.eye(2) - Af, Bf)
        pi = a2 * s**2 + a1 * s + a0
        assert abs(np.array([a1, a2]) @ H - (a2 * s + a1) / pi) < 1e-12
        assert abs(np.array([a2, 0.0]) @ H - a2 / pi) < 1e-12
    w = lambda t: np.array([np.sin(1.1 * t) + 0.2 * t])  # noqa: E731
    wd = lambda t: np.array([1.1 * np.cos(1.1 * t) + 0.2])  # noqa: E731
    dt = 1e-3
    X = np.zeros((2, 1))
    traj = [X]
    for k in range(2000):
        X = rk4(lambda t, Y: flt.rhs(Y, w(t)), X, k * dt, dt)
        traj.append(X)
    k = 1500
    t = k * dt
    o1 = np.array([flt.out1(Y) for Y in traj])
    o2 = np.array([flt.out2(Y) for Y in traj])
    fd = lambda a: (a[k + 1] - a[k - 1]) / (2 * dt)  # noqa: E731
    fdd = lambda a: (a[k + 1] - 2 * a[k] + a[k - 1]) / dt**2  # noqa: E731
    np.testing.assert_allclose(flt.out1_d1(traj[k], w(t)), fd(o1), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(flt.out1_d2(traj[k], wd(t)), fdd(o1), rtol=1e-3, atol=1e-5)
    np.testing.assert_allclose(flt.out2_d1(traj[k]), fd(o2), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(flt.out2_d2(traj[k], w(t)), fdd(o2), rtol=1e-3, atol=1e-5)
    v = (np.array([2.0]), np.array([3.0]), np.array([5.0]))
    assert flt.apply(v)[0] == pytest.approx(a2 * 5 + a1 * 3 + a0 * 2)


def test_filter_coefficients_validated():
    with pytest.raises(ValueError):
        SecondOrderFilter(1.0, -2.0, 1.0)
    with pytest.raises(ValueError):
        FirstOrderFilter(0.0, 1.0)
    with pytest.raises(ValueError):
        HighOrderTuner(1.0, 2.0, 1.0, mu=-1.0)
