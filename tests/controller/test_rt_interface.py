"""The run-time law interface: layout, names, counts, purity, feedthrough, factory options,
gain scheduling (product laws of ``vfa.controller.runtime``)."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from oracles.adapter import rel_diff
from oracles.interface import check_layout
from vfa.controller.design.rd3 import design_rd3
from vfa.controller.design.rd_general import design_rd
from vfa.controller.design.spr import design_spr
from vfa.controller.plants.vfa_plant import (
    corrected_5_31,
    corrected_6_89,
    thesis_2_12,
    vfa_design_plant,
)
from vfa.controller.runtime import GainSchedule, Law, make_controller
from vfa.controller.runtime.gains import law_matrices_from_record

#: The thesis' kinds on the VFA design plants; the general rd-r kinds (rd4, rd5) on their own
#: plant families: tests/controller/test_rt_rdr.py.
KINDS = ("baseline", "rd1", "rd2", "rd3")


@pytest.fixture(scope="module")
def records():
    rd1 = design_spr(vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="none"))
    return {"baseline": rd1, "rd1": rd1, "rd2": design_rd(corrected_5_31(), 2),
            "rd3": design_rd3(corrected_6_89())}


def _random_state(c, rng):
    return c.initial_state() + 0.1 * rng.normal(size=c.n_xc)


def _close(a, b, tol=1e-12):
    """(u, xc_dot) pairs agree to ``tol`` relative to each array's max."""
    for x, y in zip(a, b, strict=True):
        assert rel_diff(x, y) <= tol, rel_diff(x, y)


@pytest.mark.parametrize("kind", KINDS)
def test_layout_names_and_counts(records, kind):
    c = make_controller(kind, records[kind])
    assert isinstance(c, Law) and c.kind == kind and c.name == kind and not c.scheduled
    slices = c.layout.slices()
    assert tuple(slices) == c.layout.names
    check_layout(slices, c.n_xc)                              # contiguous, covers 0..n_xc
    for k, sl in slices.items():
        assert sl.stop - sl.start == int(np.prod(c.shapes[k]))
    cnt = c.integrator_counts()             # held registers (rd3: g_Omega, g_Phi) are not
    held = c.layout.indices(c.held_components).size                        # integrators
    assert c.held_components == (("g_Omega", "g_Phi") if kind == "rd3" else ())
    assert cnt["total"] == c.n_xc - held and c.n_xc == c.initial_state().size == c.layout.size
    assert {k: v for k, v in cnt.items() if k != "total"} == {
        k: sl.stop - sl.start for k, sl in slices.items() if k not in c.held_components}
    assert c.y_names == ("q", "eta", "Az")
    assert c.z_names == ("eta", "Az")
    assert c.u_names == ("u_e", "u_a")
    assert c.feedthrough == (kind in ("rd2", "rd3"))
    # the rhs Function's signature matches the names and the layout
    assert c.rhs.name_in() == ["xc", "y", "zcmd", "sched"]
    assert c.rhs.name_out() == ["xc_dot", "u"]
    assert (c.rhs.size1_in(0), c.rhs.size1_in(1), c.rhs.size1_in(2)) == (c.n_xc, 3, 2)
    # pack/unpack are inverse; components are views of the state, matrices row-major
    xc = _random_state(c, np.random.default_rng(0))
    parts = c.unpack(xc)
    assert set(parts) == set(c.layout.names)
    np.testing.assert_array_equal(c.pack(parts), xc)
    for k, v in parts.items():
        assert v.shape == c.shapes[k]
        np.testing.assert_array_equal(v.reshape(-1), xc[slices[k]])
    # the parameter vector is the parameter components of the state, flattened (rd3: the
    # tuner outputs Omega = Omega' + D_1, Phi = Phi' + D_1)
    want = {"baseline": (), "rd1": ("Theta", "Lambda"), "rd2": ("Omega", "psi"),
            "rd3": (("Omega_p", "X1d_Omega"), ("Phi_p", "X1d_Phi"))}[kind]
    assert c.parameter_components == want
    p = c.adaptive_parameters(xc)
    value = {k if isinstance(k, str) else k[0]: parts[k] if isinstance(k, str)
             else parts[k[0]] + parts[k[1]] for k in want}
    np.testing.assert_array_equal(p, np.concatenate([v.ravel() for v in value.values()])
                                  if want else np.zeros(0))
    assert set(c.adaptive_components) <= set(c.layout.names)


@pytest.mark.parametrize("kind", KINDS)
def test_pure_functions_and_feedthrough(records, kind):
    """derivative/output are pure (same args -> same result, xc untouched, repeatable after a
    different call); output depends on y exactly when feedthrough is declared (numerically and
    structurally in the rhs Function); output == evaluate()[0]; results are copies."""
    c = make_controller(kind, records[kind])
    rng = np.random.default_rng(1)
    xc = _random_state(c, rng)
    xc_copy = xc.copy()
    y, z = rng.normal(size=3), rng.normal(size=2)
    d1 = c.derivative(xc, y, z, 0.18)
    u_other = c.output(xc + 1.0, -y, z, 0.3)                    # an unrelated call in between
    d2 = c.derivative(xc, y, z, 0.18)
    u1 = c.output(xc, y, z, 0.18)
    assert np.array_equal(d1, d2) and np.array_equal(xc, xc_copy)
    assert not np.array_equal(u1, u_other)
    ev = c.evaluate(xc, y, z, 0.18)
    assert np.array_equal(u1, ev[0]) and np.array_equal(d1, ev[1])
    assert d1.shape == (c.n_xc,) and u1.shape == (2,)
    ev[0][:] = 99.0                                             # results are copies
    assert np.array_equal(u1, c.output(xc, y, z, 0.18))
    u2 = c.output(xc, y + 1.0, z, 0.18)
    dep = c.rhs.sparsity_jac("y", "u").nnz() > 0
    assert dep == c.feedthrough
    if c.feedthrough:
        assert np.abs(u2 - u1).max() > 1e-8
    else:
        assert np.array_equal(u1, u2)
    # the adaptive parameters are a view of the state
    p = c.adaptive_parameters(xc)
    assert (p.size == 0) == (kind == "baseline")


def test_factory_errors_and_options(records):
    with pytest.raises(ValueError, match="unknown controller kind"):
        make_controller("rd9", records["rd1"])
    with pytest.raises(ValueError, match=r"unknown rd1 option\(s\) \['rhoo'\]; allowed: "):
        make_controller("rd1", records["rd1"], rhoo=9)
    with pytest.raises(ValueError, match="unknown rd3 option"):
        make_controller("rd3", records["rd3"], gamma_theta=1.0)   # an rd1 field
    with pytest.raises(ValueError, match="unknown baseline option"):
        make_controller("baseline", records["rd1"], gamma=1.0)
    with pytest.raises(ValueError, match="coefficients"):
        make_controller("rd2", records["rd1"])
    with pytest.raises(ValueError, match="sigma"):
        make_controller("rd3", records["rd3"], sigma=-1.0)
    with pytest.raises(ValueError, match="only defined for rd1"):
        make_controller("rd2", records["rd2"], projection=True)
    # gamma= sets every adaptation gain of the law, an explicit field wins
    c = make_controller("rd1", records["rd1"], gamma=1.5, gamma_lambda=0.2)
    assert (c.config.gamma_theta, c.config.gamma_lambda) == (1.5, 0.2)
    c = make_controller("rd3", records["rd3"], gamma=0.7, sigma=1e-3, mu_xi=0.5)
    assert (c.config.gamma_omega, c.config.gamma_phi, c.config.sigma) == (0.7, 0.7, 1e-3)
    # a given mu is taken; the other one is (6.84) of the design, scaled to this gamma
    ex = records["rd3"].extras
    assert c.options["mu_xi"] == 0.5
    assert c.options["mu_nu"] == pytest.approx(ex["mu_nu"] * 0.7 / ex["gamma"], rel=1e-15)
    with pytest.raises(ValueError, match=r"\(6.84\): the design has no mu_xi"):
        make_controller("rd3", design_rd(corrected_6_89(), 3))      # no tuner step (6.84)
    assert make_controller("rd3", design_rd(corrected_6_89(), 3), mu_xi=0.0,
                           mu_nu=0.0).held_components == ()
    # initial values are taken
    M = law_matrices_from_record(records["rd2"])
    om0 = np.arange(float((M.m + 2 * M.n) * M.m)).reshape(M.m + 2 * M.n, M.m)
    c = make_controller("rd2", records["rd2"], Omega0=om0)
    np.testing.assert_array_equal(c.unpack(c.initial_state())["Omega"], om0)


def _schedule_pair(records):
    M0 = law_matrices_from_record(records["rd2"])
    M1 = replace(M0, K=2.0 * M0.K, L=0.5 * M0.L, A=M0.A * 1.1,
                 coeffs=tuple(1.3 * np.asarray(M0.coeffs)))
    return M0, M1


def test_gain_schedule_numeric_at_interpolates(records):
    """GainSchedule.numeric_at: the design point at a grid value, entry-wise linear
    interpolation in between (every scheduled array, incl. the filter coefficients), clamped
    outside."""
    M0, M1 = _schedule_pair(records)
    etas = (np.deg2rad(10.0), np.deg2rad(12.0))
    S = GainSchedule(etas, (M0, M1))
    assert S.scheduled and not GainSchedule.fixed(M0).scheduled
    w = 0.3
    for eta, ref, wt in ((etas[0], M0, 0.0), (etas[1], M1, 1.0),
                         (etas[0] + w * (etas[1] - etas[0]), None, w),
                         (np.deg2rad(20.0), M1, 1.0), (0.0, M0, 0.0)):
        Mx = S.numeric_at(eta)
        for k in ("A", "B", "C", "Bz", "K", "L", "S", "Rinv"):
            want = (1 - wt) * getattr(M0, k) + wt * getattr(M1, k)
            assert rel_diff(getattr(Mx, k), want) <= 1e-14, k
            if ref is not None:
                np.testing.assert_array_equal(getattr(Mx, k), getattr(ref, k))
        want_c = (1 - wt) * np.asarray(M0.coeffs) + wt * np.asarray(M1.coeffs)
        assert rel_diff(Mx.coeffs, want_c) <= 1e-14
        assert (Mx.n, Mx.m, Mx.p, Mx.d, Mx.n_p) == (M0.n, M0.m, M0.p, M0.d, M0.n_p)


@pytest.mark.parametrize("kind", KINDS)
def test_gain_scheduling_equals_fixed_law_at_the_point(records, kind):
    """The scheduled law at eta equals the fixed-gain law of GainSchedule.numeric_at(eta)
    (at the grid points, in between, and clamped outside); the fixed law ignores eta."""
    rec = records[kind]
    M0 = law_matrices_from_record(rec)
    # scheduled filters, except for rd3 (its normalised tuner needs one pi(s); rd3 with
    # scheduled filters and mu = 0: test_rt_oracle_agreement)
    cf = np.asarray(M0.coeffs) * (1.0 if kind == "rd3" else 1.3)
    M1 = replace(M0, K=2.0 * M0.K, L=0.5 * M0.L, A=M0.A * 1.1, coeffs=tuple(cf))
    M2 = replace(M0, K=0.7 * M0.K, L=1.2 * M0.L)
    etas = (np.deg2rad(8.0), np.deg2rad(10.0), np.deg2rad(13.0))
    S = GainSchedule(etas, (M0, M1, M2))
    opts = {} if kind == "baseline" else {"gamma": 1.0}
    sch = make_controller(kind, S, **opts)
    assert sch.name == f"{kind}+sched" and sch.scheduled
    rng = np.random.default_rng(4)
    xc, y, z = _random_state(sch, rng), rng.normal(size=3), rng.normal(size=2)
    for eta in (*etas, np.deg2rad(9.3), np.deg2rad(11.1), np.deg2rad(20.0), 0.0):
        fixed = make_controller(kind, S.numeric_at(eta), **opts)
        assert not fixed.scheduled
        _close(sch.evaluate(xc, y, z, eta), fixed.evaluate(xc, y, z, eta))
        _close(fixed.evaluate(xc, y, z, eta), fixed.evaluate(xc, y, z, eta + 0.5), tol=0.0)
    for eta, M in ((etas[0], M0), (etas[1], M1), (etas[2], M2), (1.0, M2), (-1.0, M0)):
        _close(sch.evaluate(xc, y, z, eta), make_controller(kind, M, **opts).evaluate(
            xc, y, z, eta))


def test_schedule_from_pairs_and_dicts(records):
    rec = records["rd1"]
    c_pairs = make_controller("rd1", [(0.2, rec), (0.1, rec.to_dict())])
    assert c_pairs.scheduled
    c_fix = make_controller("rd1", rec)
    rng = np.random.default_rng(5)
    xc, y, z = _random_state(c_fix, rng), rng.normal(size=3), rng.normal(size=2)
    for eta in (0.05, 0.15, 0.3):
        _close(c_pairs.evaluate(xc, y, z, eta), c_fix.evaluate(xc, y, z, eta))


def test_sigma_modification_leaks_parameters(records):
    """(6.92): with e_y = 0 the first-order parameters decay as exp(-sigma t)."""
    c = make_controller("rd3", records["rd3"], sigma=0.5)
    s = c.unpack(c.initial_state())
    xc = c.pack({**s})
    y = np.zeros(3)
    d = c.unpack(c.derivative(xc, y, np.zeros(2), 0.17))
    np.testing.assert_allclose(d["Omega_p"], -0.5 * s["Omega_p"])
    np.testing.assert_allclose(d["Phi_p"], -0.5 * s["Phi_p"])
    c0 = make_controller("rd3", records["rd3"])
    d0 = c0.unpack(c0.derivative(xc, y, np.zeros(2), 0.17))
    assert np.all(d0["Omega_p"] == 0)


def test_rhs_is_a_casadi_function_of_its_inputs_only(records):
    """The law is a pure CasADi Function: no free symbols; evaluating it symbolically gives
    the same numbers as Law.evaluate."""
    c = make_controller("rd2", records["rd2"], gamma=0.5)
    assert not c.rhs.has_free()
    rng = np.random.default_rng(6)
    xc, y, z = _random_state(c, rng), rng.normal(size=3), rng.normal(size=2)
    xd, u = c.rhs(xc, y, z, 0.2)
    _close(c.evaluate(xc, y, z, 0.2), (np.array(u).ravel(), np.array(xd).ravel()), tol=1e-15)
    assert isinstance(xd, ca.DM)
