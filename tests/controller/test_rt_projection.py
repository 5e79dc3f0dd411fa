"""Properties of the projection operator (4.56) (Lavretsky & Wise; Gibson App. C).

Two implementations: the NumPy oracle (``oracles.projection``, general SPD ``Gamma``; it is
the reference the law-agreement tests rely on) and the product's symbolic operator
``vfa.controller.runtime.adaptation.projection_columns`` (``Gamma = gamma I``, evaluated
through a CasADi Function). The hypothesis properties of the symbolic operator are in
``test_rt_oracle_agreement.py``; here: the oracle's properties with SPD ``Gamma``, the
invariance of the ball along an integration for both, and the column-wise rule."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from oracles.adapter import rel_diff
from oracles.projection import convex_f, grad_f, proj, proj_columns
from vfa.controller.runtime.adaptation import projection_columns
from vfa.model.fastcall import FastFunction

finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
vec3 = arrays(np.float64, 3, elements=finite)
bounds = st.floats(0.5, 20.0)
epss = st.floats(1e-3, 1.0)


def spd(seed: int, k: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(k, k))
    return X @ X.T + 0.1 * np.eye(k)


@given(vec3, vec3, vec3, bounds, epss, st.integers(0, 10_000))
def test_projection_does_not_increase_lyapunov(theta, y, star_dir, tmax, eps, seed):
    """(theta - theta*)^T Gamma^-1 (Proj_Gamma(theta, y) - Gamma y) <= 0 for theta* in Omega_0."""
    G = spd(seed)
    nrm = np.linalg.norm(star_dir)
    star = np.zeros(3) if nrm == 0 else star_dir / nrm * (tmax / np.sqrt(1 + eps)) * 0.999
    assert convex_f(star, tmax, eps) <= 0
    lhs = (theta - star) @ np.linalg.solve(G, proj(theta, y, tmax, eps, G) - G @ y)
    assert lhs <= 1e-9 * (1 + np.abs(theta).max() * np.abs(y).max() * np.abs(G).max())


@given(vec3, vec3, bounds, epss, st.integers(0, 10_000))
def test_projection_points_inward_outside_omega1(theta, y, tmax, eps, seed):
    """grad f^T Proj_Gamma(theta, y) <= 0 whenever f(theta) >= 1 (so Omega_1 is invariant)."""
    G = spd(seed)
    f = convex_f(theta, tmax, eps)
    r = proj(theta, y, tmax, eps, G)
    g = grad_f(theta, tmax, eps)
    if f >= 1.0:
        assert g @ r <= 1e-9 * (1 + np.abs(g).max() * np.abs(G @ y).max())
    if f <= 0.0:        # interior: no modification
        np.testing.assert_allclose(r, G @ y, rtol=0, atol=1e-12 * (1 + np.abs(G @ y).max()))


@given(vec3, bounds, epss)
def test_projection_is_continuous_across_inner_boundary(y, tmax, eps):
    """At f = 0 the correction vanishes: |Proj - y| <= f(theta) |y|, so Proj is continuous."""
    d = np.array([1.0, 0.3, -0.2])
    d /= np.linalg.norm(d)
    th0 = d * tmax / np.sqrt(1 + eps)
    a = proj(th0 * (1 - 1e-9), y, tmax, eps)
    b = proj(th0 * (1 + 1e-9), y, tmax, eps)
    fb = convex_f(th0 * (1 + 1e-9), tmax, eps)
    assert 0 < fb < 1e-5
    assert np.linalg.norm(a - b) <= 1.000001 * fb * np.linalg.norm(y) + 1e-12


def product_projection(shape, bound, eps, gamma):
    """``(theta, Y) -> Proj_{gamma I}(theta, Y)`` column-wise: the product's symbolic operator
    as a numeric function of arrays of ``shape``."""
    th, Y = ca.SX.sym("th", *shape), ca.SX.sym("Y", *shape)
    f = FastFunction(ca.Function("proj", [th, Y], [projection_columns(th, Y, bound, eps, gamma)]))

    def call(t, y):   # CasADi matrices are column-major
        flat = (np.reshape(t, shape).ravel(order="F"), np.reshape(y, shape).ravel(order="F"))
        return f(*flat)[0].reshape(shape, order="F").reshape(np.shape(t)).copy()

    return call


@pytest.mark.parametrize("impl", ["oracle", "product"])
def test_parameters_stay_in_convex_set_along_integration(impl):
    """theta' = Proj_Gamma(theta, y(t)) with an adversarial, outward y(t) (RK4) keeps
    ||theta|| <= theta_max; without projection it leaves the ball (oracle: SPD Gamma;
    product: Gamma = 0.7 I)."""
    rng = np.random.default_rng(3)
    tmax, eps, dt = 2.0, 0.1, 1e-3
    if impl == "oracle":
        G = spd(7)
        pr = lambda th, y: proj(th, y, tmax, eps, G)  # noqa: E731
    else:
        G = 0.7 * np.eye(3)
        pr = product_projection((3, 1), tmax, eps, 0.7)
    theta = np.array([0.1, 0.0, 0.0])
    free = theta.copy()

    def y_of(t, th):
        return 5.0 * th / max(np.linalg.norm(th), 1e-9) + 3.0 * np.array(
            [np.sin(3 * t), np.cos(2 * t), np.sin(5 * t)])

    def rk4(f, x, t):
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    norms = []
    for k in range(6000):
        t = k * dt
        theta = rk4(lambda t, th: pr(th, y_of(t, th)), theta, t)
        free = rk4(lambda t, th: G @ y_of(t, th), free, t)
        norms.append(np.linalg.norm(theta))
    assert max(norms) <= tmax * (1 + 1e-6)
    assert max(norms) > tmax / np.sqrt(1 + eps)     # it did reach the boundary layer
    assert np.linalg.norm(free) > 2 * tmax
    del rng


def test_columnwise_projection_matches_vector_projection():
    """Each column is projected on its own ball, in both implementations, and they agree
    (the sample has active and inactive columns)."""
    rng = np.random.default_rng(0)
    Th = rng.normal(size=(4, 3)) * 2
    Y = rng.normal(size=(4, 3))
    Th[:, :2] *= 2.95 / np.linalg.norm(Th[:, :2], axis=0)    # in the boundary layer (f > 0)
    Y[:, 0] += 2.0 * Th[:, 0]                                 # ... pointing outward: active
    Y[:, 1] -= 2.0 * Th[:, 1]                                 # ... pointing inward: inactive
    R = proj_columns(Th, Y, 3.0, 0.2, 0.5)
    for j in range(3):
        np.testing.assert_allclose(R[:, j], proj(Th[:, j], Y[:, j], 3.0, 0.2, 0.5))
    Rp = product_projection((4, 3), 3.0, 0.2, 0.5)(Th, Y)
    vec = product_projection((4, 1), 3.0, 0.2, 0.5)
    for j in range(3):
        np.testing.assert_allclose(Rp[:, j], vec(Th[:, j], Y[:, j]), rtol=0, atol=0)
    assert rel_diff(Rp, R) <= 1e-14
    active = [not np.allclose(R[:, j], 0.5 * Y[:, j]) for j in range(3)]
    assert any(active) and not all(active)
