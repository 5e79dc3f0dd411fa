"""A linear plant from a PLANT.json in the augmented form (4.5) (``[plant] kind = "linear"``):
the simulated ``x_p`` dynamics, the measurements ``y = [C_p x_p; z]``, the uncertainty
injection ``s = Lambda* (delta + Theta*^T x_p)`` and the envelope are what the file and the
scenario say; files and scenarios that do not fit are refused with clear messages.

The plant (tests/sim/conftest.py) is hand-written: x_p = [x1, x2, x3], two inputs, one
measured output y1 = x1, two tracked outputs z = C_pz x_p + D_pz s with a D term."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import scipy.linalg as sla
from vfa.controller.plants.plant import Plant, augment_integral_error
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import ScenarioError, SineSpec, load_scenario

LIM = math.radians(10.0)  # [actuators] max_deflection_deg


def _flat(*vals):
    return tuple(np.array(v).ravel() for v in vals)


def test_hand_written_file_is_the_augmented_form(p5):
    """The file's blocks are (4.5) of (A_p, B_p, C_p, C_pz, D_pz) (Step 4.2)."""
    ref = augment_integral_error(p5.Ap, p5.Bp, p5.Cp, p5.Cpz, p5.Dpz)
    P = Plant.from_dict(p5.json)
    for key in ("A", "B", "C", "Bz", "Cz", "Dz"):
        assert np.array_equal(getattr(P, key), getattr(ref, key)), key


def test_build_plant_from_the_file(p5, linear_case):
    sc = load_scenario(linear_case())
    assert sc.tracked == ("z1", "z2")
    p = build_plant(sc)
    assert p.kind == "linear"
    assert p.state_names == ("x1", "x2", "x3")  # order 0: no actuator states
    assert (p.n_x, p.m, p.n_d) == (3, 2, 0)
    assert p.y_names == ("y1", "z1", "z2") and p.z_names == ("z1", "z2")
    assert p.u_names == ("u1", "u2") and p.z_index == (1, 2)
    assert p.output_is_angle == (True, False, False)
    assert np.array_equal(p.x0, np.zeros(3))
    assert np.array_equal(p.trim_deflections, np.zeros(2))
    assert p.eta_ref == pytest.approx(math.radians(3.0), abs=0)  # sched0: not scheduled
    assert p.meta["structure"]["theta_states"] == ["x1", "x3"]
    for key, M in (("A", p5.Ap), ("B", p5.Bp), ("Cy", p5.Cp), ("Cz", p5.Cpz), ("Dz", p5.Dpz)):
        assert np.array_equal(np.array(p.meta[key]), M), key
    p1 = build_plant(load_scenario(linear_case("p5o1", order=1)))
    assert p1.state_names == ("x1", "x2", "x3", "delta_0", "delta_1")
    p2 = build_plant(load_scenario(linear_case("p5o2", order=2)))
    assert p2.state_names[3:] == ("delta_0", "delta_1", "delta_dot_0", "delta_dot_1")


def test_xp_dynamics_and_uncertainty_injection(p5, linear_case):
    """Order 0: ``x_p' = A_p x_p + B_p Lambda* (sat(u) + Theta*^T x_p)``, rate 0."""
    p = build_plant(load_scenario(linear_case()))
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = rng.normal(size=3) * 0.1
        u = rng.uniform(-0.9, 0.9, size=2) * LIM
        xdot, rate = _flat(*p.f(x, u, np.zeros(0)))
        s = p5.Lambda @ (u + p5.ThetaT @ x)
        assert xdot == pytest.approx(p5.Ap @ x + p5.Bp @ s, rel=1e-13, abs=1e-15)
        assert rate.tolist() == [0.0, 0.0]
    x = np.array([0.01, -0.02, 0.03])
    u = np.array([0.5, -0.05])  # first channel beyond 10 deg: saturated
    xdot, _ = _flat(*p.f(x, u, np.zeros(0)))
    s = p5.Lambda @ (np.array([LIM, -0.05]) + p5.ThetaT @ x)
    assert xdot == pytest.approx(p5.Ap @ x + p5.Bp @ s, rel=1e-13, abs=1e-15)


def test_measurements_envelope_and_schedule(p5, linear_case):
    """Order 1: ``y = [C_p x_p; C_pz x_p + D_pz Lambda* (delta + Theta*^T x_p)]``, the
    envelope quantities are ``offset + x`` of the ``[envelope]`` states, the actuator is
    ``delta' = (u - delta) / tau``."""
    p = build_plant(load_scenario(linear_case("p5o1", order=1)))
    x = np.array([0.02, -0.01, 0.04, 0.03, -0.05])  # x_p, delta
    y, env, surf, sched = _flat(*p.g(x, np.zeros(0)))
    xp, delta = x[:3], x[3:]
    s = p5.Lambda @ (delta + p5.ThetaT @ xp)
    assert y == pytest.approx(np.r_[p5.Cp @ xp, p5.Cpz @ xp + p5.Dpz @ s], rel=1e-13, abs=1e-15)
    assert surf == pytest.approx(s, rel=1e-13, abs=1e-15)
    assert env == pytest.approx([math.radians(5.0) + 0.02, 0.04], abs=1e-15)
    assert sched == pytest.approx([math.radians(3.0)], abs=0)
    u = np.array([0.1, -0.1])
    xdot, rate = _flat(*p.f(x, u, np.zeros(0)))
    assert xdot[:3] == pytest.approx(p5.Ap @ xp + p5.Bp @ s, rel=1e-13, abs=1e-15)
    assert xdot[3:] == pytest.approx((u - delta) / 0.25, rel=1e-13)
    assert rate == pytest.approx(xdot[3:], abs=0)


def test_envelope_table_and_divergence(p5, linear_case, zero_factory):
    p = build_plant(load_scenario(linear_case()))
    env = p.model.envelope
    assert env.names == ("x1", "x3") and env.units == ("deg", "")
    assert env.lo == pytest.approx((math.radians(-10.0), -1.0))
    assert env.hi == pytest.approx((math.radians(20.0), 1.0))
    assert env.violation([math.radians(25.0), 0.0]) == "x1 = 25 deg outside [-10, 20] deg"
    assert env.violation([0.0, 0.5]) == ""
    assert env.violation([0.0, 1.5]).startswith("|x3| = 1.5 ")
    # the loop stops before the first step when the initial state is outside
    sc = load_scenario(linear_case())
    x0 = np.array([math.radians(16.0), 0.0, 0.0])  # 5 + 16 = 21 deg > 20 deg
    res = simulate(sc, zero_factory(p), plant=p, x0=x0)
    assert res.diverged and res.t_diverged == 0.0
    assert res.reason == "x1 = 21 deg outside [-10, 20] deg"
    # ... and when the state leaves it (x1 driven by u1 through Lambda*)
    no_env = p5.toml.replace("x3 = [-1.0, 1.0]\n", "")
    assert "x3" not in build_plant(load_scenario(linear_case("noenv", toml=no_env))).model \
        .envelope.names


def test_plant_run_is_the_linear_ode(p5, linear_case):
    """A run with a constant command is the file's linear ODE (matrix exponential), and the
    measurements of the order-0 plant see that command through the D term."""
    import casadi as ca
    from vfa.controller.runtime.law import LawSymbols
    from vfa.model.layout import Layout

    sc = load_scenario(linear_case())
    p = build_plant(sc)
    u0 = np.array([0.05, -0.3])  # second channel saturates at -10 deg
    sym = LawSymbols(Layout.of([("c", 2)]), 3, 2)
    law = sym.law("const", {"c": ca.SX.zeros(2, 1)}, sym.part("c"), xc0=u0,
                  names=p.y_names, z_names=p.z_names, u_names=p.u_names)
    res = simulate(sc, law, plant=p, t_final=1.0)
    us = np.array([0.05, -LIM])
    Acl = p5.Ap + p5.Bp @ p5.Lambda @ p5.ThetaT
    b = p5.Bp @ p5.Lambda @ us
    M = sla.expm(np.block([[Acl, b[:, None]], [np.zeros((1, 4))]]) * 1.0)
    assert res.x[-1] == pytest.approx(M[:3, 3], rel=1e-9, abs=1e-12)
    s = (p5.Lambda @ (us[:, None] + p5.ThetaT @ res.x.T)).T
    y_want = np.column_stack([res.x @ p5.Cp.T, res.x @ p5.Cpz.T + s @ p5.Dpz.T])
    assert res.y == pytest.approx(y_want, rel=1e-12, abs=1e-15)
    assert res.z == pytest.approx(res.y[:, 1:], abs=0)  # no noise
    assert res.surf == pytest.approx(s, rel=1e-12, abs=1e-15)
    assert res.u == pytest.approx(np.tile(u0, (res.t.size, 1)), abs=0)


def test_order_0_delta_is_the_saturated_command(linear_case):
    import casadi as ca
    from vfa.controller.runtime.law import LawSymbols
    from vfa.model.layout import Layout

    sc = load_scenario(linear_case())
    p = build_plant(sc)
    sym = LawSymbols(Layout.of([("c", 2)]), 3, 2)
    law = sym.law("const", {"c": ca.SX.zeros(2, 1)}, sym.part("c"), xc0=[0.05, -0.3],
                  names=p.y_names, z_names=p.z_names, u_names=p.u_names)
    res = simulate(sc, law, plant=p, t_final=0.1)
    assert res.delta == pytest.approx(np.tile([0.05, -LIM], (res.t.size, 1)), abs=1e-15)


def test_output_sine_units_follow_angle_outputs(linear_case, zero_factory):
    """The ``deg`` unit of a sinusoid scales the angle outputs (``y1``) only."""
    sc = load_scenario(linear_case())
    sc = sc.replace(sine=SineSpec(amplitude=0.2, frequency_rad_s=2.0, inputs=False,
                                  outputs=True, unit="deg"))
    p = build_plant(sc)
    res = simulate(sc, zero_factory(p), plant=p)
    w = 0.2 * np.sin(2.0 * res.t)
    assert res.y[:, 0] == pytest.approx(math.radians(1.0) * w, abs=1e-15)
    assert res.y[:, 1] == pytest.approx(w, abs=1e-15)
    assert res.y[:, 2] == pytest.approx(w, abs=1e-15)
    assert np.abs(res.x).max() == 0.0  # u = 0, x0 = 0: the plant stays at rest


# ------------------------------------------------------------------------------ refusals
def _mutated(p5, change):
    d = copy.deepcopy(p5.json)
    change(d)
    return d


@pytest.mark.parametrize(
    ("name", "change", "match"),
    [
        ("nobz", lambda d: d.pop("Bz"),
         r"nobz.json: the PLANT.json must be in the augmented form \(4.4\)/\(4.5\) with Bz "
         r"and Cz"),
        ("aw", lambda d: d["A"][0].__setitem__(3, 1.0),
         r"aw.json: the last d = 2 states must be the integral errors w_z"),
        ("cw", lambda d: d["C"][1].__setitem__(3, 2.0),
         r"the last d = 2 states must be the integral errors .*C = \[\[C_p, 0\], \[0, I\]\]"),
        ("bz", lambda d: d["Bz"][3].__setitem__(0, 1.0),
         r"the last d = 2 states must be the integral errors .*Bz = \[0; -I\]"),
    ],
)
def test_file_not_in_the_augmented_form_is_refused(p5, linear_case, name, change, match):
    sc = load_scenario(linear_case(name, plant=_mutated(p5, change)))
    with pytest.raises(ScenarioError, match=match):
        build_plant(sc)


def test_file_without_cz_is_a_scenario_error_naming_the_file(p5, linear_case):
    d = _mutated(p5, lambda d: (d.pop("Cz"), d.pop("Dz")))
    with pytest.raises(ScenarioError, match=r"nocz.json"):
        build_plant(load_scenario(linear_case("nocz", plant=d)))


@pytest.mark.parametrize(
    "change",
    [lambda d: d["C"][0].__setitem__(3, 1.0), lambda d: d["C"][1].__setitem__(0, 1.0),
     lambda d: d["A"][3].__setitem__(0, 5.0), lambda d: d["B"][3].__setitem__(1, 5.0)],
    ids=["Cp_reads_w", "w_reads_xp", "A_row_not_Cz", "B_row_not_Dz"],
)
def test_file_with_inconsistent_blocks_is_refused(p5, linear_case, change, request):
    name = request.node.callspec.id
    sc = load_scenario(linear_case(name, plant=_mutated(p5, change)))
    with pytest.raises(ScenarioError, match="augmented form|integral errors"):
        build_plant(sc)


@pytest.mark.parametrize(
    ("name", "edit", "match"),
    [
        ("offs", ("x2 = 0.5", "nope = 0.5"),
         r"\[plant\].offsets: 'nope' is not a simulated plant state"),
        ("th23", ("Theta = [[0.1, -0.2], [0.3, 0.4]]",
                  "Theta = [[0.1, -0.2, 1.0], [0.3, 0.4, 1.0]]"),
         r"\[uncertainty\].Theta must be 2 x 2 \(inputs x Theta_states \['x1', 'x3'\]\), "
         r"got \(2, 3\)"),
        ("th22", ('Theta_states = ["x1", "x3"]', ""),  # default: every x_p state
         r"\[uncertainty\].Theta must be 2 x 3 \(inputs x Theta_states \['x1', 'x2', 'x3'\]\)"
         r", got \(2, 2\)"),
        ("lam", ("Lambda = [[0.8, 0.1], [0.0, 0.6]]", "Lambda = [[0.8, 0.1, 0.0]]"),
         r"\[uncertainty\].Lambda must be 2 x 2, got \(1, 3\)"),
        ("angle", ('angle_outputs = ["y1"]', 'angle_outputs = ["w_z1"]'),
         r"\[plant\].angle_outputs: 'w_z1' is not a measured output"),
        ("cmd", ("[commands.z2]\ninitial = 0.0\n", "[commands.z2]\n[commands.Az]\n"),
         r"\[commands\] has unknown channel 'Az'; the plant tracks \['z1', 'z2'\]"),
        ("gust", ("[commands.z1]", '[[gusts]]\nchannel = "w_g"\nduration = 1.0\n'
                                   "[commands.z1]"), "gusts need the nonlinear plant"),
    ],
)
def test_scenario_that_does_not_fit_the_file_is_refused(p5, linear_case, name, edit, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario(linear_case(name, toml=p5.toml.replace(*edit)))


@pytest.mark.parametrize(
    ("name", "edit", "match"),
    [
        ("thw", ('Theta_states = ["x1", "x3"]', 'Theta_states = ["x1", "w_z1"]'),
         r"\[uncertainty\].Theta_states \['w_z1'\] are not plant states \['x1', 'x2', 'x3'\]"),
        ("envw", ("x3 = [-1.0, 1.0]", "w_z1 = [-1.0, 1.0]"),
         r"\[envelope\].w_z1: 'w_z1' is not a simulated plant state \['x1', 'x2', 'x3'\]"),
    ],
)
def test_names_that_are_not_simulated_states_are_refused(p5, linear_case, name, edit, match):
    """Refused when the scenario is loaded (envelope) or the plant is built (Theta states)."""
    with pytest.raises(ValueError, match=match):
        build_plant(load_scenario(linear_case(name, toml=p5.toml.replace(*edit))))
