"""rd1 law (4.6)-(4.11), (4.56) and the baseline (4.7)-(4.8) on the thesis plant (4.43)/(4.44)
with D1's design: closed-loop eigenvalues, the Lyapunov function of Lemma 4.1 / Corollary 4.1,
projection bounds along closed-loop integration. The product laws (``make_controller``) run in
the oracle's linear RK4 loop (``oracles.linear_loop``) through ``oracles.adapter.timed``."""

from __future__ import annotations

import numpy as np
import pytest
from oracles.adapter import timed
from oracles.linear_loop import LinearPlant, closed_loop_jacobian, simulate
from vfa.controller.design.spr import design_spr
from vfa.controller.plants.thesis_plants import thesis_plant_4_43, thesis_plant_4_44
from vfa.controller.runtime import make_controller

KW = dict(Q=[1, 1, 0.01, 0.01, 0.01], R=10, eps=10, shift=0.2, pshift=0.0, QI=80, rho=5)


@pytest.fixture(scope="module")
def design():
    return design_spr(thesis_plant_4_44(), **KW)


def _match(got, want, tol):
    rem = list(got)
    for w in want:
        i = int(np.argmin([abs(w - g) for g in rem]))
        assert abs(w - rem[i]) < tol * max(1.0, abs(w)), (w, rem[i])
        rem.pop(i)
    assert not rem


def test_baseline_and_rd1_off_closed_loop_eigenvalues(design):
    """Nominal plant: baseline loop eigenvalues = eig(A - B K) U eig(A - L_rho C) (separation),
    and rd1 with adaptation off (Theta = 0, Lambda = I) has the same ones plus the frozen
    parameters' zeros."""
    d = design
    P = thesis_plant_4_43()
    plant = LinearPlant.from_augmented(P.A, P.B, P.C, 1)
    sep = np.concatenate([np.linalg.eigvals(P.A - P.B @ d.K),
                          np.linalg.eigvals(P.A - d.L_rho @ P.C)])
    base = timed(make_controller("baseline", d))
    ev_b = np.linalg.eigvals(closed_loop_jacobian(base, plant))
    _match(ev_b, sep, 1e-6)
    rd1 = timed(make_controller("rd1", d, adapt=False))
    ev_a = np.linalg.eigvals(closed_loop_jacobian(rd1, plant))
    n_par = rd1.n_xc - base.n_xc
    _match(ev_a, np.concatenate([ev_b, np.zeros(n_par)]), 1e-6)
    # with adaptation on, the Jacobian at the nominal point (e = 0) is the same loop
    rd1_on = timed(make_controller("rd1", d, gamma_theta=5.0, gamma_lambda=5.0))
    ev_on = np.linalg.eigvals(closed_loop_jacobian(rd1_on, plant))
    _match(ev_on, ev_a, 1e-6)


def test_rd1_equals_baseline_trajectory_without_uncertainty(design):
    P = thesis_plant_4_43()
    plant = LinearPlant.from_augmented(P.A, P.B, P.C, 1)
    cmd = lambda t: np.array([1.0 if t > 0.2 else 0.0])  # noqa: E731
    a = simulate(timed(make_controller("rd1", design, adapt=False)), plant, cmd, 4.0, 2e-3)
    b = simulate(timed(make_controller("baseline", design)), plant, cmd, 4.0, 2e-3)
    np.testing.assert_allclose(a["u"], b["u"], rtol=0, atol=1e-12 * np.abs(b["u"]).max())
    np.testing.assert_allclose(a["x"], b["x"], rtol=0, atol=1e-12 * np.abs(b["x"]).max())


@pytest.mark.parametrize("with_theta", [False, True])
def test_rd1_lyapunov_function_decreases(design, with_theta):
    """V = e^T P e + tr(L~^T G_l^-1 L~ |L*|) + tr(T~^T G_t^-1 T~ |L*|) is non-increasing along
    closed-loop trajectories of the uncertain plant (4.44) (D1's P certifies
    A + B Lambda* Theta*^T - L_rho C, Corollary 4.1)."""
    d = design
    P = thesis_plant_4_44()
    lam = P.lambda_star()
    theta = P.theta_star() if with_theta else np.zeros_like(P.theta_star())
    A_t = P.A + P.B @ lam @ theta.T
    Acl = A_t - d.L_rho @ P.C
    assert np.linalg.eigvalsh(Acl.T @ d.P + d.P @ Acl).max() < 0
    assert np.allclose(d.P @ P.B, P.C.T @ d.S1.T, atol=1e-10)   # (4.14)
    gt, gl = 200.0, 200.0
    c = make_controller("rd1", d, gamma_theta=gt, gamma_lambda=gl)
    plant = LinearPlant.from_augmented(A_t, P.B @ lam, P.C, 1)
    cmd = lambda t: np.array([1.0 if (t % 8) < 4 else -1.0])  # noqa: E731
    out = simulate(timed(c), plant, cmd, 16.0, 2e-3)
    n_phi = c.shapes["Theta"][0]
    Lam_inv = np.linalg.inv(lam)
    V = []
    for x, xc in zip(out["x"][::5], out["xc"][::5], strict=True):
        s = c.unpack(xc)
        e = np.concatenate([x, s["w_z"]]) - s["x_m"]
        Tt = s["Theta"] - theta[:n_phi]
        Lt = s["Lambda"] - Lam_inv.T
        V.append(e @ d.P @ e + np.trace(Lt.T @ Lt @ np.abs(lam)) / gl
                 + np.trace(Tt.T @ Tt @ np.abs(lam)) / gt)
    V = np.array(V)
    assert V[-1] < 0.999 * V[0]                     # the adaptation did something
    assert np.diff(V).max() <= 1e-8 * V[0]          # ... and never increased V
    # bounded parameters (Theorem 4.1 i)
    assert np.isfinite(out["xc"]).all()


def test_rd1_projection_keeps_parameters_in_bounds(design):
    """With (4.56) the columns of Theta and Lambda stay in their balls along the loop, even with
    large adaptation gains that push them beyond the bounds without projection."""
    P = thesis_plant_4_44()
    plant = LinearPlant.from_augmented(P.uncertain_A(), P.uncertain_B(), P.C, 1)
    cmd = lambda t: np.array([1.0 if (t % 8) < 4 else -1.0])  # noqa: E731
    bounds = {"Theta": 0.05, "Lambda": 1.5}
    c = make_controller("rd1", design, gamma_theta=500.0, gamma_lambda=500.0,
                        projection=bounds, proj_eps=0.1)
    out = simulate(timed(c), plant, cmd, 8.0, 2e-3)
    free = simulate(timed(make_controller("rd1", design, gamma_theta=500.0, gamma_lambda=500.0)),
                    plant, cmd, 8.0, 2e-3)
    for name, b in bounds.items():
        cols = [np.linalg.norm(c.unpack(xc)[name], axis=0).max() for xc in out["xc"]]
        cols_free = [np.linalg.norm(c.unpack(xc)[name], axis=0).max() for xc in free["xc"]]
        assert max(cols) <= b * (1 + 1e-6)
        assert max(cols) > 0.9 * b / np.sqrt(1.1)         # the bound was active
        assert max(cols_free) > b                          # ... and needed


def test_rd1_projection_from_design_bounds():
    d = design_spr(thesis_plant_4_44(), **KW, Theta_max=40.0, Lambda_max=1.0)
    c = make_controller("rd1", d, projection=True)
    assert dict(c.config.projection) == {"Theta": 40.0}
    with pytest.raises(ValueError, match="Theta_max"):
        make_controller("rd1", design_spr(thesis_plant_4_43(), **KW), projection=True)


def test_rd1_integrator_counts(design):
    """Per component: w_z (d), x_m (n), Theta (n_p m), Lambda (m^2); Table 6.1's rd1 formula
    n + m n_p + m^2 plus the d integral errors that the thesis counts in the plant."""
    P = design.plant
    c = make_controller("rd1", design)
    n, m, d = P.n, P.m, P.Bz.shape[1]
    cnt = c.integrator_counts()
    assert cnt == {"w_z": d, "x_m": n, "Theta": (n - d) * m, "Lambda": m * m,
                   "total": d + n + (n - d) * m + m * m}
    assert list(cnt)[:-1] == list(c.layout.names)
    assert make_controller("baseline", design).integrator_counts() == {"w_z": d, "x_m": n,
                                                                     "total": d + n}
    # regressor="x" (the form of (4.44)): Theta over all of x_m
    cx = make_controller("rd1", design, regressor="x")
    assert cx.shapes["Theta"] == (n, m) and cx.n_xc == d + n + n * m + m * m


@pytest.mark.parametrize("kind", ["baseline", "rd1"])
def test_observer_linear_part_plus_rest_is_the_law(design, kind):
    """(4.8) = A_o x_m + B_z z_cmd + L [y_p; w_z] with A_o = A - B K - L_rho C: the law's
    declared linear part plus its ``rest_law`` is the law, at random points, in every
    component and in u (the flex exponential step relies on it)."""
    law = make_controller(kind, design)
    P = design.plant
    assert np.allclose(law.linear.A, P.A - P.B @ design.K - design.L_rho @ P.C, rtol=1e-14,
                       atol=0.0)
    rest = law.rest_law()
    assert rest.linear is None and rest.kind == f"{kind}-rest"
    i = law.layout.indices([law.linear.component])
    rng = np.random.default_rng(3)
    for _ in range(5):
        xc, y = rng.normal(size=law.n_xc), rng.normal(size=len(law.y_names))
        z = rng.normal(size=len(law.z_names))
        u, f = law.evaluate(xc, y, z, 0.0)
        u_r, f_rest = rest.evaluate(xc, y, z, 0.0)
        f_r = f_rest.copy()
        f_r[i] += law.linear.A @ xc[i]
        assert np.array_equal(u, u_r)
        assert np.abs(f - f_r).max() <= 1e-13 * np.abs(f).max()
        # the rest does not depend on x_m through the observer: no 82 x 82 products left
        xc2 = xc.copy()
        xc2[i] += 1.0
        assert np.array_equal(rest.evaluate(xc2, y, z, 0.0)[1][i], f_rest[i])


def test_scheduled_law_declares_no_linear_part(design):
    law = make_controller("rd1", [(0.17, design), (0.19, design)])
    assert law.scheduled and law.linear is None
    with pytest.raises(ValueError, match="declares no linear part"):
        law.rest_law()


def test_linear_part_is_checked_against_the_law():
    import casadi as ca
    from vfa.controller.runtime.law import LawSymbols, LinearPart
    from vfa.model.layout import Layout

    sym = LawSymbols(Layout.of([("w_z", 1), ("x_m", 2)]), p=2, d=1)
    x_m = sym.part("x_m")
    kw = dict(xc0=np.zeros(3), names=("q", "z"), z_names=("z",), u_names=("u",))
    rates = {"w_z": sym.y[1:] - sym.zcmd, "x_m": -x_m + sym.y[0]}
    law = sym.law("demo", rates, -x_m[:1], linear=(LinearPart("x_m", -np.eye(2)),
                                                   ca.vertcat(sym.y[0], sym.y[0])), **kw)
    assert law.rest_law().derivative([0.0, 1.0, 2.0], [3.0, 0.0], [0.0], 0.0).tolist() == \
        [0.0, 3.0, 3.0]
    with pytest.raises(ValueError, match=r"needs an existing component and a \(k, k\) matrix"):
        sym.law("demo", rates, -x_m[:1], linear=(LinearPart("x_m", np.eye(3)), x_m), **kw)
    with pytest.raises(ValueError, match="come together"):
        type(law)(**{**{f: getattr(law, f) for f in ("kind", "rhs", "layout", "xc0", "y_names",
                                                        "z_names", "u_names")},
                     "linear": law.linear})
