"""The N-panel model: exact Jacobians vs finite differences, mass matrix, mirror symmetry,
trim refusals (small N: 7 panels, 28 states)."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from vfa.model.flex import (
    FlexParameters,
    build_flex_model,
    linearize_point,
    standard_groups,
    trim_flex,
    vulture_parameters,
)
from vfa.model.trim import TrimInfeasibleError

P7 = vulture_parameters(7)
M7 = build_flex_model(P7)
GROUPS = standard_groups(M7.layout)
TRIM7 = trim_flex(M7, 34.6, 66000.0, groups=GROUPS, free=("alpha", "T", "de"))


#: Central-difference steps (relative): the round-off of a difference is ~eps |f| / h, with
#: |f| up to 1e3 off trim while the input-rate/acceleration terms are ~1e-6 (and f is affine
#: in ud, udd, so large steps cost no truncation error).
STEP = {"x": 1e-5, "u": 1e-5, "ud": 1e-3, "udd": 1e-2, "d": 1e-4}


def _fd_columns(fun, base: np.ndarray, steps: np.ndarray) -> np.ndarray:
    cols = []
    for j, h in enumerate(steps):
        e = np.zeros_like(base)
        e[j] = h
        cols.append((fun(base + e) - fun(base - e)) / (2 * h))
    return np.array(cols).T


def _agree(J: np.ndarray, F: np.ndarray, steps: np.ndarray) -> bool:
    """1e-6 relative per entry, or 1e-6 of the row's largest step-scaled entry: central
    differences resolve ~(eps |f| / h + h^2 |f'''|) (see STEP),
    so a small entry next to large ones in its row is compared at that level (rows of
    round-off zeros, ~1e-20, at 1e-10 of the matrix's largest scaled entry)."""
    err = np.abs(J - F) * steps
    scaled = np.abs(J * steps)
    row = scaled.max(axis=1, keepdims=True)
    return bool(((err <= 1e-6 * scaled) | (err <= 1e-6 * row + 1e-10 * scaled.max())).all())


def _off_trim(model, x0, u0, rng):
    x = x0 + rng.normal(size=model.n_x) * 0.02 * np.where(np.arange(model.n_x) == 0, 30, 1)
    u = u0 + rng.normal(size=model.n_u) * 0.02
    return x, u, rng.normal(size=model.n_u) * 0.1, rng.normal(size=model.n_u), rng.normal(size=3)


def _check_point(model, x, u, ud, udd, d, tau0):
    lin = linearize_point(model, x, u, ud, udd, d, tau0)
    args = {"x": x, "u": u, "ud": ud, "udd": udd, "d": d}
    for name, B in (("x", lin.A), ("u", lin.B0), ("ud", lin.B1), ("udd", lin.B2), ("d", lin.Bd)):
        base = args[name]
        steps = STEP[name] * np.maximum(1.0, np.abs(base))

        def f(v, name=name):
            return model.xdot(**{**args, name: v}, tau0=tau0)
        assert _agree(B, _fd_columns(f, base, steps), steps), name
    sens = model.sensor_names
    for name, D in (("x", lin.C), ("u", lin.D0), ("udd", lin.D2)):
        base = args[name]
        steps = STEP[name] * np.maximum(1.0, np.abs(base))

        def y(v, name=name):
            a = {**args, name: v}
            acc, J = model.accelerations(*model.args(**a, tau0=tau0))
            return J.values["sensors"]
        assert _agree(D, _fd_columns(y, base, steps), steps), (name, sens[:3])


def test_jacobians_match_central_differences_at_and_off_trim():
    rng = np.random.default_rng(3)
    z = np.zeros(M7.n_u)
    _check_point(M7, TRIM7.x0, TRIM7.u0, z, z, np.zeros(3), TRIM7.tau0)
    _check_point(M7, *_off_trim(M7, TRIM7.x0, TRIM7.u0, rng), TRIM7.tau0)


@settings(max_examples=4)
@given(k=st.floats(200.0, 5e4), c=st.floats(1.0, 500.0), fin=st.floats(0.0, 10.0),
       tail_v=st.sampled_from(("panel", "tail")), axis=st.sampled_from(("body", "panel")),
       seed=st.integers(0, 100))
def test_jacobians_property_random_aircraft(k, c, fin, tail_v, axis, seed):
    p = dataclasses.replace(P7, hinge_stiffness=k, hinge_damping=c, fin_area=fin,
                            tail_velocity=tail_v, wing_moment_axis=axis,
                            engine_offset=(1.5, 0.5), ailerons=(-1, 1))
    m = build_flex_model(p)
    rng = np.random.default_rng(seed)
    u0 = np.concatenate([np.full(len(p.engines), 1.5), np.zeros(m.n_u - len(p.engines))])
    _check_point(m, *_off_trim(m, TRIM7.x0, u0, rng), rng.normal(size=m.n_h))


def test_mass_matrix_is_symmetric_positive_definite():
    rng = np.random.default_rng(0)
    x, u, ud, udd, d = _off_trim(M7, TRIM7.x0, TRIM7.u0, rng)
    _, J = M7.accelerations(*M7.args(x, u, ud, udd, d, TRIM7.tau0))
    assert np.abs(J.M - J.M.T).max() <= 1e-12 * np.abs(J.M).max()
    assert np.linalg.eigvalsh(0.5 * (J.M + J.M.T)).min() > 0


def _mirror(model) -> np.ndarray:
    """State map of the left-right mirror: lateral states change sign, hinges swap sides."""
    n = model.n_x
    P = np.zeros((n, n))
    for i, name in enumerate(model.state_names):
        if name in ("beta", "p", "r", "phi", "psi", "y_E"):
            P[i, i] = -1.0
        elif name.startswith(("eta_", "etadot_")):
            pre, lab = name.rsplit("_", 1)
            other = ("R" if lab[0] == "L" else "L") + lab[1:]
            P[i, model.index(f"{pre}_{other}")] = 1.0
        else:
            P[i, i] = 1.0
    return P


def test_symmetric_trim_linearization_commutes_with_the_mirror():
    lin = linearize_point(M7, TRIM7.x0, TRIM7.u0, tau0=TRIM7.tau0)
    P = _mirror(M7)
    assert np.abs(lin.A @ P - P @ lin.A).max() <= 1e-9 * np.abs(lin.A).max()
    lat = [M7.index(n) for n in ("beta", "p", "r", "phi")]
    # differential inputs drive only antisymmetric motion; collective ones only symmetric
    assert np.abs((lin.B0 @ GROUPS["T_diff"])[[M7.index("V"), M7.index("q")]]).max() < 1e-12
    assert np.abs((lin.B0 @ GROUPS["de"])[lat]).max() < 1e-12


def test_trim_is_level_flight_with_the_jig_shape():
    assert TRIM7.residual <= 1e-9
    assert np.all(TRIM7.x0[12:] == 0.0)               # flat wing, hinges at rest
    assert TRIM7.values["T"] > 0
    assert np.allclose(TRIM7.tau0[:M7.n_h // 2], TRIM7.tau0[M7.n_h // 2:][::-1])


def test_natural_shape_trim_bends_the_wing_and_equals_jig_with_its_preload():
    nat = trim_flex(M7, 34.6, 66000.0, groups=GROUPS, free=("alpha", "T", "de"),
                    shape="natural", tau0=TRIM7.tau0 * 0.5)
    assert nat.residual <= 1e-9 and np.abs(nat.x0[12:12 + M7.n_h]).max() > 1e-3
    jig = trim_flex(M7, 34.6, 66000.0, groups=GROUPS, free=("alpha", "T", "de"), shape="jig",
                    eta=nat.x0[12:12 + M7.n_h])
    assert np.allclose(jig.tau0, nat.tau0, rtol=1e-8, atol=1e-8)


def test_refusals_name_the_problem():
    with pytest.raises(ValueError, match="odd"):
        FlexParameters(n_panels=4)
    with pytest.raises(ValueError, match="unknown trim variable"):
        trim_flex(M7, 34.6, 66000.0, groups=GROUPS, free=("alpha", "T", "flaps"))
    with pytest.raises(ValueError, match="alpha must be either free or held"):
        trim_flex(M7, 34.6, 66000.0, groups=GROUPS, free=("T", "de"))
    with pytest.raises(TrimInfeasibleError, match="no trim at V0=8"):
        trim_flex(M7, 8.0, 66000.0, groups=GROUPS, free=("alpha", "T", "de"))
    with pytest.raises(ValueError, match="one per hinge"):
        FlexParameters(n_panels=5, hinge_stiffness=(1.0, 2.0))
    assert math.isfinite(TRIM7.residual)
