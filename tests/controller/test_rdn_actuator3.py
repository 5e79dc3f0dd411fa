"""Third-order actuators (``controller/plants/actuated.py``, order 3: the lag (5.2) in series with
(6.45)) and the relative-degree-4 VFA design plant they make.

* the exact Jacobians (:func:`actuator_chain`) equal central finite differences of the
  nonlinear model's right-hand side, and the linear chain's transfer function is
  ``omega_n^2 / ((tau s + 1)(s^2 + 2 zeta omega_n s + omega_n^2))`` at complex ``s``;
* the VFA design plant with third-order actuators has uniform relative degree 4 (``CB = CAB
  = CA^2B = 0``, ``CA^3B`` of rank ``m = 2``), the structure the rd4 law checks
  (``(A^q B)_p = 0`` for ``q <= 2``), and the lower orders are unchanged;
* the rd4 table design (filter ``(0.5 s + 1)^3``) is certified; the rd3 filter's ``(s + 1)^3``
  has its zeros on the nominal lag pole ``-1/tau`` and no certificate is found (the reason
  the rd4 table uses ``a = 0.5``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from vfa.controller.design.designs import DESIGNS
from vfa.controller.errors import PlantError
from vfa.controller.plants.actuated import (
    ACTUATOR_KINDS,
    ORDERS,
    ActuatorModel,
    actuated_plant,
    actuator_chain,
    actuator_params,
)
from vfa.controller.plants.plant_families import relative_degree
from vfa.controller.plants.vfa_plant import ACTUATORS, PLANT_STATES, thesis_2_12, vfa_design_plant
from vfa.controller.tables import TABLE_PARAMS, design_point, table_params

PARAMS = [(1.0, 1.0, 0.7), (0.5, 2.0, 0.5), (2.0, 0.5, 2.0)]


def _rhs(m: int, order: int, par: dict[str, float]) -> ca.Function:
    act = ActuatorModel(m=m, order=order)
    xa, u = ca.SX.sym("xa", act.n_states), ca.SX.sym("u", m)
    return ca.Function("f", [xa, u], [act.rhs(xa, u, ca.DM.zeros(m, 1), par)])


@pytest.mark.parametrize(("tau", "omega_n", "zeta"), PARAMS)
def test_order3_jacobian_equals_finite_differences(tau, omega_n, zeta):
    """``(A_a, B_a)`` of :func:`actuator_chain` = central differences of ``rhs`` at a random
    point (the model is linear without limits: the differences are exact to round-off)."""
    m = 2
    par = {"tau": tau, "omega_n": omega_n, "zeta": zeta}
    Aa, Ba, Ca = actuator_chain(m, 3, **par)
    f = _rhs(m, 3, par)
    rng = np.random.default_rng(0)
    x, u = rng.normal(size=3 * m), rng.normal(size=m)
    h = 1e-6
    fd_x = np.column_stack([(np.array(f(x + h * e, u)) - np.array(f(x - h * e, u))).ravel()
                            / (2 * h) for e in np.eye(3 * m)])
    fd_u = np.column_stack([(np.array(f(x, u + h * e)) - np.array(f(x, u - h * e))).ravel()
                            / (2 * h) for e in np.eye(m)])
    assert np.allclose(Aa, fd_x, rtol=0, atol=1e-8)
    assert np.allclose(Ba, fd_u, rtol=0, atol=1e-8)
    assert np.allclose(np.array(f(x, u)).ravel(), Aa @ x + Ba @ u, atol=1e-12)
    assert np.array_equal(Ca, np.hstack([np.eye(m), np.zeros((m, 2 * m))]))


@pytest.mark.parametrize(("tau", "omega_n", "zeta"), PARAMS)
def test_order3_transfer_function(tau, omega_n, zeta):
    """``C_a (sI - A_a)^-1 B_a = omega_n^2 / ((tau s + 1)(s^2 + 2 zeta omega_n s +
    omega_n^2)) I`` (the lag in series with (6.45)); relative degree 3 of the chain."""
    m = 2
    Aa, Ba, Ca = actuator_chain(m, 3, tau=tau, omega_n=omega_n, zeta=zeta)
    for s in (0.0, 0.3j, 1.0 + 2.0j, -0.2 + 5.0j, 7.0):
        G = Ca @ np.linalg.solve(s * np.eye(3 * m) - Aa, Ba)
        g = omega_n ** 2 / ((tau * s + 1) * (s * s + 2 * zeta * omega_n * s + omega_n ** 2))
        assert np.allclose(G, g * np.eye(m), rtol=1e-12, atol=1e-14)
    assert not np.any(Ca @ Ba) and not np.any(Ca @ Aa @ Ba)
    assert np.allclose(Ca @ Aa @ Aa @ Ba, omega_n ** 2 / tau * np.eye(m))


def test_order3_limits_act_on_command_and_surface_rate():
    """The magnitude limit clips the command entering the lag, the rate limit the surface
    rate ``delta_dot`` (not the lag state's rate)."""
    act = ActuatorModel(m=1, order=3, max_deflection=0.1, max_rate=0.05)
    xa, u = ca.SX.sym("xa", 3), ca.SX.sym("u", 1)
    f = ca.Function("f", [xa, u], [act.rhs(xa, u, ca.DM([0.02]), dict(
        tau=0.5, omega_n=2.0, zeta=0.5))])
    out = np.array(f([0.0, 0.3, 0.0], [1.0])).ravel()
    assert out[0] == pytest.approx(0.05)                     # rate-limited surface rate
    assert out[1] == pytest.approx(-2.0 * 0.5 * 2.0 * 0.3)    # v' sees the unlimited v
    assert out[2] == pytest.approx((0.1 - 0.02) / 0.5)         # lag driven by sat(u + trim) - trim


def test_registry_is_the_one_list_of_orders():
    """Every list of orders derives from :data:`ACTUATOR_KINDS`."""
    assert ORDERS == (0, 1, 2, 3)
    assert ACTUATORS == {1: "none", 2: "first", 3: "second", 4: "third"}
    for o, k in ACTUATOR_KINDS.items():
        assert [p for p, _ in ActuatorModel(m=1, order=o).param_blocks()] == list(k.params)
        assert len(ActuatorModel(m=2, order=o).state_names()) == 2 * o
    assert actuator_params(3) == {"tau": 1.0, "omega_n": 1.0, "zeta": 0.7}
    with pytest.raises(PlantError, match="order must be one of"):
        actuator_params(4)
    with pytest.raises(PlantError, match="unknown actuator parameter"):
        actuator_params(2, wn=1.0)
    with pytest.raises(PlantError, match="positive"):
        actuator_params(3, tau=0.0)
    with pytest.raises(PlantError, match="order must be one of"):
        actuator_chain(1, 4)


def _markov(P, k):
    Q = P.B
    for _ in range(k):
        Q = P.A @ Q
    return P.C @ Q


def test_vfa_design_plant_third_order_has_relative_degree_4():
    """(2.12) with third-order actuators: ``CB = CAB = CA^2B = 0`` exactly, ``CA^3B`` full
    rank; the rd4 law's structure ``(A^q B)_p = 0`` for ``q <= 2`` (``x_p`` = the 6 airframe
    states), the uncertainty path ``B1 = [B_p; 0; D_z]`` and ``n_p = n - d - (r - 1) m``."""
    P = vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="third")
    assert (P.n, P.m, P.p) == (14, 2, 3)
    assert P.state_names[6:12] == ("d_ao", "d_ec", "d_ao_dot", "d_ec_dot", "d_ao_c", "d_ec_c")
    for k in range(3):
        assert not np.any(_markov(P, k)), k
    CA3B = _markov(P, 3)
    assert np.linalg.matrix_rank(CA3B) == 2
    assert relative_degree(P) == 4
    Q = P.B
    for _ in range(3):
        assert not np.any(Q[:6])
        Q = P.A @ Q
    assert np.linalg.matrix_rank(Q[:6]) == 2                    # A^3 B reaches the airframe
    A6, B6 = thesis_2_12()
    assert np.array_equal(P.B1[:6], B6) and not np.any(P.B1[6:12])
    assert P.n - 2 - 3 * P.m == len(PLANT_STATES)
    # A^3 B on the airframe = B_p omega_n^2 / tau (nominal: 1)
    assert np.allclose(Q[:6], B6)


def test_lower_orders_unchanged_and_generic_plant():
    """Orders 1, 2 give the (5.31)/(6.89) structure (names, sizes); the generic
    :func:`actuated_plant` accepts order 3 with relative degree 4."""
    A6, B6 = thesis_2_12()
    for name, n, r in (("none", 8, 1), ("first", 10, 2), ("second", 12, 3), ("third", 14, 4)):
        P = vfa_design_plant(A6, B6, V0=30.0, actuator=name)
        assert P.n == n and relative_degree(P) == r, name
    P = actuated_plant([[-1.0]], [[1.0]], [[1.0]], [[1.0]], order=3, tau=0.5, omega_n=2.0)
    assert P.state_names == ("x0", "delta_0", "delta_dot_0", "delta_c_0", "w_z0")
    assert relative_degree(P) == 4


def test_rd4_table_design_is_certified_and_the_rd3_filter_too():
    """The rd4 table parameters certify on (2.12) with nominal third-order actuators
    (eps 56.9, fastest observer pole -95.8 rad/s: NOTES); with the rd3 filter a = 1, i.e.
    zeros at the lag pole -1, the Hamiltonian-Schur solution of the certificate's
    bounded-real Riccati fails (eigenvalue cluster at -1) and Newton's method builds it:
    certified at the first eps of the search, 1.1 x the threshold (eps 161, -260.6 rad/s)."""
    P = vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="third")
    rec = DESIGNS["rd4"](P, **table_params("rd4", P))
    assert rec.name == "rd4" and rec.spr.certified
    assert rec.eps == pytest.approx(56.9, abs=0.1)
    poles = np.linalg.eigvals(P.A - rec.L @ P.C)
    assert poles.real.max() < 0 and poles.real.min() == pytest.approx(-95.8, abs=0.1)
    assert TABLE_PARAMS["rd4"]["a"] == 0.5
    a1 = DESIGNS["rd4"](P, **table_params("rd4", P, {"a": 1.0}))
    assert a1.spr.certified and a1.eps_rule == "certificate-search"
    assert a1.eps == pytest.approx(1.1 * a1.eps_min_certified, rel=1e-9)
    assert np.linalg.eigvals(P.A - a1.L @ P.C).real.min() == pytest.approx(-260.6, abs=0.1)


def test_design_point_and_cli_choice():
    """``design_point(..., ("rd4",))`` builds the third-order plant from a trim point; the
    ``vfa design`` choices are the design registry (rd4 among them)."""
    from vfa.controller.cli import METHODS

    A6, B6 = thesis_2_12()
    B5 = np.zeros((6, 5))
    B5[:, 2:4] = B6
    pt = {"A6": A6, "B6": B5, "x0": [30.0, 0, 0, 0, 0, 0, 0], "eta0_deg": 10.0,
          "etadot0_deg_s": 0.0}
    rec = design_point(pt, ("rd4",))["rd4"]
    assert rec.plant.n == 14 and rec.spr.certified
    assert {"rd3", "rd4", "rd"} <= set(METHODS)


def _vfa_rd4_rest(z_cmd):
    """rd4 (table parameters) on the (2.12) design plant with third-order actuators, plant =
    model, at the steady state of the nominal loop for a constant command: ``e_y = 0``,
    filters at rest, tuners and parameters nominal. Returns ``(design, plant, x*, rest)``
    (``rest(law)``: that controller state for a law of this design)."""
    from oracles.linear_loop import LinearPlant

    P = vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="third")
    d = DESIGNS["rd4"](P, **table_params("rd4", P))
    n, k, a0 = P.n, P.Bz.shape[1], d.coeffs[-1]
    x = -np.linalg.solve(P.A - P.B @ d.K, P.Bz @ z_cmd)          # (A - BK) x + Bz z_cmd = 0

    def rest(law):
        s = law.unpack(law.initial_state())
        N = s["chi_x"].shape[0]
        s["x_m"], s["w_z"] = x, x[n - k:]
        s["chi_x"] = np.vstack([x / a0, np.zeros((N - 1, n))])     # pi(s) chi = w at rest
        s["chi_u"] = np.vstack([-d.K @ x / a0, np.zeros((N - 1, P.m))])
        s["chi_xa"] = np.vstack([x[:6] / a0, np.zeros((N - 1, 6))])  # xi_a = x_mp (z_l = 0)
        return law.pack(s)

    return d, LinearPlant.from_augmented(P.A, P.B, P.C, k), x, rest


def test_vfa_rd4_adaptive_loop_unstable_at_the_commanded_equilibrium():
    """The mechanism of the vfa-rd4 divergence (sim/NOTES.md "Relative degree 4 on the VFA"): at
    the equilibrium
    of the nominal loop for eta +1 deg, A_z +0.5 ft/s^2 (e_y = 0, so every adaptive rate is
    0 and the frozen loop is the certified baseline), the rd4 loop with adaptation on and
    the tuner without normalisation (mu = 0: design_rd does not compute (6.84)) linearises
    to an unstable system at the scenario's gamma = 10 (measured +0.665 1/s) and to a
    marginal one (zero eigenvalues of the parameter directions; measured 2.4e-7) at
    gamma = 1; holding the Psi rows on the integral errors at their true value 0
    (``known_wz_zero``, rd3 choice 13) removes it at gamma = 10 (measured 1.3e-7): the
    integral-error states carry > 99 % of the regressor, the rd3 mechanism of
    test_rt_rd3.py::test_rd3_high_gain_instability_removed_by_known_wz_zero."""
    from oracles.adapter import timed
    from oracles.linear_loop import closed_loop_jacobian
    from vfa.controller.runtime import make_controller

    z_cmd = np.array([np.radians(1.0), 0.5])
    d, plant, x, rest = _vfa_rd4_rest(z_cmd)
    k = 2                                                        # w_eta, w_Az: the last states
    assert x[-k:] @ x[-k:] > 0.99 * (x @ x)
    x_p = x[:-k]
    y = plant.measure(x_p, None)
    worst = {}
    for label, opts in (("gamma10", {"gamma": 10.0}), ("gamma1", {"gamma": 1.0}),
                        ("wz0", {"gamma": 10.0, "known_wz_zero": True})):
        law = make_controller("rd4", d, mu_xi=0.0, mu_nu=0.0, **opts)
        xc = rest(law)
        u, xc_dot = law.evaluate(xc, y, z_cmd, 0.0)
        assert np.abs(xc_dot).max() < 1e-12                         # really at rest
        assert np.allclose(u, -d.K @ x, rtol=1e-12, atol=1e-15)
        J = closed_loop_jacobian(timed(law), plant, z_cmd=z_cmd, x0=x_p, xc0=xc)
        worst[label] = float(np.linalg.eigvals(J).real.max())
    assert worst["gamma10"] > 0.5
    assert worst["gamma1"] < 1e-6
    assert worst["wz0"] < 1e-6


def test_formal_6_84_extension_does_not_stabilise_the_vfa_rd4_equilibrium():
    """The thesis prints (6.84) for r = 3 only (chapter 7 omits the stability analysis).
    Its formal extension (``tuner_gains(r=4)``: the regressor dimensions m + 4n, 4m and the
    order-3 tuner) gives mu ~1e5-1e6 on the (2.12) rd4 design; with it, held g = 1 + mu |xi|^2
    sampled at the equilibrium of the previous test (g_Omega ~ 2.7e7), the loop linearises
    to a *more* unstable system than with mu = 0 (measured +25.8 1/s at gamma = 10 vs
    +0.665): the normalisation does not rescue rd4 on vfa-rd4 (sim/NOTES.md "Relative degree 4 on
    the VFA")."""
    from oracles.adapter import timed
    from oracles.linear_loop import closed_loop_jacobian
    from vfa.controller.design.rd3 import tuner_gains, tuner_step
    from vfa.controller.runtime import make_controller

    z_cmd = np.array([np.radians(1.0), 0.5])
    d, plant, x, rest = _vfa_rd4_rest(z_cmd)
    tuner, gains = tuner_step(d, 2.0, 1.0, None, None)
    n, m = d.plant.n, d.plant.m
    g3 = tuner_gains(tuner, d.S, d.plant.C, n, m, gains["lambda_Q"], 2.0, 1.0, r=3)
    assert gains["mu_xi"] / g3["mu_xi"] == pytest.approx((m + 4 * n) / (m + 3 * n), rel=1e-12)
    assert gains["mu_nu"] / g3["mu_nu"] == pytest.approx(4.0 / 3.0, rel=1e-12)
    gamma = 10.0
    law = make_controller("rd4", d, gamma=gamma, mu_xi=gamma * gains["mu_xi"],
                          mu_nu=gamma * gains["mu_nu"])
    assert law.held_components == ("g_Omega", "g_Phi")
    xc = np.array(law.sample(rest(law))).ravel()               # g held at its sampled value
    assert law.unpack(xc)["g_Omega"] > 1e6
    y = plant.measure(x[:-2], None)
    u, xc_dot = law.evaluate(xc, y, z_cmd, 0.0)
    assert np.abs(xc_dot).max() < 1e-12
    J = closed_loop_jacobian(timed(law), plant, z_cmd=z_cmd, x0=x[:-2], xc0=xc)
    assert float(np.linalg.eigvals(J).real.max()) > 1.0


def test_vfa_rd4_equilibrium_threshold_in_gamma_times_regressor():
    """The mu = 0 tuner's equilibrium instability of vfa-rd4 sets in between
    gamma |x*|^2 = 80 and 240 (sim/NOTES.md ("where rd4 applies")): at eta +1 deg, A_z +0.5 ft/s^2
    (|x*|^2 = 80.2) gamma = 1 is marginal (the parameter directions' zero eigenvalues) and
    gamma = 3 unstable (measured +0.147 1/s)."""
    from oracles.adapter import timed
    from oracles.linear_loop import closed_loop_jacobian
    from vfa.controller.runtime import make_controller

    z_cmd = np.array([np.radians(1.0), 0.5])
    d, plant, x, rest = _vfa_rd4_rest(z_cmd)
    assert x @ x == pytest.approx(80.2, abs=0.1)
    law = make_controller("rd4", d, mu_xi=0.0, mu_nu=0.0, gamma=3.0)
    xc = rest(law)
    J = closed_loop_jacobian(timed(law), plant, z_cmd=z_cmd, x0=x[:-2], xc0=xc)
    assert float(np.linalg.eigvals(J).real.max()) > 0.1
