"""Plant side: trim equilibrium, uncertainty injection, actuators (orders 0, 1, 2, limits),
A_z row, the (4.43)/(4.44) plant from its PLANT.json, the envelopes."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from vfa.sim.analysis.snapshot import plant_linearization
from vfa.sim.loop.plant import build_plant
from vfa.sim.scenarios.actuators import ActuatorModel
from vfa.sim.scenarios.envelope import Envelope
from vfa.sim.scenarios.scenario import load_scenario

LAM = np.array([[0.91, 0.53], [0.52, 0.79]])
THETA = np.array([[0.06, -4.52, 0.0, 0.05, 0.041, 1.47],
                  [0.01, 1.83, 0.0, -0.02, -0.035, -0.59]])


@pytest.fixture(scope="module")
def nl_plant():
    return build_plant(load_scenario("fig5-1b-injected"))


@pytest.fixture(scope="module")
def nl_plant2():
    return build_plant(load_scenario("fig6-1c"))


def _eval(plant, x, u=None):
    """``xdot, rate, y, env, surf, sched`` at ``x``, ``u`` (no gust) as flat arrays."""
    u = np.zeros(plant.m) if u is None else u
    xdot, rate = plant.f(x, u, np.zeros(plant.n_d))
    y, env, surf, sched = plant.g(x, np.zeros(plant.n_d))
    return tuple(np.array(v).ravel() for v in (xdot, rate, y, env, surf, sched))


def _with_actuators(name, **act):
    sc = load_scenario(name)
    return sc.replace(actuators=dataclasses.replace(sc.actuators, **act))


def test_reference_trim_is_equilibrium(nl_plant):
    xdot, _, y, env, surf, sched = _eval(nl_plant, nl_plant.x0)
    assert np.abs(xdot).max() < 1e-8
    assert np.abs(y).max() < 1e-10
    assert nl_plant.model.envelope.names == ("V", "alpha", "q", "eta")
    assert env[0] == pytest.approx(30.0) and math.degrees(env[3]) == pytest.approx(10.0)
    assert surf == pytest.approx(nl_plant.trim_deflections, abs=0)
    # the scheduling variable is the measured absolute dihedral
    assert math.degrees(sched[0]) == pytest.approx(10.0)
    assert nl_plant.eta_ref == pytest.approx(sched[0], abs=0)
    assert nl_plant.y_names == ("q", "eta", "Az") and nl_plant.z_index == (1, 2)
    assert nl_plant.state_names[-2:] == ("delta_0", "delta_1") and nl_plant.n_x == 9


def test_schedule_follows_the_dihedral(nl_plant):
    x = nl_plant.x0.copy()
    x[nl_plant.index("eta")] += 0.01
    *_, sched = _eval(nl_plant, x)
    assert sched[0] == pytest.approx(nl_plant.eta_ref + 0.01, abs=1e-15)


def test_thesis_linear_az_row(nl_plant):
    # (5.31) last row: A_z = -123.12 alpha - 23.84 u_e - 2.376 u_a (thesis print, ~0.5 %)
    C = nl_plant.meta["Az_C"]
    D = nl_plant.meta["Az_D_surfaces"]
    assert C[1] == pytest.approx(-123.12, rel=5e-3)
    assert D == pytest.approx([-23.84, -2.376], rel=5e-3)


def test_surfaces_see_lambda_and_theta(nl_plant):
    *_, surf0, _ = _eval(nl_plant, nl_plant.x0)
    x = nl_plant.x0.copy()
    i_d = nl_plant.index("delta_0")
    x[i_d: i_d + 2] = [0.01, -0.02]
    *_, surf, _ = _eval(nl_plant, x)
    assert surf - surf0 == pytest.approx(LAM @ [0.01, -0.02], abs=1e-14)
    x = nl_plant.x0.copy()
    x[nl_plant.index("alpha")] += 0.003
    x[nl_plant.index("etadot")] += 0.002
    *_, surf, _ = _eval(nl_plant, x)
    dxp = np.zeros(6)
    dxp[1], dxp[5] = 0.003, 0.002  # V alpha theta q eta etadot
    assert surf - surf0 == pytest.approx(LAM @ THETA @ dxp, abs=1e-12)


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


def test_actuator_order_0_has_no_dynamics_and_saturates(nl_plant):
    """Order 0: no actuator states, the command reaches the surfaces at once (through the
    uncertainty, like an order-1 actuator's state), the logged rate is 0, and the magnitude
    limit on the absolute deflection ``delta_0 + u`` still applies."""
    p = build_plant(_with_actuators("fig5-1b-injected", order=0, max_deflection_deg=40.0))
    assert p.state_names == nl_plant.state_names[:7] and p.n_x == 7
    assert p.model.actuator.n_states == 0
    trim = p.trim_deflections
    assert trim == pytest.approx(nl_plant.trim_deflections, abs=0)
    lim = math.radians(40.0)
    assert np.all(np.abs(trim) < lim)  # d_ao trims at 28.6 deg
    *_, surf0, _ = _eval(p, p.x0)
    assert surf0 == pytest.approx(trim, abs=0)
    assert np.abs(_eval(p, p.x0)[0]).max() < 1e-8  # the trim is an equilibrium
    x = p.x0.copy()
    x[p.index("alpha")] += 0.002  # the Theta* term acts as well
    i_d = nl_plant.index("delta_0")
    for u in (np.array([0.01, -0.02]), np.array([0.5, -0.8])):
        xdot, rate, *_ = _eval(p, x, u)
        assert rate.tolist() == [0.0, 0.0]
        # = the order-1 plant whose actuator state is the saturated deflection deviation
        x1 = nl_plant.x0.copy()
        x1[:7] = x
        x1[i_d: i_d + 2] = np.clip(trim + u, -lim, lim) - trim
        assert xdot == pytest.approx(_eval(nl_plant, x1)[0][:7], rel=1e-12, abs=1e-14)
    # both channels saturated: a larger command changes nothing
    assert _eval(p, x, np.array([0.5, -0.8]))[0].tolist() == _eval(
        p, x, np.array([0.9, -0.9]))[0].tolist()
    assert _eval(p, x, np.array([0.01, -0.02]))[0].tolist() != _eval(
        p, x, np.array([0.02, -0.02]))[0].tolist()


def test_order_1_magnitude_and_rate_limits():
    p = build_plant(_with_actuators("fig5-1b", max_deflection_deg=40.0, max_rate_deg_s=2.0))
    trim = p.trim_deflections
    lim, rlim = math.radians(40.0), math.radians(2.0)
    i_d = p.index("delta_0")
    xdot, rate, *_ = _eval(p, p.x0, np.array([1e-3, -1e-3]))  # small: (u - delta) / tau
    assert rate == pytest.approx([5e-4, -5e-4], abs=1e-15)
    xdot, rate, *_ = _eval(p, p.x0, np.array([1.0, -1.0]))  # large: rate limited
    assert rate.tolist() == [rlim, -rlim]
    assert xdot[i_d: i_d + 2].tolist() == [rlim, -rlim]
    x = p.x0.copy()
    x[i_d: i_d + 2] = lim - trim - 1e-3  # just below the magnitude limit
    _, rate, *_ = _eval(p, x, np.array([1.0, 1.0]))
    # the command is clipped to lim - trim: the deflection moves by at most 1e-3 rad
    assert rate == pytest.approx([1e-3 / 2.0, 1e-3 / 2.0], rel=1e-9)


def test_actuator_model_structure():
    assert ActuatorModel(m=2, order=0).state_names() == ()
    assert ActuatorModel(m=2, order=2).state_names() == ("delta_0", "delta_1", "delta_dot_0",
                                                         "delta_dot_1")
    assert ActuatorModel(m=1, order=0).param_blocks() == []
    assert ActuatorModel(m=1, order=3).state_names() == ("delta_0", "delta_dot_0", "delta_c_0")
    assert ActuatorModel(m=1, order=3).param_blocks() == [("tau", 1), ("omega_n", 1),
                                                          ("zeta", 1)]
    with pytest.raises(ValueError, match="order must be one of"):
        ActuatorModel(m=1, order=4)


def test_linear_plant_is_4_44_with_actuator():
    p = build_plant(load_scenario("fig4-5b"))
    assert p.kind == "linear"
    assert p.state_names == ("alpha", "q", "eta", "eta_dot", "delta_0")
    assert p.y_names == ("q", "Az") and p.z_names == ("Az",) and p.u_names == ("delta_e",)
    A, B, C, _ = plant_linearization(p)
    # thesis (4.43) rows alpha, q, eta, etadot (w_Az left to the controller), (4.44) uncertainty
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
    # not gain-scheduled: sched is the reference dihedral
    assert p.eta_ref == pytest.approx(math.radians(10.0), abs=0)


def test_linear_4_44_envelope_uses_the_offsets():
    """fig4-5b's [envelope] on alpha0 + alpha, q, eta0 + eta ([plant] offsets: trim values)."""
    p = build_plant(load_scenario("fig4-5b"))
    env = p.model.envelope
    assert env.names == ("alpha", "q", "eta")
    x = np.zeros(p.n_x)
    x[p.index("alpha")] = math.radians(1.0)
    x[p.index("eta")] = math.radians(-2.0)
    e = np.array(p.g(x, np.zeros(0))[1]).ravel()
    assert e == pytest.approx([math.radians(9.4426), 0.0, math.radians(8.0)], abs=1e-15)
    assert env.violation(e) == ""
    x[p.index("alpha")] = math.radians(40.1 - 8.4426)
    e = np.array(p.g(x, np.zeros(0))[1]).ravel()
    assert env.violation(e) == "|alpha| = 40.1 deg > 30 deg"
    assert env.violation([0.1, 0.0, math.radians(-46.0)]) == "|eta| = 46 deg > 45 deg"
    assert env.violation([0.1, 1.009, 0.0]).startswith("|q| = 1.009 ")


def test_linear_envelope_message_without_unit_is_well_formed():
    env = build_plant(load_scenario("fig4-5b")).model.envelope
    msg = env.violation([0.1, 1.009, 0.0])
    assert msg in ("|q| = 1.009 > 1", "|q| = 1.009 rad/s > 1 rad/s"), repr(msg)


@pytest.mark.parametrize(
    ("env", "word"),
    [([30, 0.6, 0, 0.2], "|alpha| = 34.38 deg > 30 deg"),
     ([30, 0.1, 0, 0.8], "|eta| = 45.84 deg > 45 deg"),
     ([30, 0.1, -1.2, 0.2], "|q| = 1.2 rad/s > 1 rad/s"),
     ([9, 0.1, 0, 0.2], "V = 9 ft/s outside [10, 60] ft/s"),
     ([61, 0.1, 0, 0.2], "V = 61 ft/s outside [10, 60] ft/s"),
     ([np.nan, 0.1, 0, 0.2], "non-finite plant state"),
     ([30, 0.6, 1.2, 0.8], "|alpha| = 34.38 deg > 30 deg")],  # first in the check order
)
def test_vfa_envelope(nl_plant, env, word):
    """The VFA's envelope (values [V, alpha, q, eta]) and its messages."""
    assert nl_plant.model.envelope.violation(np.array(env, dtype=float)) == word
    assert nl_plant.model.envelope.violation(np.array([30.0, 0.1, 0.0, 0.2])) == ""


def test_envelope_record():
    env = Envelope(("x",), (-1.0,), (2.0,), (1.0,), ("m",))
    assert env.violation([2.5]) == "x = 2.5 m outside [-1, 2] m"
    with pytest.raises(ValueError, match="lo < hi"):
        Envelope(("x",), (1.0,), (1.0,), (1.0,), ("m",))
    with pytest.raises(ValueError, match="differ in length"):
        Envelope(("x",), (1.0,), (2.0, 3.0), (1.0,), ("m",))


def test_gust_moves_the_state(nl_plant):
    x = ca.DM(nl_plant.x0)
    xd_calm = np.array(nl_plant.f(x, [0, 0], [0, 0])[0]).ravel()
    xd_gust = np.array(nl_plant.f(x, [0, 0], [0, -2.0])[0]).ravel()
    assert np.abs(xd_calm).max() < 1e-8
    assert abs(xd_gust[nl_plant.index("alpha")]) > 1e-3
