"""The default (thesis) trim grid: every point a (quasi-)trim to 1e-9, stability crossing."""

import math

import numpy as np
import pytest
from vfa.model import (
    DEFAULT_HOLD,
    STATE_NAMES,
    TRIM_TOL,
    build_model,
    linearize,
    load_trim_grid,
    trim,
    trim_grid,
    write_trim_grid,
)
from vfa.model.trim import DEFAULT_WEIGHTS, TRIM_VARIABLES, _trim_function

X = {n: i for i, n in enumerate(STATE_NAMES)}


@pytest.fixture(scope="module")
def model():
    return build_model("thesis")


@pytest.fixture(scope="module")
def grid(model):
    return trim_grid(model)


def test_grid_is_the_thesis_grid(grid):
    pts = {(round(math.degrees(tp.eta0), 9), round(math.degrees(tp.etadot0), 9))
           for tp, _ in grid}
    etas = [10.0, 10.5, 11.0, 11.5, 12.0]
    rates = [-0.2, -0.1, 0.0, 0.1, 0.2]
    assert pts == {(e, r) for e in etas for r in rates}


def test_every_grid_point_is_a_trim_to_1e9(model, grid):
    for tp, _ in grid:
        x, u = np.asarray(tp.x0), np.asarray(tp.u0)
        # the flight condition and the level, non-rotating trim state
        assert x[X["V"]] == 30.0 and x[X["h"]] == 40_000.0
        assert x[X["theta"]] == x[X["alpha"]] and x[X["q"]] == 0.0
        assert x[X["eta"]] == tp.eta0 and x[X["etadot"]] == tp.etadot0
        xdot = np.asarray(model.f(x, u, np.zeros(model.n_d))).ravel()
        target = np.zeros(7)
        target[X["eta"]] = tp.etadot0  # quasi-trim: eta drifts at etadot0
        assert np.max(np.abs(xdot - target)) <= TRIM_TOL, (tp, xdot)


def test_equilibria_hold_the_spec_values(grid):
    for tp, _ in grid:
        if tp.etadot0 == 0.0:
            assert tp.rule == "square"
            assert tp.z["alpha"] == DEFAULT_HOLD["alpha"]
            assert tp.z["d_ac"] == DEFAULT_HOLD["d_ac"]


def test_quasi_trims_are_closest_to_the_equilibrium(model, grid):
    """KKT of min sum w (z - z0)^2 s.t. F(z) = 0: W (z - z0) lies in range(J^T)."""
    fun = _trim_function(model)
    w = np.array([DEFAULT_WEIGHTS[n] for n in TRIM_VARIABLES])
    base = {tp.eta0: tp for tp, _ in grid if tp.etadot0 == 0.0}
    for tp, _ in grid:
        if tp.etadot0 == 0.0:
            continue
        assert tp.rule == "least-norm" and tp.free == TRIM_VARIABLES
        z = np.array([tp.z[n] for n in TRIM_VARIABLES])
        z0 = np.array([base[tp.eta0].z[n] for n in TRIM_VARIABLES])
        _, J, _ = fun(z, [tp.V0, tp.h0, tp.eta0, tp.etadot0])
        J = np.array(J)
        g = w * (z - z0)
        lam, *_ = np.linalg.lstsq(J.T, g, rcond=None)
        assert np.linalg.norm(J.T @ lam - g) <= 1e-8 * max(np.linalg.norm(g), 1e-12)
        # and it is a genuine move away from the equilibrium
        assert np.linalg.norm(z - z0) > 1e-4


def _phugoid_re(m, eta_deg):
    lin = linearize(m, trim(m, eta0=math.radians(eta_deg)))
    return lin.mode("phugoid").eigenvalues[0].real


def test_thesis_pitch_pair_crosses_between_10_5_and_11_5_deg(model):
    assert _phugoid_re(model, 10.0) < 0.0
    assert _phugoid_re(model, 10.5) < 0.0
    assert _phugoid_re(model, 11.5) > 0.0
    assert _phugoid_re(model, 12.0) > 0.0


def test_corrected_variant_is_unstable_at_10_deg():
    m = build_model("corrected")
    lin = linearize(m, trim(m, eta0=math.radians(10.0)))
    ph = lin.mode("phugoid")
    assert ph.eigenvalues[0].real > 0.0
    # it differs several-fold from the thesis variant in the pitch row (spec)
    lin_t = linearize(build_model("thesis"), trim(build_model("thesis")))
    iq, ieta = lin.index6("q"), lin.index6("eta")
    assert abs(lin.A6[iq, ieta] / lin_t.A6[iq, ieta] - 1.0) > 0.5


def test_json_roundtrip(tmp_path, model, grid):
    path = write_trim_grid(tmp_path / "trim_grid.json", model, grid)
    f = load_trim_grid(path)
    assert len(f.points) == 25
    assert f.meta["variant"] == "thesis" and f.meta["content_hash"].startswith("sha256:")
    assert f.meta["parameters"]["k_k"] == 4900.0
    r = f.at(10.0, 0.0)
    tp, lin = next((tp, lin) for tp, lin in grid if tp.etadot0 == 0.0)
    assert r.A.shape == (7, 7) and r.B.shape == (7, 5) and r.A6.shape == (6, 6)
    np.testing.assert_array_equal(r.A, lin.A)
    np.testing.assert_array_equal(r.x0, tp.x0)
    np.testing.assert_array_equal(r.eigenvalues, lin.eigenvalues)
    # tampering is detected
    text = path.read_text().replace('"rule": "square"', '"rule": "squar"', 1)
    path.write_text(text)
    with pytest.raises(ValueError, match="hash"):
        load_trim_grid(path)
