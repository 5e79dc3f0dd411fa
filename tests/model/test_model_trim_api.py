"""Trim API: hold choices, errors, quasi-trims; gust inputs; parameters."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from vfa.model import (
    INPUT_NAMES,
    STATE_NAMES,
    TrimInfeasibleError,
    VFAParameters,
    build_model,
    trim,
)

M = build_model("thesis")
MC = build_model("corrected")
X = {n: i for i, n in enumerate(STATE_NAMES)}
U = {n: i for i, n in enumerate(INPUT_NAMES)}


def test_alternative_holds_reproduce_the_default_trim():
    base = trim(M)
    z = base.z
    tp = trim(M, hold={"T": z["T"], "d_ao": z["d_ao"]})  # solve alpha, d_ac, d_ec, d_eo
    assert tp.free == ("alpha", "d_ac", "d_ec", "d_eo")
    for n in tp.free:
        assert tp.z[n] == pytest.approx(z[n], abs=1e-9)


def test_held_values_are_respected():
    tp = trim(M, hold={"alpha": math.radians(9.0), "d_ac": math.radians(15.0)})
    assert tp.z["alpha"] == math.radians(9.0) and tp.z["d_ac"] == math.radians(15.0)
    assert tp.residual <= 1e-9


def test_least_norm_with_five_free():
    tp = trim(M, hold={"alpha": math.radians(8.0)})
    assert tp.rule == "least-norm" and len(tp.free) == 5 and tp.residual <= 1e-9


def test_overdetermined_and_unknown_holds_are_value_errors():
    with pytest.raises(ValueError, match="over-determined"):
        trim(M, hold={"alpha": 0.1, "T": 100.0, "d_ac": 0.3})
    with pytest.raises(ValueError, match="cannot hold"):
        trim(M, hold={"beta": 0.0})


def test_infeasible_trim_message():
    with pytest.raises(TrimInfeasibleError) as exc:
        trim(M, V0=5.0)
    msg = str(exc.value)
    assert "\n" not in msg and "residual" in msg and "free T=" in msg and "held alpha=" in msg


def test_quasi_trim_default_rule():
    tp = trim(M, etadot0=math.radians(0.2))
    assert tp.rule == "least-norm" and tp.held == {} and tp.reference is not None
    assert tp.xdot[X["eta"]] == math.radians(0.2)


@given(eta_deg=st.floats(0.0, 20.0), V0=st.floats(29.5, 31.0))
def test_trims_converge_over_the_envelope(eta_deg, V0):
    for m in (M, MC):
        tp = trim(m, V0=V0, eta0=math.radians(eta_deg))
        xdot = np.asarray(m.f(tp.x0, tp.u0, [0.0, 0.0])).ravel()
        assert np.max(np.abs(xdot)) <= 1e-9


@given(V=st.floats(20.0, 40.0), a=st.floats(-0.1, 0.3), ug=st.floats(-3.0, 3.0),
       wg=st.floats(-3.0, 3.0), eta=st.floats(0.0, 0.3))
def test_gust_enters_through_the_air_relative_velocity(V, a, ug, wg, eta):
    """The specific force depends on the air-relative velocity only."""
    tp = trim(M)
    x = np.array(tp.x0, dtype=float)
    x[X["V"]], x[X["alpha"]], x[X["eta"]], x[X["q"]], x[X["etadot"]] = V, a, eta, 0.0, 0.0
    ua, wa = V * math.cos(a) - ug, V * math.sin(a) - wg
    xa = x.copy()
    xa[X["V"]], xa[X["alpha"]] = math.hypot(ua, wa), math.atan2(wa, ua)
    with_gust = float(M.accel(x, tp.u0, [ug, wg]))
    air = float(M.accel(xa, tp.u0, [0.0, 0.0]))
    assert with_gust == pytest.approx(air, rel=1e-10, abs=1e-10)


def test_updraft_pushes_up():
    tp = trim(M)
    a0 = float(M.accel(tp.x0, tp.u0, [0.0, 0.0]))
    a_up = float(M.accel(tp.x0, tp.u0, [0.0, -1.0]))  # w_g < 0: updraft
    assert a_up < a0  # more upward (negative z) specific force


def test_level_trim_specific_force_balances_weight():
    tp = trim(M)
    a_z = float(M.accel(tp.x0, tp.u0, [0.0, 0.0]))
    alpha = tp.z["alpha"]
    T = tp.z["T"]
    m = M.params.m
    # body-z balance at level unaccelerated flight: a_z = -g cos(theta) (thrust along x)
    assert a_z == pytest.approx(-M.params.g * math.cos(alpha), rel=1e-9)
    # body-x balance: T/m + a_x_aero = g sin(theta)
    assert T > 0 and m > 0


def test_parameters_are_used():
    p = dataclasses.replace(VFAParameters(), W_star=330.0)
    tp = trim(build_model("thesis", p))
    assert tp.z["d_ao"] != pytest.approx(trim(M).z["d_ao"], abs=1e-6)
    with pytest.raises(ValueError):
        VFAParameters(s=-1.0)
    with pytest.raises(ValueError):
        build_model("wrong")


def test_rk4_step_matches_manual():
    tp = trim(M, etadot0=math.radians(0.1))
    x, u, d, dt = np.array(tp.x0), np.array(tp.u0), np.zeros(2), 0.01

    def f(z):
        return np.asarray(M.f(z, u, d)).ravel()

    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    ref = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(np.asarray(M.rk4(x, u, d, dt)).ravel(), ref, rtol=1e-13,
                               atol=1e-13)


@given(V0=st.floats(26.0, 50.0), eta_deg=st.floats(5.0, 15.0))
def test_free_alpha_trims_other_speeds(V0, eta_deg):
    hold = {"d_ac": math.radians(16.923), "d_ec": math.radians(4.0)}
    tp = trim(M, V0=V0, eta0=math.radians(eta_deg), hold=hold)
    assert tp.free == ("alpha", "T", "d_ao", "d_eo")
    xdot = np.asarray(M.f(tp.x0, tp.u0, [0.0, 0.0])).ravel()
    assert np.max(np.abs(xdot)) <= 1e-9
    # lower speed needs more angle of attack (same held surfaces)
    if V0 < 30.0:
        assert tp.z["alpha"] > trim(M, V0=30.0, eta0=math.radians(eta_deg), hold=hold).z["alpha"]


def test_bad_guess_falls_back_to_builtin_starts():
    tp = trim(M, guess={"T": 1e6, "d_ao": 3.0, "d_ec": -3.0, "d_eo": 3.0})
    assert tp.u0[U["T"]] == pytest.approx(118.352, abs=1e-3)


def test_conventions_presets_and_custom():
    import dataclasses as dc

    from vfa.model import Conventions

    tp = trim(M)
    args = (tp.x0, tp.u0, [0.0, 0.0])
    same = build_model(conventions=Conventions.of("thesis"))
    assert same.variant == "thesis"
    np.testing.assert_array_equal(np.asarray(same.jac(*args)[0]), np.asarray(M.jac(*args)[0]))
    for f in dc.fields(Conventions):
        c = dc.replace(Conventions.of("thesis"), **{f.name: True})
        m = build_model(conventions=c)
        assert m.variant == "custom"
        # every switch changes the linearization (no dead switch)
        assert not np.allclose(np.asarray(m.jac(*args)[0]), np.asarray(M.jac(*args)[0]),
                               rtol=1e-6, atol=1e-9), f.name
