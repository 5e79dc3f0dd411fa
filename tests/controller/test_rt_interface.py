"""The run-time controller interface: layout, purity, feedthrough, names, factory, scheduling."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from vfa.controller.rd_general import design_rd
from vfa.controller.runtime import KINDS, Controller, integrator_counts, make_controller
from vfa.controller.runtime.gains import FixedMatrices, ScheduledMatrices, law_matrices_from_record
from vfa.controller.runtime.interface import check_layout
from vfa.controller.spr import design_spr
from vfa.controller.vfa_plant import corrected_5_31, corrected_6_89, thesis_2_12, vfa_design_plant


@pytest.fixture(scope="module")
def records():
    rd1 = design_spr(vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="none"))
    return {"baseline": rd1, "rd1": rd1, "rd2": design_rd(corrected_5_31(), 2),
            "rd3": design_rd(corrected_6_89(), 3)}


def _random_state(c, rng):
    return c.initial_state() + 0.1 * rng.normal(size=c.n_xc)


@pytest.mark.parametrize("kind", KINDS)
def test_layout_names_and_counts(records, kind):
    c = make_controller(kind, records[kind])
    assert isinstance(c, Controller)
    check_layout(c.layout, c.n_xc)
    for k, sl in c.layout.items():
        assert sl.stop - sl.start == int(np.prod(c.shapes[k]))
    cnt = integrator_counts(c)
    assert cnt["total"] == c.n_xc == c.initial_state().size
    assert c.y_names == ("q", "eta", "Az")
    assert c.z_names == ("eta", "Az")
    assert c.u_names == ("u_e", "u_a")
    assert c.feedthrough == (kind in ("rd2", "rd3"))


@pytest.mark.parametrize("kind", KINDS)
def test_pure_functions_and_feedthrough(records, kind):
    """derivative/output are pure (same args -> same result, xc untouched); output depends on
    y exactly when feedthrough is declared; output == evaluate()[0]."""
    c = make_controller(kind, records[kind])
    rng = np.random.default_rng(1)
    xc = _random_state(c, rng)
    xc_copy = xc.copy()
    y, z = rng.normal(size=3), rng.normal(size=2)
    d1 = c.derivative(0.3, xc, y, z, 0.18)
    d2 = c.derivative(0.3, xc, y, z, 0.18)
    u1 = c.output(0.3, xc, y, z, 0.18)
    assert np.array_equal(d1, d2) and np.array_equal(xc, xc_copy)
    assert np.array_equal(u1, c.evaluate(0.3, xc, y, z, 0.18)[0])
    assert d1.shape == (c.n_xc,) and u1.shape == (2,)
    u2 = c.output(0.3, xc, y + 1.0, z, 0.18)
    if c.feedthrough:
        assert np.abs(u2 - u1).max() > 1e-8
    else:
        assert np.array_equal(u1, u2)
        assert np.array_equal(u1, c.output(0.3, xc, None, z, 0.18))
    # the adaptive parameters are a view of the state
    p = c.adaptive_parameters(xc)
    assert (p.size == 0) == (kind == "baseline")


def test_factory_errors(records):
    with pytest.raises(ValueError, match="unknown controller kind"):
        make_controller("rd4", records["rd1"])
    with pytest.raises(ValueError, match="unknown rd1 option"):
        make_controller("rd1", records["rd1"], gamma=1.0)
    with pytest.raises(ValueError, match="coefficients"):
        make_controller("rd2", records["rd1"])
    with pytest.raises(ValueError, match="sigma"):
        make_controller("rd3", records["rd3"], sigma=-1.0)


def test_gain_scheduling_interpolates_design_points(records):
    """At a breakpoint the scheduled controller equals the fixed one; in between it equals a
    fixed controller built from entry-wise interpolated matrices; outside it is clamped."""
    M0 = law_matrices_from_record(records["rd2"])
    M1 = replace(M0, K=2.0 * M0.K, L=0.5 * M0.L, A=M0.A * 1.1 * (M0.A != 0) * 1.0)
    etas = (np.deg2rad(10.0), np.deg2rad(12.0))
    sch = make_controller("rd2", ScheduledMatrices(etas, (M0, M1)), gamma_omega=1.0)
    assert sch.name == "rd2+sched"
    rng = np.random.default_rng(4)
    xc, y, z = _random_state(sch, rng), rng.normal(size=3), rng.normal(size=2)
    w = 0.3
    Mw = replace(M0, A=(1 - w) * M0.A + w * M1.A, K=(1 - w) * M0.K + w * M1.K,
                 L=(1 - w) * M0.L + w * M1.L)
    for eta, M in ((etas[0], M0), (etas[1], M1), (etas[0] + w * (etas[1] - etas[0]), Mw),
                   (np.deg2rad(20.0), M1), (0.0, M0)):
        fixed = make_controller("rd2", FixedMatrices(M), gamma_omega=1.0)
        a = sch.evaluate(0.0, xc, y, z, eta)
        b = fixed.evaluate(0.0, xc, y, z, eta)
        np.testing.assert_allclose(a[0], b[0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(a[1], b[1], rtol=1e-12, atol=1e-12)
    # a fixed-gain controller ignores the scheduling variable
    fx = make_controller("rd2", M0, gamma_omega=1.0)
    np.testing.assert_array_equal(fx.derivative(0, xc, y, z, 0.0), fx.derivative(0, xc, y, z, 1.0))


def test_schedule_from_pairs_and_dicts(records):
    rec = records["rd1"]
    c_pairs = make_controller("rd1", [(0.2, rec), (0.1, rec.to_dict())])
    c_fix = make_controller("rd1", rec)
    rng = np.random.default_rng(5)
    xc, y, z = _random_state(c_fix, rng), rng.normal(size=3), rng.normal(size=2)
    np.testing.assert_allclose(c_pairs.derivative(0, xc, y, z, 0.15),
                               c_fix.derivative(0, xc, y, z, 0.15), rtol=1e-12, atol=1e-12)


def test_sigma_modification_leaks_parameters(records):
    """(6.92): with e_y = 0 the first-order parameters decay as exp(-sigma t)."""
    c = make_controller("rd3", records["rd3"], sigma=0.5)
    s = c.unpack(c.initial_state())
    xc = c.pack({**s})
    y = np.zeros(3)
    d = c.unpack(c.derivative(0.0, xc, y, np.zeros(2), 0.17))
    np.testing.assert_allclose(d["Omega_p"], -0.5 * s["Omega_p"])
    np.testing.assert_allclose(d["Phi_p"], -0.5 * s["Phi_p"])
    c0 = make_controller("rd3", records["rd3"])
    d0 = c0.unpack(c0.derivative(0.0, xc, y, np.zeros(2), 0.17))
    assert np.all(d0["Omega_p"] == 0)
