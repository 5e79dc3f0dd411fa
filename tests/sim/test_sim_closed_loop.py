"""The symbolic closed loop (``vfa.sim.loop.closed_loop``): the algebraic-loop refusal, the
evaluation order of laws with and without feedthrough, the wiring checks, the layouts.

Plant: the hand-written linear PLANT.json plant of tests/sim/conftest.py (tracked outputs
with a D term ``z = C_pz x_p + D_pz s``)."""

from __future__ import annotations

import copy

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sla
from vfa.controller.runtime.law import LawSymbols
from vfa.model.layout import Layout
from vfa.sim.loop.closed_loop import AlgebraicLoopError, closed_loop
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario

K_FT = np.array([[0.4, 0.1, 0.0], [0.0, 0.2, -0.3]])  # u = -K_FT y


def feedthrough_law(plant, feedthrough=True, name="ft"):
    """Static output feedback ``u = -K_FT y`` (one dummy state held at zero)."""
    sym = LawSymbols(Layout.of([("dummy", 1)]), len(plant.y_names), len(plant.z_names))
    u = -ca.mtimes(ca.DM(K_FT), sym.y)
    return sym.law(name, {"dummy": ca.SX.zeros(1, 1)}, u, xc0=np.zeros(1),
                   names=plant.y_names, z_names=plant.z_names, u_names=plant.u_names,
                   feedthrough=feedthrough)


def test_feedthrough_law_with_order_0_and_d_term_is_refused(linear_case):
    p = build_plant(load_scenario(linear_case()))
    law = feedthrough_law(p)
    assert law.feedthrough
    with pytest.raises(AlgebraicLoopError, match=r"law 'ft' has feedthrough \(u depends on "
                                                 r"y\) and the measurements depend on u "
                                                 r"directly \(actuator order 0 with a D term\)"):
        closed_loop(p.model, law)
    assert issubclass(AlgebraicLoopError, ValueError)


def test_feedthrough_law_is_accepted_with_actuator_dynamics(linear_case):
    p = build_plant(load_scenario(linear_case("p5o1", order=1)))
    cl = closed_loop(p.model, feedthrough_law(p))
    assert cl.state_layout.names == ("x", "xa", "xc")


def test_feedthrough_law_without_d_term_is_the_static_feedback_loop(p5, linear_case):
    """Order 0 and D_pz = 0: no algebraic loop; the run is the ODE
    ``x' = (A + B Lambda* (Theta*^T - K_FT C)) x`` with ``C = [C_p; C_pz]``."""
    plant = copy.deepcopy(p5.json)
    plant["Dz"] = [[0.0, 0.0], [0.0, 0.0]]
    plant["B"][3:] = [[0.0, 0.0], [0.0, 0.0]]
    toml = p5.toml.replace("max_deflection_deg = 10.0\n", "")  # no saturation: linear loop
    sc = load_scenario(linear_case("nod", plant=plant, toml=toml))
    p = build_plant(sc)
    x0 = np.array([0.1, -0.05, 0.2])
    res = simulate(sc, feedthrough_law(p), plant=p, x0=np.r_[x0, 0.0])
    C = np.vstack([p5.Cp, p5.Cpz])
    Acl = p5.Ap + p5.Bp @ p5.Lambda @ (p5.ThetaT - K_FT @ C)
    assert res.x[-1] == pytest.approx(sla.expm(Acl * sc.t_final) @ x0, rel=1e-9, abs=1e-12)
    assert res.u == pytest.approx(-res.y @ K_FT.T, rel=1e-12, abs=1e-15)


def test_law_without_feedthrough_is_evaluated_before_the_measurements(p5, linear_case):
    """Order 0 with the D term and a strictly proper law (u = -k xc, xc' = y1): the
    measurements see the law's u of the same stage."""
    sc = load_scenario(linear_case())
    p = build_plant(sc)
    sym = LawSymbols(Layout.of([("xi", 1)]), 3, 2)
    xi = sym.part("xi")
    law = sym.law("sp", {"xi": sym.y[:1] + 0.1}, ca.vertcat(-2.0 * xi, 3.0 * xi), xc0=[0.01],
                  names=p.y_names, z_names=p.z_names, u_names=p.u_names)
    cl = closed_loop(p.model, law)
    res = simulate(sc, law, plant=p)
    xc = res.xc_final
    assert xc[0] > 0.01  # the state integrated y1 + 0.1
    lay = cl.state_layout
    X = np.r_[res.x_final, res.xc_final]
    assert lay.size == X.size and lay.slice("xc") == slice(3, 4)
    u = np.array([-2.0 * xc[0], 3.0 * xc[0]])
    us = np.clip(u, -np.radians(10.0), np.radians(10.0))
    s = p5.Lambda @ (us + p5.ThetaT @ res.x_final)
    assert res.u[-1] == pytest.approx(u, rel=1e-14)
    assert res.y[-1] == pytest.approx(np.r_[p5.Cp @ res.x_final, p5.Cpz @ res.x_final
                                            + p5.Dpz @ s], rel=1e-12, abs=1e-15)


def test_undeclared_feedthrough_is_refused(linear_case):
    p = build_plant(load_scenario(linear_case("p5o1", order=1)))
    with pytest.raises(ValueError, match="declares no feedthrough but its u depends on y"):
        closed_loop(p.model, feedthrough_law(p, feedthrough=False, name="liar"))


def test_law_and_plant_signals_must_match(linear_case):
    p = build_plant(load_scenario(linear_case()))
    sym = LawSymbols(Layout.of([("xi", 1)]), 2, 1)
    law = sym.law("small", {"xi": sym.y[:1]}, ca.vertcat(sym.part("xi"), 0.0), xc0=[0.0],
                  names=("y1", "z1"), z_names=("z1",), u_names=p.u_names)
    with pytest.raises(ValueError, match=r"law 'small' has y_names = \('y1', 'z1'\), the "
                                         r"plant provides \('y1', 'z1', 'z2'\)"):
        closed_loop(p.model, law)


def test_layout_json_names_every_vector(linear_case, lqg_factory):
    sc = load_scenario(linear_case("p5o1", order=1))
    p = build_plant(sc)
    law = lqg_factory(p).law
    cl = closed_loop(p.model, law)
    lay = cl.layout_json()
    assert set(lay) == {"X", "r", "n", "p", "log", "xc"}
    assert [b[0] for b in lay["X"]] == ["x", "xa", "xc"]
    assert [b[0] for b in lay["r"]] == ["z_cmd", "sine_in", "sine_out", "gust"]
    assert [b[0] for b in lay["log"]] == ["X", "y", "z", "u", "delta", "delta_rate", "surf",
                                          "sched", "env"]
    assert [b[0] for b in lay["xc"]] == ["w_z", "x_m"]
    assert cl.structure()["law"] == "lqg"
    assert cl.step.name_in() == ["X", "r0", "rh", "r1", "n", "p", "h"]
