"""High-order tuner (6.80)-(6.83) and the zero-adding filters (5.11), (6.61), (6.66): the
product's symbolic building blocks (``vfa.controller.runtime.tuner`` / ``.filters`` /
``.rd3.product_pi``, evaluated through CasADi Functions), checked against finite differences
of simulated responses, transfer functions and the NumPy oracles."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from oracles import filters as oracle_filters
from oracles import tuner as oracle_tuner
from oracles.adapter import rel_diff
from vfa.controller.runtime import make_controller
from vfa.controller.runtime.filters import FirstOrderFilter, SecondOrderFilter
from vfa.controller.runtime.rd3 import product_pi
from vfa.controller.runtime.tuner import HighOrderTuner
from vfa.model.fastcall import FastFunction

COEFFS = [(1.0, 2.0, 1.0), (0.5, 1.5, 1.0), (0.04, 0.4, 1.0)]


def rk4(f, x, t, dt):
    k1 = f(t, x)
    k2 = f(t + dt / 2, x + dt / 2 * k1)
    k3 = f(t + dt / 2, x + dt / 2 * k2)
    k4 = f(t + dt, x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _fast(fun):
    """Numeric caller of ``fun`` (copies of the dense outputs, flattened)."""
    ff = FastFunction(fun)
    return lambda *args: tuple(o.copy() for o in ff(*(np.ravel(a) for a in args)))


class Tuner:
    """Numeric view of the product's HighOrderTuner (deviation coordinates ``D1 = X1 -
    omega'``, ``X2``) on parameters of ``k`` entries driven by a regressor of ``q``
    entries."""

    def __init__(self, coeffs, mu, k=2, q=2):
        self.sym = tun = HighOrderTuner(*coeffs, mu=mu)
        D1, X2, tgt, rate = (ca.SX.sym(n, k) for n in ("D1", "X2", "tgt", "rate"))
        g, gd, xi, xid = ca.SX.sym("g"), ca.SX.sym("gd"), ca.SX.sym("xi", q), ca.SX.sym("xid", q)
        self.rhs = _fast(ca.Function("rhs", [D1, X2, rate, g], list(tun.rhs(D1, X2, rate, g))))
        self.derivatives = _fast(ca.Function("der", [D1, X2, tgt, g, gd],
                                             list(tun.derivatives(D1, X2, tgt, g, gd))))
        self.gain = _fast(ca.Function("g", [xi, xid], [tun.gain(xi), tun.gain_rate(xi, xid)]))
        # the realisation: Jacobian of the rhs in (D1, X2) at g = 1 is A_h of (6.81)
        d1, x2 = ca.SX.sym("d1"), ca.SX.sym("x2")
        r = ca.vertcat(*tun.rhs(d1, x2, 0.0, 1.0))
        self.A_h = np.array(ca.Function("J", [], [ca.jacobian(r, ca.vertcat(d1, x2))])()["o0"])


def _held_g(t, H=0.05):
    """A piecewise-constant time scale (held over intervals of ``H``), 1 ... 40."""
    return 1.0 + 39.0 * np.sin(1.7 * np.floor(t / H) * H) ** 2


@pytest.mark.parametrize("coeffs", COEFFS)
@pytest.mark.parametrize("mu", [0.0, 0.8])
def test_tuner_derivatives_are_exact(coeffs, mu):
    """omega = omega' + D1, omega_dot = g X2, omega_ddot = g^2 (A_h D)_2 are the derivatives
    of the tuner output integrated with a held time scale (constant within intervals, as in
    the closed loop) and a time-varying target omega'(t); (6.80) in the X coordinates gives
    the same output."""
    tun = Tuner(coeffs, mu)
    tgt = lambda t: np.array([np.sin(t) + 0.3 * t, np.cos(2 * t)])  # noqa: E731
    tgt_d = lambda t: np.array([np.cos(t) + 0.3, -2 * np.sin(2 * t)])  # noqa: E731
    H, dt = 0.05, 1e-4
    n_sub = int(round(H / dt))

    def f(t, D, g):
        return np.concatenate(tun.rhs(D[:2], D[2:], tgt_d(t), g))

    def fX(t, X, g):   # (6.80) as printed, X = D + [omega'; 0]
        return g * np.concatenate([X[2:], tun.A_h[1, 0] * (X[:2] - tgt(t)) + tun.A_h[1, 1] * X[2:]])

    D, X = np.zeros(4), np.concatenate([tgt(0.0), np.zeros(2)])
    for j in range(20):                                   # 20 held intervals: g changes
        g = _held_g(j * H, H)
        traj = [D]
        for i in range(n_sub):
            t = j * H + i * dt
            D = rk4(lambda tt, v, _g=g: f(tt, v, _g), D, t, dt)
            X = rk4(lambda tt, v, _g=g: fX(tt, v, _g), X, t, dt)
            traj.append(D)
        traj = np.array(traj)
        k = n_sub // 2
        t = j * H + k * dt
        om = traj[:, :2] + np.array([tgt(j * H + i * dt) for i in range(n_sub + 1)])
        w, wd, wdd = tun.derivatives(traj[k, :2], traj[k, 2:], tgt(t), g, 0.0)  # g held
        np.testing.assert_allclose(w, om[k], rtol=1e-14)
        np.testing.assert_allclose(wd, (om[k + 1] - om[k - 1]) / (2 * dt), rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(wdd, (om[k + 1] - 2 * om[k] + om[k - 1]) / dt**2,
                                   rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(X[:2], D[:2] + tgt((j + 1) * H), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("coeffs", COEFFS)
def test_tuner_transfer_function_and_error_coordinate(coeffs):
    """The product's realisation: A_h of (6.81) (Jacobian in the deviation coordinates),
    b_h = -A_h [1; 0] so that X = D + [omega'; 0] is (6.80) with c_h (sI - A_h)^-1 b_h =
    pi(0)/pi(s); at rest (D = 0) for any g and constant omega'; dD/dt = g A_h D - [omega'_dot;
    0] (the error coordinate Z = D of (E.56))."""
    a2, a1, a0 = coeffs
    tun = Tuner(coeffs, 0.0, k=1, q=1)
    np.testing.assert_allclose(tun.A_h, [[0.0, 1.0], [-a0 / a2, -a1 / a2]], rtol=1e-15)
    np.testing.assert_allclose(tun.A_h, tun.sym.A_h, rtol=0)
    b_h = -tun.A_h @ [1.0, 0.0]
    np.testing.assert_allclose(b_h, [0.0, a0 / a2], rtol=1e-15)
    for s in (0.0, 0.7j, 2.0 + 1.0j):
        G = np.array([1.0, 0.0]) @ np.linalg.solve(s * np.eye(2) - tun.A_h, b_h)
        assert abs(G - a0 / (a2 * s**2 + a1 * s + a0)) < 1e-12
    for g in (1.0, 2.0, 1e9):
        assert all(np.all(v == 0) for v in tun.rhs([0.0], [0.0], [0.0], g))
        D1, X2, rate = np.array([0.1]), np.array([0.3]), np.array([0.25])
        dD = np.concatenate(tun.rhs(D1, X2, rate, g))
        np.testing.assert_allclose(dD, g * tun.A_h @ [0.1, 0.3] - [0.25, 0.0], rtol=1e-14)
    with pytest.raises(ValueError, match="mu >= 0"):
        HighOrderTuner(1.0, 2.0, 1.0, mu=-1.0)


@pytest.mark.parametrize("coeffs", COEFFS)
@pytest.mark.parametrize("mu", [0.0, 0.8])
def test_tuner_equals_oracle(coeffs, mu):
    """Product tuner == NumPy oracle tuner (rhs, derivatives, gain) at random points."""
    tun = Tuner(coeffs, mu, k=3, q=4)
    ora = oracle_tuner.HighOrderTuner(*coeffs, mu=mu)
    rng = np.random.default_rng(11)
    for _ in range(10):
        D1, X2, tgt, rate = (rng.normal(size=3) for _ in range(4))
        xi, xid = rng.normal(size=4), rng.normal(size=4)
        g, gd = ora.gain(xi), ora.gain_rate(xi, xid)
        pg, pgd = (float(v[0]) for v in tun.gain(xi, xid))
        assert pg == pytest.approx(g, rel=1e-15)
        assert pgd == pytest.approx(gd, rel=1e-14, abs=1e-300)
        for a, b in zip(tun.rhs(D1, X2, rate, g), ora.rhs(D1, X2, rate, g), strict=True):
            assert rel_diff(a, b) <= 1e-14
        for a, b in zip(tun.derivatives(D1, X2, tgt, g, gd), ora.derivatives(D1, X2, tgt, g, gd),
                        strict=True):
            assert rel_diff(a, b) <= 1e-14


class Filter2:
    """Numeric view of the product's SecondOrderFilter on one signal (``X = [chi; chi_dot]``)."""

    def __init__(self, coeffs):
        self.sym = flt = SecondOrderFilter(*coeffs)
        X, w, wd = ca.SX.sym("X", 2, 1), ca.SX.sym("w"), ca.SX.sym("wd")
        outs = {"rhs": flt.rhs(X, w), "out1": flt.out1(X), "out1_d1": flt.out1_d1(X, w),
                "out1_d2": flt.out1_d2(X, wd), "out2": flt.out2(X), "out2_d1": flt.out2_d1(X),
                "out2_d2": flt.out2_d2(X, w), "chi_ddot": flt.chi_ddot(X, w)}
        self._keys = list(outs)
        self._f = _fast(ca.Function("flt", [X, w, wd], list(outs.values())))
        J = ca.Function("J", [], [ca.jacobian(outs["rhs"], X), ca.jacobian(outs["rhs"], w),
                                  ca.jacobian(outs["out1"], X), ca.jacobian(outs["out2"], X)])()
        self.Af, self.Bf, self.c1, self.c2 = (np.array(J[f"o{i}"]) for i in range(4))
        self.Bf = self.Bf.ravel()

    def __call__(self, X, w=0.0, wd=0.0):
        r = self._f(X, w, wd)
        return {k: float(v[0]) if v.size == 1 else v for k, v in zip(self._keys, r, strict=True)}


@pytest.mark.parametrize("coeffs", COEFFS)
def test_second_order_filter_outputs_and_derivatives(coeffs):
    """out1 = pi^1/pi, out2 = pi^0/pi (transfer functions of the product's realisation) and
    its derivative helpers equal finite differences along a simulated response to
    w(t) = sin(1.1 t) + 0.2 t; the product filter equals the NumPy oracle filter."""
    a2, a1, a0 = coeffs
    flt = Filter2(coeffs)
    np.testing.assert_allclose(flt.Af, [[0.0, 1.0], [-a0 / a2, -a1 / a2]], rtol=1e-15)
    np.testing.assert_allclose(flt.Bf, [0.0, 1.0 / a2], rtol=1e-15)
    for s in (0.3j, 1.0 + 2.0j):
        H = np.linalg.solve(s * np.eye(2) - flt.Af, flt.Bf)
        pi = a2 * s**2 + a1 * s + a0
        assert abs(flt.c1 @ H - (a2 * s + a1) / pi) < 1e-12
        assert abs(flt.c2 @ H - a2 / pi) < 1e-12
    w = lambda t: np.sin(1.1 * t) + 0.2 * t  # noqa: E731
    wd = lambda t: 1.1 * np.cos(1.1 * t) + 0.2  # noqa: E731
    dt = 1e-3
    X = np.zeros(2)
    traj = [X]
    for k in range(2000):
        X = rk4(lambda t, Y: flt(Y, w(t))["rhs"], X, k * dt, dt)
        traj.append(X)
    k = 1500
    t = k * dt
    o1 = np.array([flt(Y)["out1"] for Y in traj])
    o2 = np.array([flt(Y)["out2"] for Y in traj])
    fd = lambda a: (a[k + 1] - a[k - 1]) / (2 * dt)  # noqa: E731
    fdd = lambda a: (a[k + 1] - 2 * a[k] + a[k - 1]) / dt**2  # noqa: E731
    r = flt(traj[k], w(t), wd(t))
    np.testing.assert_allclose(r["out1_d1"], fd(o1), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(r["out1_d2"], fdd(o1), rtol=1e-3, atol=1e-5)
    np.testing.assert_allclose(r["out2_d1"], fd(o2), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(r["out2_d2"], fdd(o2), rtol=1e-3, atol=1e-5)
    # the oracle's filter: same numbers
    ora = oracle_filters.SecondOrderFilter(*coeffs)
    Xo = traj[k].reshape(2, 1)
    wo, wdo = np.array([w(t)]), np.array([wd(t)])
    for key, val in (("rhs", ora.rhs(Xo, wo)), ("out1", ora.out1(Xo)),
                     ("out1_d1", ora.out1_d1(Xo, wo)), ("out1_d2", ora.out1_d2(Xo, wdo)),
                     ("out2", ora.out2(Xo)), ("out2_d1", ora.out2_d1(Xo)),
                     ("out2_d2", ora.out2_d2(Xo, wo)), ("chi_ddot", ora.chi_ddot(Xo, wo))):
        assert rel_diff(np.ravel(r[key]), np.ravel(val)) <= 1e-14, key


@pytest.mark.parametrize("coeffs", COEFFS)
def test_product_rule_pi_of_parameter_times_signal(coeffs):
    """rd3.product_pi(P, P', P'', w, w', w'') = pi(s)[P^T w] = a2 (P^T w)'' + a1 (P^T w)'
    + a0 P^T w, checked against finite differences of P(t)^T w(t) (matrix P, vector w); with
    P = I it is the oracle's SecondOrderFilter.apply (pi(s) of a signal)."""
    a2, a1, a0 = coeffs
    Ps = [ca.SX.sym(n, 3, 2) for n in ("P", "dP", "ddP")]
    ws = [ca.SX.sym(n, 3) for n in ("w", "dw", "ddw")]
    f = ca.Function("pp", [*Ps, *ws], [product_pi(coeffs, *Ps, *ws)])
    B = np.array([[1.0, -0.5], [0.3, 2.0], [-1.2, 0.4]])
    om = np.array([0.7, 1.3, -0.4])

    def P(t, k=0):   # P(t) = B sin(t + 1) + B.^2 t, with its k-th derivative
        s = [np.sin(t + 1.0), np.cos(t + 1.0), -np.sin(t + 1.0)][k]
        return B * s + (B**2 * t if k == 0 else (B**2 if k == 1 else 0.0 * B))

    def w(t, k=0):   # w(t) = sin(om t) + t^2 / 2, with its k-th derivative
        return [np.sin(om * t) + 0.5 * t**2, om * np.cos(om * t) + t,
                -om**2 * np.sin(om * t) + 1.0][k]

    def pw(t):
        return P(t).T @ w(t)

    t, h = 0.8, 1e-4
    fd1 = (pw(t + h) - pw(t - h)) / (2 * h)
    fd2 = (pw(t + h) - 2 * pw(t) + pw(t - h)) / h**2
    want = a2 * fd2 + a1 * fd1 + a0 * pw(t)
    got = np.array(f(P(t), P(t, 1), P(t, 2), w(t), w(t, 1), w(t, 2))).ravel()
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)
    v = (np.array([2.0]), np.array([3.0]), np.array([5.0]))
    g1 = ca.Function("g1", [ca.SX.sym("x", 1)], [product_pi(coeffs, ca.DM.eye(1), ca.DM(0.0),
                                                            ca.DM(0.0), *(ca.DM(x) for x in v))])
    ora = oracle_filters.SecondOrderFilter(*coeffs)
    assert float(g1(0.0)) == pytest.approx(a2 * 5 + a1 * 3 + a0 * 2, rel=1e-15)
    assert float(g1(0.0)) == pytest.approx(float(ora.apply(v)[0]), rel=1e-15)


def test_first_order_filter():
    """(a1 s + a0) chi = w: the product's rhs, transfer function 1/(a1 s + a0)."""
    chi, w = ca.SX.sym("chi"), ca.SX.sym("w")
    f = FirstOrderFilter(0.2, 1.0)
    r = ca.Function("r", [chi, w], [f.rhs(chi, w)])
    assert float(r(1.0, 0.0)) == pytest.approx(-5.0, rel=1e-15)
    a = float(ca.Function("a", [], [ca.jacobian(f.rhs(chi, w), chi)])()["o0"])
    b = float(ca.Function("b", [], [ca.jacobian(f.rhs(chi, w), w)])()["o0"])
    for s in (0.0, 1.5j):
        assert abs(b / (s - a) - 1.0 / (0.2 * s + 1.0)) < 1e-14
    assert float(r(0.3, 0.7)) == pytest.approx(
        float(oracle_filters.FirstOrderFilter(0.2, 1.0).rhs(np.array([0.3]),
                                                             np.array([0.7]))[0]), rel=1e-15)


def test_oracle_filter_coefficients_validated():
    """The oracle's filters refuse non-positive coefficients (the product tuner refuses mu < 0,
    test_tuner_transfer_function_and_error_coordinate)."""
    with pytest.raises(ValueError):
        oracle_filters.SecondOrderFilter(1.0, -2.0, 1.0)
    with pytest.raises(ValueError):
        oracle_filters.FirstOrderFilter(0.0, 1.0)
    with pytest.raises(ValueError):
        oracle_tuner.HighOrderTuner(1.0, 2.0, 1.0, mu=-1.0)


@pytest.mark.parametrize("kind, coeffs", [("rd2", (0.0, 1.0)), ("rd2", (1.0, -1.0)),
                                          ("rd3", (1.0, -2.0, 1.0))])
def test_law_refuses_non_hurwitz_filter_coefficients(kind, coeffs):
    """The gain schedule refuses a design point whose pi(s) is not Hurwitz (5.11)/(6.49)."""
    from vfa.controller.design.rd_general import design_rd
    from vfa.controller.plants.vfa_plant import corrected_5_31, corrected_6_89
    from vfa.controller.runtime.gains import law_matrices_from_record

    plant = corrected_5_31() if kind == "rd2" else corrected_6_89()
    M = law_matrices_from_record(design_rd(plant, 2 if kind == "rd2" else 3))
    with pytest.raises(ValueError, match="is not Hurwitz"):
        make_controller(kind, replace(M, coeffs=coeffs))
