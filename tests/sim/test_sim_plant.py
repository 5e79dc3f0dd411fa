"""Plant side: trim equilibrium, uncertainty injection, actuators, A_z row, linear (4.44)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from vfa.sim.plant import build_plant
from vfa.sim.scenario import load_scenario
from vfa.sim.snapshot import plant_linearization


@pytest.fixture(scope="module")
def nl_plant():
    return build_plant(load_scenario("fig5-1b"))


@pytest.fixture(scope="module")
def nl_plant2():
    return build_plant(load_scenario("fig6-1c"))


def _eval(plant, x, u=None):
    u = np.zeros(plant.m) if u is None else u
    xdot, rate = plant.f(x, u, np.zeros(plant.n_d))
    y, env, surf = plant.g(x, np.zeros(plant.n_d))
    return (np.array(xdot).ravel(), np.array(rate).ravel(), np.array(y).ravel(),
            np.array(env).ravel(), np.array(surf).ravel())


def test_reference_trim_is_equilibrium(nl_plant):
    xdot, _, y, env, _ = _eval(nl_plant, nl_plant.x0)
    assert np.abs(xdot).max() < 1e-8
    assert np.abs(y).max() < 1e-10
    assert env[0] == pytest.approx(30.0) and math.degrees(env[3]) == pytest.approx(10.0)


def test_thesis_linear_az_row(nl_plant):
    # (5.31) last row: A_z = -123.12 alpha - 23.84 u_e - 2.376 u_a (thesis print, ~0.5 %)
    C = nl_plant.meta["Az_C"]
    D = nl_plant.meta["Az_D_surfaces"]
    assert C[1] == pytest.approx(-123.12, rel=5e-3)
    assert D == pytest.approx([-23.84, -2.376], rel=5e-3)


def test_surfaces_see_lambda_and_theta(nl_plant):
    lam = np.array([[0.91, 0.53], [0.52, 0.79]])
    theta = np.array([[0.06, -4.52, 0.0, 0.05, 0.041, 1.47],
                      [0.01, 1.83, 0.0, -0.02, -0.035, -0.59]])
    *_, surf0 = _eval(nl_plant, nl_plant.x0)
    x = nl_plant.x0.copy()
    i_d = nl_plant.index("delta_0")
    x[i_d: i_d + 2] = [0.01, -0.02]
    *_, surf = _eval(nl_plant, x)
    assert surf - surf0 == pytest.approx(lam @ [0.01, -0.02], abs=1e-14)
    x = nl_plant.x0.copy()
    x[nl_plant.index("alpha")] += 0.003
    x[nl_plant.index("etadot")] += 0.002
    *_, surf = _eval(nl_plant, x)
    dxp = np.zeros(6)
    dxp[1], dxp[5] = 0.003, 0.002  # V alpha theta q eta etadot
    assert surf - surf0 == pytest.approx(lam @ theta @ dxp, abs=1e-12)


def test_first_order_actuator_rate(nl_plant):
    x = nl_plant.x0.copy()
    xdot, rate, *_ = _eval(nl_plant, x, np.array([0.02, -0.04]))
    i_d = nl_plant.index("delta_0")
    assert xdot[i_d: i_d + 2] == pytest.approx([0.01, -0.02])  # tau = 2 s
    assert rate == pytest.approx([0.01, -0.02])


def test_second_order_actuator_poles(nl_plant2):
    A, B, C, D = plant_linearization(nl_plant2, drop=())
    names = nl_plant2.state_names
    idx = [names.index(n) for n in ("delta_0", "delta_dot_0")]
    poles = np.sort(np.linalg.eigvals(A[np.ix_(idx, idx)]).real)
    assert poles == pytest.approx(np.sort(np.roots([1.0, 2 * 2.0 * 0.5, 0.25]).real))


def test_linear_plant_is_4_44_with_actuator():
    p = build_plant(load_scenario("fig4-5b"))
    A, B, C, _ = plant_linearization(p)
    # thesis (4.43) rows alpha, q, eta, etadot (V_z dropped), and (4.44) uncertainty
    A43 = np.array([[-4.104, 1.013, 0.193, 0.100], [-54.04, 0.255, 1.845, 21.41],
                    [0, 0, 0, 1], [0.044, 0.819, -0.075, -6.518]])
    B43 = np.array([[-0.795], [5.991], [0.0], [0.195]])
    th = np.array([[-31.94, 0.91, 9.1, -9.28]])
    Aexp = np.block([[A43 + 0.1 * B43 @ th, 0.1 * B43], [np.zeros((1, 4)), -10.0]])
    assert A == pytest.approx(Aexp, abs=1e-12)
    assert B.ravel() == pytest.approx([0, 0, 0, 0, 10.0])
    # y = [q, A_z], A_z = -123.12 alpha - 23.84 * 0.1 (delta + theta x)
    assert C[1] == pytest.approx(np.r_[[-123.12, 0, 0, 0] - 2.384 * th[0], -2.384], abs=1e-12)
    assert np.max(np.linalg.eigvals(A[:4, :4]).real) > 0  # "the pitch mode of (4.44) is unstable"


def test_gust_moves_the_state(nl_plant):
    x = ca.DM(nl_plant.x0)
    xd_calm = np.array(nl_plant.f(x, [0, 0], [0, 0])[0]).ravel()
    xd_gust = np.array(nl_plant.f(x, [0, 0], [0, -2.0])[0]).ravel()
    assert np.abs(xd_calm).max() < 1e-8
    assert abs(xd_gust[nl_plant.index("alpha")]) > 1e-3
