"""The general relative-degree-``r`` law (``controller/runtime/rdr.py``, issue 14).

* reduction: ``r = 3, 2, 1`` equal rd3, rd2 (``full_esy``), rd1 (``regressor="x"``) at random
  states (``u`` and every state rate), and along a closed-loop run;
* integrator counts: the closed form against the built laws for r = 1..5;
* properties (Hypothesis, derandomized) on random plants of the class (airframe + order
  ``r - 1`` actuators, ``controller/plants/plant_families.py``) with matched uncertainty
  (``Lambda*`` eigenvalues in [0.3, 2], ``Theta*`` up to 30 % of ``||A||``): with the frozen
  ideal parameters the plant follows the CRM (``e_y < 1e-8``); with adaptation the loop stays
  bounded and ``e_y`` decays by >= 100x;
* structure: the sensor-lag class (second-order actuators + first-order sensors) is refused.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from oracles.adapter import timed
from oracles.linear_loop import LinearPlant, closed_loop_jacobian, simulate
from vfa.controller.design.rd2 import design_rd2
from vfa.controller.design.rd3 import design_rd3
from vfa.controller.design.rd_general import design_rd
from vfa.controller.design.rd_operators import pi_poly
from vfa.controller.design.spr import design_spr
from vfa.controller.errors import AssumptionError, DesignError
from vfa.controller.plants.plant_families import (
    actuated_family,
    matched_truth,
    relative_degree,
    sensor_lag_family,
)
from vfa.controller.plants.thesis_plants import thesis_plant_4_43
from vfa.controller.plants.vfa_plant import corrected_5_31, corrected_6_89
from vfa.controller.runtime import make_controller
from vfa.controller.runtime.config import RDrConfig
from vfa.controller.runtime.gains import law_matrices_from_record
from vfa.controller.runtime.rdr import rdr_law
from vfa.controller.runtime.rdr_layout import dims_of, rd3_component_map, rdr_integrator_formula
from vfa.controller.runtime.schedule import GainSchedule


def _law(d, **cfg):
    return rdr_law(GainSchedule.fixed(law_matrices_from_record(d)), RDrConfig(**cfg))


def _worst(a, b, remap=lambda v: v, n=6, seed=0):
    """max relative difference of ``u`` and ``xc_dot`` at random states (``remap``: ``b``'s
    state -> ``a``'s)."""
    rng = np.random.default_rng(seed)
    wu = wd = 0.0
    for _ in range(n):
        xb = b.initial_state() + 0.05 * rng.normal(size=b.n_xc)
        y = 0.1 * rng.normal(size=len(b.y_names))
        z = 0.1 * rng.normal(size=len(b.z_names))
        ua, da = a.evaluate(remap(xb), y, z, 0.0)
        ub, db = b.evaluate(xb, y, z, 0.0)
        wu = max(wu, np.abs(ua - ub).max() / max(1.0, np.abs(ub).max()))
        wd = max(wd, np.abs(da - remap(db)).max() / max(1.0, np.abs(db).max()))
    return wu, wd


# -- reduction ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def d3():
    return design_rd3(corrected_6_89())


@pytest.mark.parametrize("opts", [dict(mu_xi=0.0, mu_nu=0.0), {},
                                  dict(mu_xi=0.0, mu_nu=0.0, sigma=1e-3, known_wz_zero=True,
                                       ey0_leak=0.1, projection={"Omega": 50.0})])
def test_r3_equals_rd3(d3, opts):
    """Same components in the same order (:func:`rd3_component_map`), same held time scales
    and sample function, same ``u`` and rates to round-off (incl. (6.84) ``mu``, sigma,
    projection, ``known_wz_zero``, ``ey0_leak``)."""
    a, b = _law(d3, **opts), make_controller("rd3", d3, **opts)
    assert a.layout.names == b.layout.names
    assert set(rd3_component_map()) <= set(b.layout.names)
    assert a.held_components == b.held_components
    assert dict(a.options)["mu_xi"] == dict(b.options)["mu_xi"]
    wu, wd = _worst(a, b)
    assert wu < 1e-13 and wd < 1e-13, (wu, wd)
    if a.sample is not None:
        x = b.initial_state() + 0.1
        assert np.allclose(np.array(a.sample(x)), np.array(b.sample(x)), rtol=1e-14, atol=0)


def test_r2_equals_rd2():
    """r = 2 with ``full_esy`` (rd2's printed p-row ``e_sy``): rd2 with ``psi`` named
    ``Phi``."""
    d = design_rd2(corrected_5_31())
    a, b = _law(d, full_esy=True, gamma_omega=0.3, gamma_phi=0.2), make_controller(
        "rd2", d, gamma_omega=0.3, gamma_psi=0.2)
    assert [n if n != "Phi" else "psi" for n in a.layout.names] == list(b.layout.names)
    wu, wd = _worst(a, b)
    assert wu < 1e-13 and wd < 1e-13, (wu, wd)


def test_r1_equals_rd1_with_state_map():
    """r = 1 is rd1 with ``regressor="x"`` and one gain; ``Omega = [Lambda; Theta]`` is rd1's
    ``(Theta, Lambda)`` reordered (the map below)."""
    d = design_spr(thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10, eps=10, shift=0.2,
                   pshift=0.0, QI=80, rho=5)
    a, b = _law(d, gamma_omega=0.05), make_controller("rd1", d, regressor="x", gamma=0.05)

    def remap(xb):
        p = b.unpack(xb)
        return a.pack({"w_z": p["w_z"], "x_m": p["x_m"],
                       "Omega": np.vstack([p["Lambda"], p["Theta"]])})

    wu, wd = _worst(a, b, remap)
    assert wu < 1e-13 and wd < 1e-13, (wu, wd)


def test_r3_equals_rd3_along_a_closed_loop_run(d3):
    """The two laws on the same linear plant (the design plant with Lambda* = diag(0.6, 0.9)),
    20 s of steps, gamma = 1: the same trajectories to round-off."""
    P = d3.plant
    Lam = np.diag([0.6, 0.9])
    plant = LinearPlant.from_augmented(P.A, P.B @ Lam, P.C, d=P.Bz.shape[1])
    runs = [simulate(timed(c), plant, lambda t: np.array([0.01 * (t > 0.5), 0.1 * (t > 2)]),
                     T=4.0, dt=1e-3)
            for c in (_law(d3, gamma_omega=1.0, gamma_phi=1.0, mu_xi=0.0, mu_nu=0.0),
                      make_controller("rd3", d3, gamma=1.0, mu_xi=0.0, mu_nu=0.0))]
    scale = np.abs(runs[1]["u"]).max()
    assert scale > 1e-3
    assert np.abs(runs[0]["u"] - runs[1]["u"]).max() / scale < 1e-10
    assert np.abs(runs[0]["xc"] - runs[1]["xc"]).max() / np.abs(runs[1]["xc"]).max() < 1e-10


# -- integrator counts -------------------------------------------------------------------
@pytest.mark.parametrize("r", [1, 2, 3, 4, 5])
def test_integrator_counts_formula(r):
    """The closed form (:func:`rdr_integrator_formula`) = the built law's count; r = 3 on
    the VFA is rd3's 292."""
    P = actuated_family(max(r - 1, 1), seed=3) if r >= 2 else None
    if r == 1:
        d = design_spr(thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10, eps=10,
                       shift=0.2, pshift=0.0, QI=80, rho=5)
    elif r == 5:
        d = _first_design(5)
    else:
        d = design_rd(P, r)
    law = _law(d)
    assert law.integrator_counts()["total"] == rdr_integrator_formula(r, **dims_of(d))


def test_integrator_count_vfa_r3(d3):
    assert rdr_integrator_formula(3, **dims_of(d3)) == 292 == _law(d3).integrator_counts()[
        "total"]


def _first_design(r, seeds=range(20)):
    for s in seeds:
        try:
            return design_rd(actuated_family(r - 1, seed=s, omega=2.0), r)
        except (AssumptionError, DesignError):
            continue
    raise AssertionError(f"no certifiable r = {r} plant in seeds {list(seeds)}")


# -- true parameters of a matched plant (6.71)/(6.72) for any r ---------------------------
def true_parameters(d, A_s, Lam):
    """``Omega*``, ``Phi*`` of the general law: (6.72) ``A* - A = sum_k B^{k*} Lam Psi_k^T``
    and Lemma 7.1 ``B^{i*} - B^i = sum_j B^{(i+j)*} psi_j^T`` (solved from ``i = r - 1``
    down, the other ``i`` checked)."""
    P, r = d.plant, max(int(getattr(d, "r", 1)), 1)
    A, B = P.A, P.B
    cf = d.coeffs if r >= 2 else (1.0,)
    M = law_matrices_from_record(d)
    m, n_p = P.m, M.n_p

    def paths(Am):
        out = []
        for i in range(1, r + 1):
            poly = pi_poly(cf, r - i)          # highest power first
            Q = np.zeros_like(B)
            for q, c in enumerate(poly[::-1]):
                Q = Q + c * np.linalg.matrix_power(Am, q) @ B
            out.append(Q)
        return out

    Bs, Bn = paths(A_s), paths(A)
    X, *_ = np.linalg.lstsq(np.hstack(Bs), A_s - A, rcond=None)
    res72 = np.linalg.norm(np.hstack(Bs) @ X - (A_s - A)) / max(np.linalg.norm(A_s - A), 1e-300)
    Li = np.linalg.inv(Lam)
    PsiT = [Li @ X[k * m:(k + 1) * m] for k in range(r)]
    psiT = []
    for j in range(1, r):                       # i = r - j
        i = r - j
        rhs = Bs[i - 1] - Bn[i - 1] - sum(Bs[i + jj - 1] @ psiT[jj - 1] for jj in range(1, j))
        psiT.append(np.linalg.lstsq(Bs[r - 1], rhs, rcond=None)[0])
    res71 = max(np.linalg.norm(Bs[i - 1] - Bn[i - 1]
                               - sum(Bs[i + j - 1] @ psiT[j - 1] for j in range(1, r - i + 1)))
                for i in range(1, r + 1))
    blocks = [Li.T]
    for k in range(1, r + 1):
        blocks.append(PsiT[k - 1][:, :n_p].T if k <= r - 2 else PsiT[k - 1].T)
    support = max([np.abs(PsiT[k - 1][:, n_p:]).max() for k in range(1, r - 1)] or [0.0])
    Omega = np.vstack(blocks)
    Phi = np.vstack([p.T for p in psiT] + ([Lam.T] if r >= 3 else [])) if r >= 2 else None
    return dict(Omega=Omega, Phi=Phi, res72=res72, res71=res71, support=support)


def _case(r, seed, lam, theta_frac):
    """A design of the family and its matched truth (None if the random plant is not of the
    class: design refused)."""
    try:
        d = design_rd(actuated_family(r - 1, seed=seed), r) if r >= 2 else None
    except (AssumptionError, DesignError) as exc:
        return None, str(exc)
    P = d.plant
    rng = np.random.default_rng(seed + 100)
    n_p = law_matrices_from_record(d).n_p
    Th = np.zeros((P.n, P.m))
    Th[:n_p] = rng.normal(size=(n_p, P.m))
    scale = theta_frac * np.linalg.norm(P.A, 2) / max(np.linalg.norm(P.B1 @ Th.T, 2), 1e-12)
    Th = Th * scale
    Lam = np.diag(np.atleast_1d(lam))
    A_s, B_s = matched_truth(P, Th, Lam)
    return (d, A_s, B_s, Lam), ""


def _case_r1(seed, lam, theta_frac):
    """r = 1: the airframe itself (no actuators) with integral errors; rd1-form design."""
    rng = np.random.default_rng(seed)
    from vfa.controller.plants.plant import augment_integral_error

    while True:
        Ap = rng.normal(size=(2, 2))
        Ap = Ap - (np.max(np.linalg.eigvals(Ap).real) + 0.5) * np.eye(2)
        Bp, Cpz = rng.normal(size=(2, 1)), rng.normal(size=(1, 2))
        if abs((Cpz @ Bp)[0, 0]) > 0.3:
            break
    P = augment_integral_error(Ap, Bp, Cpz, Cpz)
    P = replace(P, B1=P.B)
    try:
        d = design_spr(P)
    except (AssumptionError, DesignError) as exc:
        return None, str(exc)
    Th = np.zeros((P.n, 1))
    Th[:2] = rng.normal(size=(2, 1))
    Th = Th * theta_frac * np.linalg.norm(P.A, 2) / np.linalg.norm(P.B @ Th.T, 2)
    Lam = np.diag([lam])
    return (d, P.A + P.B @ Lam @ Th.T, P.B @ Lam, Lam), ""


def _e_y(law, d, out):
    n_y = len(law.y_names) - len(law.z_names)
    sl_w, sl_x = law.layout.slice("w_z"), law.layout.slice("x_m")
    yw = np.hstack([out["y"][:, :n_y], out["xc"][:, sl_w]])
    return yw - out["xc"][:, sl_x] @ d.plant.C.T


def _cmd(t):
    return np.array([0.5 * (t > 0.5) - 0.8 * (t > 6.0)])


#: Random plants where a property does not hold, with the measured reason. The design
#: refuses plants outside the class (skipped, not counted). Both are Hypothesis' first draw
#: (family seed 0); the mechanisms are pinned by the tests below.
KNOWN_FAILURES: dict = {
    3: "mu = 0 (no (6.83) normalisation): the adaptive loop linearised at the ideal "
       "parameters is unstable once gamma |xi_bar|^2 exceeds a threshold (the order r - 1 "
       "tuner's lag on top of the SPR error model; test_mu_zero_tuner_destabilises_the_ideal"
       "_equilibrium), and on seed 0 |xi_bar|^2 grows ~t^2 (tracked channel zero at +0.0036, "
       "reference pole -0.0035) and the design's nominal eps leaves the true error model "
       "non-SPR (test_seed0_example_reasons); r = 1, 2 have no tuner",
    4: "same mechanisms as r = 3 (mu = 0, seed 0)",
}


def _ideal_loop(r, seed=2, lam=1.0, theta=0.2, T=10.0):
    """The frozen-ideal loop of a family case after ``T`` s of a constant command 0.5."""
    (d, A_s, B_s, Lam), _ = _case(r, seed, lam, theta)
    tp = true_parameters(d, A_s, Lam)
    plant = LinearPlant.from_augmented(A_s, B_s, d.plant.C, d=d.plant.Bz.shape[1])
    ideal = {"Omega0": tp["Omega"], "Phi0": tp["Phi"]}
    frozen = _law_with(d, adapt=False, **ideal)
    out = simulate(timed(frozen), plant, np.array([0.5]), T=T, dt=2e-3)
    return d, plant, ideal, frozen, out["x"][-1], out["xc"][-1]


def _max_re(d, plant, ideal, frozen, x, xc, gamma, mu):
    """Largest real part of the eigenvalues of the adaptive loop linearised at the frozen
    loop's state (ideal parameters, tuner deviations 0); with ``mu > 0`` the held gains
    ``g = 1 + mu |w|^2`` sampled there (as the simulators do)."""
    law = _law_with(d, gamma_omega=gamma, gamma_phi=gamma, mu_xi=mu, mu_nu=mu, **ideal)
    xcl = law.pack({**frozen.unpack(xc), **({"g_Omega": 1.0, "g_Phi": 1.0} if mu else {})})
    if law.sample is not None:
        xcl = np.array(law.sample(xcl)).ravel()
    J = closed_loop_jacobian(timed(law), plant, np.array([0.5]), x0=x, xc0=xcl)
    return float(np.max(np.linalg.eigvals(J).real))


@pytest.mark.parametrize("r", [2, 3, 4])
def test_mu_zero_tuner_destabilises_the_ideal_equilibrium(r):
    """Family seed 2 (tracked zero -2.2, reference poles <= -0.75, the true error model SPR
    with the design's eps), Lambda* = 1, Theta* 20 %: the adaptive loop linearised at the
    ideal parameters after 10 s of a constant command (e_y = 0 there). r = 2 (no tuner: SPR
    error model and a gradient law) is stable for gamma = 0.1 and 100 (measured 4e-16);
    r = 3, 4 with mu = 0 are unstable already at gamma = 0.1 (measured +0.44 and +1.01 1/s;
    +4.2 and +4.7 at gamma = 10); r = 3 with the tuner normalisation (6.83), mu = 1000
    (g ~ 1.4e4), is stable at gamma = 10 (measured 2e-12). Theorem 6.2 needs the g of (6.83)
    with mu of (6.84) - which is ~5e6 here and on the VFA (rd3 choice 12)."""
    loop = _ideal_loop(r)
    if r == 2:
        for g in (0.1, 100.0):
            assert _max_re(*loop, g, 0.0) < 1e-9, g
        return
    assert _max_re(*loop, 0.1, 0.0) > 0.1
    assert _max_re(*loop, 10.0, 0.0) > 1.0
    if r == 3:
        assert _max_re(*loop, 10.0, 1000.0) < 1e-6


def test_seed0_example_reasons():
    """The KNOWN_FAILURES plant (family seed 0, Lambda* = 1, Theta* 20 %), besides mu = 0:
    (a) its tracked channel ``C_pz (sI - A_p)^-1 B_p`` has a zero at +0.0036 rad/s and the
    LQR reference model a pole at -0.0035 (its mirror): the CRM state, and with it the
    regressor, grows for minutes after a step; (b) the design's eps (0.40, the smallest
    certifiable eps of the *nominal* plant: ``design_rd`` has no (6.56) bound for general r)
    leaves the true error model of Lemma 6.6 unstable (A* - L*C: +0.024 1/s), eps = 3 makes it
    SPR."""
    from vfa.controller.design.rd_general import true_error_model_spr

    (d, A_s, _, _), _ = _case(3, 0, 1.0, 0.2)
    P = d.plant
    n_p = law_matrices_from_record(d).n_p
    Ap, Bp, Cpz = P.A[:n_p, :n_p], P.A[:n_p, n_p:n_p + P.m], P.A[-1:, :n_p]
    # one zero: det [[sI - Ap, -Bp], [Cpz, 0]] = 0
    Z = np.block([[Ap, Bp], [Cpz, np.zeros((1, 1))]])
    E = np.block([[np.eye(n_p), np.zeros((n_p, 1))], [np.zeros((1, n_p + 1))]])
    import scipy.linalg as sla

    z = sla.eigvals(Z, E)
    z = z[np.isfinite(z)].real
    assert z.size == 1 and 0 < z[0] < 0.01, z
    ref = np.linalg.eigvals(P.A - P.B @ d.K).real
    assert -0.01 < ref.max() < 0
    assert true_error_model_spr(d, A_s)["max_re_eig"] > 0.01
    d3 = design_rd(actuated_family(2, seed=0), 3, eps=3.0)
    assert true_error_model_spr(d3, A_s)["spr"]


@pytest.mark.parametrize("r", [1, 2, 3, 4])
@settings(max_examples=2, deadline=None, derandomize=True, phases=(Phase.generate,),
          suppress_health_check=[HealthCheck.too_slow,
                                 HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 50), lam=st.floats(0.3, 2.0), theta=st.floats(0.05, 0.3))
def test_frozen_ideal_parameters_follow_the_crm(r, seed, lam, theta):
    """Matched truth, adaptation off, ``Omega = Omega*``, ``Phi = Phi*``: the plant follows
    the CRM, ``max |e_y| < 1e-8`` over 12 s of steps (with ``Omega`` at its nominal value
    the same loop has ``e_y`` > 1e-3: the test can fail)."""
    case, why = _case_r1(seed, lam, theta) if r == 1 else _case(r, seed, lam, theta)
    if case is None:
        return                                   # not of the class: the design refuses it
    d, A_s, B_s, Lam = case
    tp = true_parameters(d, A_s, Lam)
    assert tp["res72"] < 1e-8 and tp["res71"] < 1e-8 and tp["support"] < 1e-8
    plant = LinearPlant.from_augmented(A_s, B_s, d.plant.C, d=d.plant.Bz.shape[1])
    ideal = {"Omega0": tp["Omega"], "Phi0": tp["Phi"]} if r >= 2 else {"Omega0": tp["Omega"]}
    law = _law_with(d, adapt=False, **ideal)
    out = simulate(timed(law), plant, _cmd, T=12.0, dt=2e-3)
    assert np.abs(_e_y(law, d, out)).max() < 1e-8
    nominal = simulate(timed(_law_with(d, adapt=False)), plant, _cmd, T=12.0, dt=2e-3)
    assert np.abs(_e_y(law, d, nominal)).max() > 1e-3


def _law_with(d, Omega0=None, Phi0=None, **cfg):
    return rdr_law(GainSchedule.fixed(law_matrices_from_record(d)), RDrConfig(**cfg),
                   Omega0=Omega0, Phi0=Phi0)


def test_sensor_lag_class_is_refused():
    """Second-order actuators + first-order sensors: relative degree 4, but ``A^2 B`` reaches
    the airframe rows, so the split of ``x_mp`` (Assumption 7.5 structure) does not exist."""
    P = sensor_lag_family(seed=1)
    assert relative_degree(P) == 4
    d = _design_or_none(P, 4)
    if d is None:
        pytest.skip("design refused the sensor-lag plant")
    with pytest.raises(ValueError, match="Assumption 7.5"):
        _law(d)


def _design_or_none(P, r):
    try:
        return design_rd(P, r)
    except (AssumptionError, DesignError):
        return None


@pytest.mark.parametrize("r", [1, 2, pytest.param(3, marks=pytest.mark.xfail(
    reason=KNOWN_FAILURES[3], strict=True)), pytest.param(4, marks=pytest.mark.xfail(
        reason=KNOWN_FAILURES[4], strict=True))])
@settings(max_examples=1, deadline=None, derandomize=True, phases=(Phase.generate,),
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 50), lam=st.floats(0.3, 2.0), theta=st.floats(0.05, 0.3))
def test_adaptation_bounded_and_e_y_decays(r, seed, lam, theta):
    """Matched truth, nominal initial parameters, gamma = 10 (mu = 0): bounded, and max |e_y|
    over 30-40 s is >= 100x below the first 10 s."""
    case, why = _case_r1(seed, lam, theta) if r == 1 else _case(r, seed, lam, theta)
    if case is None:
        return
    d, A_s, B_s, Lam = case
    plant = LinearPlant.from_augmented(A_s, B_s, d.plant.C, d=d.plant.Bz.shape[1])
    law = _law_with(d, gamma_omega=10.0, gamma_phi=10.0, mu_xi=0.0, mu_nu=0.0)
    out = simulate(timed(law), plant, lambda t: np.array([0.5 * (t > 0.5)]), T=40.0, dt=2e-3)
    assert np.all(np.isfinite(out["xc"])) and np.abs(out["x"]).max() < 1e3
    ey = np.abs(_e_y(law, d, out)).max(axis=1)
    early, late = ey[out["t"] < 10.0].max(), ey[out["t"] > 30.0].max()
    assert late < early / 100.0, (early, late)
