"""The product's laws (one CasADi definition each, ``vfa.controller.runtime``) against the
NumPy oracles (``tests/oracles``, the pre-refactor implementation written directly from the
thesis): same layout, names and initial state, and the same ``(u, xc_dot)`` to 1e-12
(relative, per array and per state component) at random states, measurements, commands and
scheduling values, for every kind, fixed and gain-scheduled (three real design points, on
which the design plant, the gains and - rd2/rd3 - the filter coefficients vary), with the
options that change the equations active: sigma-modification, projection with bounds that
are active at the sampled states, sign(Lambda*), the tuner normalisation mu > 0,
known_wz_zero, ey0_leak, the full regressor, adaptation off.

Hypothesis properties of the symbolic projection operator (4.56) (the ones
``test_rt_projection.py`` checks for the NumPy operator) and its agreement with the oracle's.
"""

from __future__ import annotations

import zlib
from functools import cache

import casadi as ca
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from oracles import base as oracle_base
from oracles.adapter import agreement, rel_diff
from oracles.factory import make_oracle
from oracles.projection import convex_f, grad_f, proj_columns
from vfa.controller.design.rd2 import design_rd2
from vfa.controller.design.rd3 import design_rd3
from vfa.controller.design.spr import design_spr
from vfa.controller.plants.thesis_plants import thesis_plant_4_43
from vfa.controller.plants.vfa_plant import (
    corrected_5_31,
    corrected_6_89,
    thesis_2_12,
    vfa_design_plant,
)
from vfa.controller.runtime import GainSchedule, make_controller
from vfa.controller.runtime.adaptation import parameter_rate, projection_columns
from vfa.controller.runtime.config import RD1Config

#: product vs oracle: max |a - b| / max |b|, per array (u, xc_dot) and per state component
TOL = 1e-12

KW_443 = dict(Q=[1, 1, 0.01, 0.01, 0.01], R=10, eps=10, shift=0.2, pshift=0.0, QI=80, rho=5)
#: scheduling grid (absolute dihedral, rad) of the scheduled cases, one design point each
ETAS = (0.10, 0.17, 0.25)
V0S = (28.0, 30.0, 32.0)
A_RD2 = ((0.2, 1.0), (0.25, 1.0), (0.3, 1.0))
#: rd3 schedules: "sched" with one pi(s) (what the normalised tuner's exponential step needs,
#: and what `vfa tables` designs), "sched-filters" with scheduled filters (mu = 0 only)
A_RD3 = {"sched": ((1.0, 2.0, 1.0),) * 3,
         "sched-filters": ((1.0, 2.0, 1.0), (0.8, 1.9, 1.0), (1.2, 2.2, 1.0))}


@cache
def design(kind: str, which: str):
    """A design record (fixed gains) or ``(eta, record)`` pairs (scheduled)."""
    if kind in ("baseline", "rd1"):
        if which == "4.43":
            return design_spr(thesis_plant_4_43(), **KW_443)
        if which == "vfa":
            return design_spr(vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="none"))
        return tuple((e, design_spr(vfa_design_plant(*thesis_2_12(), V0=v, actuator="none")))
                     for e, v in zip(ETAS, V0S, strict=True))
    if kind == "rd2":
        if which == "vfa":
            return design_rd2(corrected_5_31())
        return tuple((e, design_rd2(vfa_design_plant(*thesis_2_12(), V0=v, actuator="first",
                                                     tau=1.0), a=a))
                     for e, v, a in zip(ETAS, V0S, A_RD2, strict=True))
    if which == "vfa":
        return design_rd3(corrected_6_89())
    return tuple((e, design_rd3(vfa_design_plant(*thesis_2_12(), V0=v, actuator="second",
                                                 omega_n=1.0, zeta=0.7), a=a))
                 for e, v, a in zip(ETAS, V0S, A_RD3[which], strict=True))


#: projection bounds (column norms) per kind; the sampled states put the parameter columns
#: around them (see _points), so the projection is active in some columns, not in others
PROJ = {"rd1": {"Theta": 2.0, "Lambda": 1.5}, "rd2": {"Omega": 3.0, "psi": 0.8},
        "rd3": {"Omega": 3.0, "Phi": 1.2}}
#: state components the projection bounds act on
PROJ_STATE = {"Theta": "Theta", "Lambda": "Lambda", "psi": "psi", "Phi": "Phi_p"}

OPTIONS = {
    "baseline": {"default": {}},
    "rd1": {
        "default": {},
        "sigma+proj+sign": dict(gamma_theta=0.7, gamma_lambda=1.3, sigma=0.05, proj_eps=0.1,
                                projection=PROJ["rd1"], lambda_sign="neg-first"),
        "regressor-x+proj": dict(regressor="x", gamma=2.0, sigma=0.01, proj_eps=0.3,
                                 projection=PROJ["rd1"]),
        "adapt-off": dict(adapt=False),
    },
    "rd2": {
        "default": {},
        "sigma+proj": dict(gamma_omega=0.7, gamma_psi=1.3, sigma=0.05, proj_eps=0.1,
                           projection=PROJ["rd2"]),
        "adapt-off": dict(adapt=False),
    },
    "rd3": {
        "default": {},
        "sigma+proj+mu+sign": dict(gamma_omega=0.7, gamma_phi=1.3, sigma=0.05, proj_eps=0.1,
                                   projection=PROJ["rd3"], mu_xi=0.5, mu_nu=0.3,
                                   lambda_sign="neg-first"),
        "wz+leak+proj+mu": dict(gamma=0.9, sigma=1e-3, proj_eps=0.2, projection=PROJ["rd3"],
                                mu_xi=0.2, mu_nu=0.4, known_wz_zero=True, ey0_leak=0.2),
        "adapt-off": dict(adapt=False, mu_xi=0.5),
        "mu0": dict(gamma=0.9, mu_xi=0.0, mu_nu=0.0),
    },
}
WHICH = {"baseline": ("4.43", "vfa", "sched"), "rd1": ("4.43", "vfa", "sched"),
         "rd2": ("vfa", "sched"), "rd3": ("vfa", "sched", "sched-filters")}
#: scheduled filters: the normalised tuner (mu > 0, the default) is refused (tested below)
CASES = [(k, w, o) for k in OPTIONS for w in WHICH[k] for o in OPTIONS[k]
         if not (w == "sched-filters" and o != "mu0")]


def _options(kind, name, m):
    opts = dict(OPTIONS[kind][name])
    if opts.get("lambda_sign") == "neg-first":
        opts["lambda_sign"] = (-1.0,) + (1.0,) * (m - 1)
    return opts


def _points(law, opts, rng, n=12):
    """Random ``(xc, y, zcmd, sched)``: states around the initial one; the bounded parameter
    columns get norms 0.6 ... 1.3 times their bound (projection boundary layer and beyond);
    sched over the grid, its ends and outside it."""
    proj = dict(opts.get("projection") or {})
    pts = []
    for i in range(n):
        xc = law.initial_state() + 0.3 * rng.normal(size=law.n_xc)
        parts = law.unpack(xc)
        for comp, bound in proj.items():
            P = parts[PROJ_STATE.get(comp, "Omega_p" if law.kind == "rd3" else comp)]
            P *= bound * rng.uniform(0.6, 1.3, size=P.shape[1]) / np.linalg.norm(P, axis=0)
        sched = (ETAS[i % 3] if i < 3 else rng.uniform(ETAS[0] - 0.05, ETAS[-1] + 0.05))
        pts.append((law.pack(parts), rng.normal(size=len(law.y_names)),
                    rng.normal(size=len(law.z_names)), sched))
    return pts


def _component_agreement(law, oracle, pts) -> float:
    """Worst per-component relative difference of xc_dot."""
    worst = 0.0
    for xc, y, z, s in pts:
        a = law.unpack(law.derivative(xc, y, z, s))
        b = oracle.unpack(oracle.evaluate(0.0, xc, y, z, s)[1])
        worst = max(worst, *(rel_diff(a[k], b[k]) for k in law.layout.names))
    return worst


@pytest.mark.parametrize("kind, which, opt", CASES, ids=["-".join(c) for c in CASES])
def test_product_law_equals_oracle(kind, which, opt, record_property):
    rec = design(kind, which)
    m = len(make_controller(kind, rec, **OPTIONS[kind].get("mu0", {})).u_names)
    opts = _options(kind, opt, m)
    law = make_controller(kind, rec, **opts)
    ora = make_oracle(kind, rec, **opts)
    # the same controller structure
    assert law.scheduled == which.startswith("sched") == ora.gains.scheduled
    assert law.name == ora.name
    assert list(law.layout.slices().items()) == list(ora.layout.items())
    assert law.shapes == ora.shapes
    assert (law.y_names, law.z_names, law.u_names) == (ora.y_names, ora.z_names, ora.u_names)
    assert law.feedthrough == ora.feedthrough
    np.testing.assert_array_equal(law.initial_state(), ora.initial_state())
    rng = np.random.default_rng(zlib.crc32(f"{kind}/{which}/{opt}".encode()))
    pts = _points(law, opts, rng)
    for xc, *_ in pts[:3]:
        np.testing.assert_array_equal(law.adaptive_parameters(xc), ora.adaptive_parameters(xc))
    worst_u, worst_x = agreement(law, ora, pts)
    worst_c = _component_agreement(law, ora, pts)
    record_property("agreement", {"u": worst_u, "xc_dot": worst_x, "component": worst_c})
    assert worst_u <= TOL and worst_x <= TOL and worst_c <= TOL, (worst_u, worst_x, worst_c)
    # the options really change the equations at these points
    if opts.get("projection"):
        free = make_oracle(kind, rec, **{k: v for k, v in opts.items() if k != "projection"})
        same = []
        for xc, y, z, s in pts:
            a = ora.unpack(ora.evaluate(0.0, xc, y, z, s)[1])
            b = free.unpack(free.evaluate(0.0, xc, y, z, s)[1])
            for comp in opts["projection"]:
                c_ = PROJ_STATE.get(comp, "Omega_p" if kind == "rd3" else comp)
                same += list(np.all(a[c_] == b[c_], axis=0))
        assert any(same) and not all(same)          # active and inactive columns sampled
    # the normalised tuner: the sampled time scales and rescaled X2 agree (choice 11)
    assert (law.sample is None) == (not getattr(ora, "held", ()))
    if law.sample is not None:
        for xc, *_ in pts[:4]:
            a, b = np.array(law.sample(xc)).ravel(), ora.sample(xc)
            assert rel_diff(a, b) <= TOL and rel_diff(a, xc) > 1e-6


def test_normalised_tuner_needs_one_filter():
    """mu > 0 (the default, (6.84)) needs the same pi(s) at every design point: scheduled
    filters are refused with the reason; mu = 0 accepts them."""
    pairs = design("rd3", "sched-filters")
    with pytest.raises(ValueError, match="same pi\\(s\\) at every design point"):
        make_controller("rd3", pairs)
    assert make_controller("rd3", pairs, mu_xi=0.0, mu_nu=0.0).held_components == ()


def test_schedule_is_the_oracles_interpolation():
    """GainSchedule.numeric_at (product, symbolic hat functions) == the oracle's
    ScheduledMatrices.at (NumPy searchsorted + linear interpolation), all arrays and the
    filter coefficients, on the grid, in between and clamped outside."""
    pairs = design("rd3", "sched-filters")
    S = GainSchedule.from_pairs(pairs)
    ora = make_oracle("rd3", pairs).gains
    for eta in (*ETAS, 0.13, 0.2, 0.249, -1.0, 2.0):
        a, b = S.numeric_at(eta), ora.at(eta)
        for k in ("A", "B", "C", "Bz", "K", "L", "S", "Rinv"):
            assert rel_diff(getattr(a, k), getattr(b, k)) <= 1e-15, (eta, k)
        assert rel_diff(a.coeffs, b.coeffs) <= 1e-15


# --- the symbolic projection operator (4.56) ------------------------------------------------

finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
mat32 = arrays(np.float64, (3, 2), elements=finite)
bounds = st.floats(0.5, 20.0)
epss = st.floats(1e-3, 1.0)
gammas = st.floats(1e-2, 50.0)
radii = st.floats(0.0, 1.5)


@cache
def _proj_numeric(shape, bound, eps, gamma):
    th, Y = ca.SX.sym("th", *shape), ca.SX.sym("Y", *shape)
    return ca.Function("proj", [th, Y], [projection_columns(th, Y, bound, eps, gamma)])


def sym_proj(theta, Y, bound, eps, gamma):
    """The product's projection_columns evaluated numerically (2-D arrays)."""
    f = _proj_numeric(theta.shape, float(bound), float(eps), float(gamma))
    return np.array(f(theta, Y))


def _on_sphere(theta, bound, r):
    """``theta`` rescaled column-wise to norm ``r * bound`` (zero columns left zero)."""
    nrm = np.linalg.norm(theta, axis=0)
    return np.where(nrm > 0, theta / np.where(nrm > 0, nrm, 1.0) * r * bound, 0.0)


@given(mat32, mat32, mat32, bounds, epss, gammas, radii)
def test_symbolic_projection_does_not_increase_lyapunov(theta, Y, star_dir, tmax, eps, gam, r):
    """(theta - theta*)^T gamma^-1 (Proj(theta, y) - gamma y) <= 0 for theta* in Omega_0,
    every column."""
    theta = _on_sphere(theta, tmax, r)
    star = _on_sphere(star_dir, tmax / np.sqrt(1 + eps), 0.999)
    R = sym_proj(theta, Y, tmax, eps, gam)
    for j in range(2):
        assert convex_f(star[:, j], tmax, eps) <= 0
        lhs = (theta[:, j] - star[:, j]) @ (R[:, j] - gam * Y[:, j]) / gam
        assert lhs <= 1e-9 * (1 + np.abs(theta).max() * np.abs(Y).max())


@given(mat32, mat32, bounds, epss, gammas, radii)
def test_symbolic_projection_points_inward_outside_omega1(theta, Y, tmax, eps, gam, r):
    """grad f^T Proj(theta, y) <= 0 whenever f(theta) >= 1 (Omega_1 invariant); no change in
    Omega_0."""
    theta = _on_sphere(theta, tmax, r)
    R = sym_proj(theta, Y, tmax, eps, gam)
    for j in range(2):
        f = convex_f(theta[:, j], tmax, eps)
        g = grad_f(theta[:, j], tmax, eps)
        if f >= 1.0:
            assert g @ R[:, j] <= 1e-9 * (1 + np.abs(g).max() * np.abs(gam * Y[:, j]).max())
        if f <= 0.0:
            np.testing.assert_allclose(R[:, j], gam * Y[:, j], rtol=0,
                                       atol=1e-12 * (1 + np.abs(gam * Y[:, j]).max()))


@given(arrays(np.float64, (3, 1), elements=finite), bounds, epss, gammas)
def test_symbolic_projection_is_continuous_across_inner_boundary(y, tmax, eps, gam):
    """At f = 0 the correction vanishes: |Proj - gamma y| <= f |gamma y|: continuous."""
    d = np.array([[1.0], [0.3], [-0.2]])
    d /= np.linalg.norm(d)
    th0 = d * tmax / np.sqrt(1 + eps)
    a = sym_proj(th0 * (1 - 1e-9), y, tmax, eps, gam)
    b = sym_proj(th0 * (1 + 1e-9), y, tmax, eps, gam)
    fb = convex_f(th0 * (1 + 1e-9), tmax, eps)
    assert 0 < fb < 1e-5
    assert np.linalg.norm(a - b) <= 1.000001 * fb * np.linalg.norm(gam * y) + 1e-12 * gam


@given(mat32, mat32, bounds, epss, gammas, radii)
def test_symbolic_projection_equals_oracle(theta, Y, tmax, eps, gam, r):
    """projection_columns (CasADi) == proj_columns (NumPy) with Gamma = gamma I (relative to
    the larger of the result and the unprojected rate gamma Y: on the outer sphere the result
    is a cancellation of O(gamma |Y|) terms)."""
    theta = _on_sphere(theta, tmax, r)
    a = sym_proj(theta, Y, tmax, eps, gam)
    b = proj_columns(theta, Y, tmax, eps, gam)
    assert np.abs(a - b).max() <= 1e-12 * max(np.abs(b).max(), gam * np.abs(Y).max(), 1e-300)


@given(mat32, mat32, bounds, epss, gammas, radii, st.floats(0.0, 2.0), st.booleans(),
       st.booleans())
def test_parameter_rate_equals_oracle(theta, Y, tmax, eps, gam, r, sigma, project, adapt):
    """adaptation.parameter_rate (freeze, sigma-modification (6.92), then projection (4.56))
    == the oracle's parameter_rate (scale: as test_symbolic_projection_equals_oracle)."""
    theta = _on_sphere(theta, tmax, r)
    cfg = RD1Config(adapt=adapt, sigma=sigma, proj_eps=eps,
                    projection={"Theta": tmax} if project else {})
    th, D = ca.SX.sym("th", 3, 2), ca.SX.sym("D", 3, 2)
    f = ca.Function("rate", [th, D], [parameter_rate("Theta", th, D, gam, cfg)])
    a = np.array(f(theta, Y))
    b = oracle_base.parameter_rate("Theta", theta, Y, gam, cfg)
    scale = max(np.abs(b).max(), np.abs(gam * Y - sigma * theta).max(), 1e-300)
    assert np.abs(a - b).max() <= 1e-12 * scale
    if not adapt:
        assert np.all(a == 0)
