"""rd3 law (6.50)-(6.66) with high-order tuners (6.80)-(6.86): closed-loop trajectories
against the SPR error model of Lemma 6.9 ((6.78), (E.54)) built independently from the true
uncertainty via Lemma 6.7 and Proposition 6.3.

The product law (``make_controller``) runs in the oracle's linear RK4 loop
(``oracles.linear_loop`` via ``oracles.adapter.timed``). The internal signals the error model
needs (``Omega, Phi, xi, v, e_y``) come from the NumPy oracle law (``oracles.factory``) with
the same options, evaluated at the product's states; at the sampled states the product's
``(u, xc_dot)`` is checked to equal the oracle's (1e-12 relative), so the identities hold for
the product law."""

from __future__ import annotations

import numpy as np
import pytest
from oracles.adapter import agreement, timed
from oracles.factory import make_oracle
from oracles.linear_loop import LinearPlant, closed_loop_jacobian, simulate
from oracles.tuner import HighOrderTuner
from vfa.controller.design.rd_general import design_rd
from vfa.controller.plants.plant import Plant
from vfa.controller.runtime import make_controller

#: product vs oracle: max relative difference of u and of xc_dot (per array, to its max)
AGREE = 1e-12


def law_pair(d, **options):
    """The product law and the NumPy oracle law with the same options."""
    return make_controller("rd3", d, **options), make_oracle("rd3", d, **options)


def wz_rows(c):
    """Rows of Omega (its Psi2, Psi3 blocks) on the integral errors w_z (the last d states of
    x_m): what known_wz_zero holds."""
    n, d = c.shapes["x_m"][0], c.shapes["w_z"][0]
    m, n_p = c.shapes["chi_u"][1], c.shapes["e_y0"][0]
    n_xi = c.shapes["Omega_p"][0]
    assert n_xi == m + n_p + 2 * n
    return np.r_[m + n_p + n - d: m + n_p + n, n_xi - d: n_xi]


def assert_agree(c, o, out, command, sched=0.0, every=1):
    """Product == oracle at every ``every``-th state of the run ``out``."""
    pts = [(out["xc"][k], out["y"][k], command(out["t"][k]), sched)
           for k in range(0, out["t"].size, every)]
    worst = agreement(c, o, pts)
    assert max(worst) <= AGREE, worst


def small_rd3_plant(wn: float = 2.0, zeta: float = 0.7) -> Plant:
    """(6.46) with x = [alpha, q, w_u, w_u_dot, w_z]: airframe + 2nd-order actuator."""
    n = 5
    A = np.zeros((n, n))
    A[:2, :2] = [[-1.0, 1.0], [-4.0, -0.5]]
    A[:2, 2] = [-0.1, 3.0]
    A[2, 3] = 1.0
    A[3, 2:4] = [-wn**2, -2 * zeta * wn]
    A[4, :3] = [-10.0, 0.0, -1.0]
    B = np.zeros((n, 1))
    B[3, 0] = wn**2
    B1 = np.array([[-0.1], [3.0], [0.0], [0.0], [-1.0]])
    C = np.zeros((2, n))
    C[0, 1] = C[1, 4] = 1.0
    Bz = np.zeros((n, 1))
    Bz[4, 0] = -1.0
    return Plant(A=A, B=B, C=C, B1=B1, Bz=Bz, Cz=A[4:].copy(), Dz=np.zeros((1, 1)),
                 state_names=("alpha", "q", "w_u", "w_u_dot", "w_Az"), input_names=("u",),
                 output_names=("q", "w_Az"))


def mimo_rd3_plant() -> Plant:
    """(6.46) with m = 2 inputs, p = 3 outputs (q, two integral errors), x_p of 2 states."""
    wn, zeta = np.array([2.0, 3.0]), np.array([0.7, 0.5])
    n = 8
    A = np.zeros((n, n))
    A[:2, :2] = [[-1.0, 1.0], [-4.0, -0.5]]
    Bp = np.array([[-0.1, 0.2], [3.0, -1.5]])
    Dz = np.array([[-1.0, 0.3], [0.0, 0.0]])
    A[:2, 2:4] = Bp
    A[2:4, 4:6] = np.eye(2)
    A[4:6, 2:4] = -np.diag(wn**2)
    A[4:6, 4:6] = -np.diag(2 * zeta * wn)
    A[6:, :2] = [[-10.0, 0.0], [1.0, 0.5]]
    A[6:, 2:4] = Dz
    B = np.zeros((n, 2))
    B[4:6] = np.diag(wn**2)
    B1 = np.vstack([Bp, np.zeros((4, 2)), Dz])
    C = np.zeros((3, n))
    C[0, 1] = C[1, 6] = C[2, 7] = 1.0
    Bz = np.vstack([np.zeros((6, 2)), -np.eye(2)])
    return Plant(A=A, B=B, C=C, B1=B1, Bz=Bz, Cz=A[6:].copy(), Dz=np.zeros((2, 2)))


_DESIGNS: dict = {}


def rd3_design(coeffs=(1.0, 2.0, 1.0), mimo=False):
    key = (coeffs, mimo)
    if key not in _DESIGNS:
        _DESIGNS[key] = design_rd(mimo_rd3_plant() if mimo else small_rd3_plant(), 3, a=coeffs)
    return _DESIGNS[key]


@pytest.fixture(scope="module")
def design():
    return rd3_design()


def true_parameters(d, Psi1T, Psi3T, Lam):
    """Omega*, Phi*, L*, B_3^{1*} (Lemma 6.7 (6.71), Proposition 6.3 (6.72)/(E.42))."""
    P = d.plant
    A, B3 = P.A, P.B
    a2, a1, a0 = d.coeffs
    n, m, p = P.n, P.m, P.p
    n_p = n - 2 * m - P.Bz.shape[1]
    As = A + P.B1 @ Psi1T + B3 @ Psi3T                            # (6.68)
    B1s = As @ As @ B3 * a2 + As @ B3 * a1 + B3 * a0               # (6.69)
    B2s = As @ B3 * a2 + B3 * a1
    B3s = B3 * a2
    B1n, B2n = d.B_paths[0], d.B_paths[1]
    assert np.allclose(B1n, A @ A @ B3 * a2 + A @ B3 * a1 + B3 * a0)
    # (6.72): A* - A = B1* Lam Psi1b^T + B2* Lam Psi2b^T + B3* Lam Psi3b^T
    Bs = np.hstack([B1s, B2s, B3s])
    X, *_ = np.linalg.lstsq(Bs, As - A, rcond=None)
    res72 = np.linalg.norm(Bs @ X - (As - A))
    Li = np.linalg.inv(Lam)
    Pb1T, Pb2T, Pb3T = Li @ X[:m], Li @ X[m:2 * m], Li @ X[2 * m:]
    # (6.71): B2* - B2 = B3* psi1^T ; B1* - B1 = B2* psi1^T + B3* psi2^T
    psi1T = np.linalg.lstsq(B3s, B2s - B2n, rcond=None)[0]
    psi2T = np.linalg.lstsq(B3s, (B1s - B1n) - B2s @ psi1T, rcond=None)[0]
    res71 = (np.linalg.norm(B3s @ psi1T - (B2s - B2n))
             + np.linalg.norm(B2s @ psi1T + B3s @ psi2T - (B1s - B1n)))
    Omega = np.vstack([Li.T, Pb1T[:, :n_p].T, Pb2T.T, Pb3T.T])
    Phi = np.vstack([psi1T.T, psi2T.T, Lam.T])
    L_star = d.L + np.hstack([B1s - B1n, np.zeros((n, p - m))]) @ d.Rinv @ d.S
    return dict(A_star=As, B1s=B1s, Omega=Omega, Phi=Phi, L_star=L_star, res72=res72,
                res71=res71, psi1_support=np.abs(Pb1T[:, n_p:]).max())


def cmd(t):
    return np.array([0.5 * (1.0 - np.cos(0.9 * t)) + 0.4 * np.sin(0.37 * t) ** 2])


def cmd2(t):
    return np.array([0.5 * (1.0 - np.cos(0.9 * t)), 0.4 * np.sin(0.37 * t) ** 2])


def _closed_loop_vs_error_model(c, o, P, tp, Lam, command, dt=4e-3):
    """Closed loop of the product law ``c`` on the true plant with, alongside, the error model
    (6.78) ``e' = A_L e + B1s w`` driven by the parameter errors (signals of the oracle ``o``
    at the product's states); returns the run, the law's ``e_y`` and ``C e`` of the model.
    Checks product == oracle at every state of the run."""
    plant = LinearPlant.from_augmented(tp["A_star"], P.B @ Lam, P.C, P.Bz.shape[1])
    A_L = tp["A_star"] - tp["L_star"] @ P.C

    def analysis(t, x, xc, y, u, e):
        sig = o.signals(t, xc, y, command(t), 0.0)
        w = Lam @ (sig["Omega"] - tp["Omega"]).T @ sig["xi"] + (sig["Phi"] - tp["Phi"]).T @ sig["v"]
        return A_L @ e + tp["B1s"] @ w

    out = simulate(timed(c), plant, command, 4.0, dt, extra_rhs=analysis,
                   extra0=np.zeros(P.n))
    assert_agree(c, o, out, command)
    ey = np.array([o.signals(t, xc, y, command(t), 0.0)["e_y"]
                   for t, xc, y in zip(out["t"], out["xc"], out["y"], strict=True)])
    return out, ey, out["extra"] @ P.C.T


def _assert_error_model(c, o, P, tp, Lam, command, mismatch):
    """e_y = C e'' of (6.78): to integration error with mu = 0 (g = 1); with mu > 0 the tuner
    time scale is held over each step (runtime choice 11), an O(h) discretisation: the
    mismatch is small and halves with the step (measured 3.3e-4 -> 1.7e-4 -> 8.3e-5 at
    4, 2, 1 ms; 0.17 at any step without the g_dot X2 term of the exact derivative)."""
    if not c.held_components:
        assert mismatch < 1e-5
        return
    assert mismatch < 2e-3
    _, ey, em = _closed_loop_vs_error_model(c, o, P, tp, Lam, command, dt=2e-3)
    half = np.abs(ey - em).max() / np.abs(em).max()
    assert 0.4 < half / mismatch < 0.6                   # first order in the step


@pytest.mark.parametrize("coeffs, mu, mimo", [((1.0, 2.0, 1.0), 0.0, False),
                                              ((0.5, 1.5, 1.0), 0.5, False),
                                              ((1.0, 2.0, 1.0), 0.3, True)])
def test_rd3_error_model_identity(coeffs, mu, mimo):
    """e_y(t) of the closed loop equals C e'' of (6.78) driven by the logged tuner outputs
    Omega(t), Phi(t) and regressors xi(t), v(t); plant with Psi1*, Psi3*, Lambda* != I
    (MIMO case: non-symmetric Lambda* and psi_3^{1*}, to catch transposition slips)."""
    d = rd3_design(coeffs, mimo)
    P = d.plant
    if mimo:
        Psi1T = np.zeros((2, 8))
        Psi1T[:, :2] = [[0.5, -0.4], [0.2, 0.3]]
        Psi3T = np.zeros((2, 8))
        Psi3T[:, 2:6] = [[0.3, -0.2, 0.1, 0.05], [-0.1, 0.25, 0.0, -0.1]]
        Lam = np.array([[0.8, 0.2], [-0.1, 0.6]])
        command = cmd2
    else:
        Psi1T = np.array([[0.5, -0.4, 0.0, 0.0, 0.0]])
        Psi3T = np.array([[0.0, 0.0, 0.3, -0.2, 0.0]])
        Lam = np.array([[0.7]])
        command = cmd
    tp = true_parameters(d, Psi1T, Psi3T, Lam)
    assert tp["res72"] < 1e-10 and tp["res71"] < 1e-10   # Assumptions 6.4 / 6.5 hold
    assert tp["psi1_support"] < 1e-10                     # Psi1b* has the (6.65) structure
    c, o = law_pair(d, gamma_omega=2.0, gamma_phi=2.0, mu_xi=mu, mu_nu=mu)
    out, ey, ey_model = _closed_loop_vs_error_model(c, o, P, tp, Lam, command)
    scale = np.abs(ey_model).max()
    assert scale > 1e-3                                   # parameter errors excite e_y
    _assert_error_model(c, o, P, tp, Lam, command, np.abs(ey - ey_model).max() / scale)
    # adaptation really happened
    moved = np.abs(c.adaptive_parameters(out["xc"][-1]) - c.adaptive_parameters(out["xc"][0]))
    assert moved.max() > 1e-3


def test_rd3_adaptation_off_equals_baseline(design):
    """With adaptation off (nominal initial parameters) u and x_m equal the baseline's."""
    d = design
    P = d.plant
    Lam = np.array([[0.8]])
    plant = LinearPlant.from_augmented(P.A + P.B @ np.array([[0.0, 0.0, 0.2, 0.1, 0.0]]),
                                       P.B @ Lam, P.C, 1)
    step = lambda t: np.array([1.0 if t > 0.5 else 0.0])  # noqa: E731
    a = simulate(timed(make_controller("rd3", d, adapt=False)), plant, step, 3.0, 5e-3)
    base = make_controller("baseline", d)
    b = simulate(timed(base), plant, step, 3.0, 5e-3)
    c = make_controller("rd3", d, adapt=False)
    xm = a["xc"][:, c.layout.slice("x_m")]
    xb = b["xc"][:, base.layout.slice("x_m")]
    wa, wb = a["xc"][:, c.layout.slice("w_z")], b["xc"][:, base.layout.slice("w_z")]
    assert np.abs(wa - wb).max() < 1e-9 * np.abs(wb).max()
    assert np.abs(xm - xb).max() < 1e-9 * np.abs(xb).max()
    assert np.abs(a["u"] - b["u"]).max() < 1e-9 * np.abs(b["u"]).max()


def test_rd3_structure_check_rejects_wrong_plant(design):
    """Psi_1 support (6.65) needs B_3, A B_3, B_z to vanish on x_p: a plant whose input acts
    on x_p directly is rejected."""
    from dataclasses import replace

    from vfa.controller.runtime.gains import law_matrices_from_record

    M = law_matrices_from_record(design)
    B = M.B.copy()
    B[0, 0] = 1.0
    with pytest.raises(ValueError, match="Assumption 6.5"):
        make_controller("rd3", replace(M, B=B))
    with pytest.raises(ValueError, match="Assumption 6.5"):
        make_oracle("rd3", replace(M, B=B))


def test_rd3_lyapunov_with_tuners_decreases():
    """Theorem 6.2 (Psi* = 0, Lambda* = 0.6): with mu >= the bound derived for this
    implementation (per-entry tuners, one scalar g per tuner),
    V = e^T P e + tr(Om~'^T G^-1 Om~' |L*|) + tr(Ph~'^T G^-1 Ph~') + d_O sum z^T P_h z
    + d_P sum z^T P_h z  (E.60) is non-increasing (e = state of the SPR error model (6.78))."""
    import scipy.linalg as sla

    d = rd3_design()
    P = d.plant
    m = P.m
    Lam = np.array([[0.6]])
    A_L = P.A - d.L @ P.C
    assert np.allclose(d.P @ d.B_paths[0], P.C.T @ d.S_m.T, atol=1e-10)      # (E.59)
    lam_Q = np.linalg.eigvalsh(-(A_L.T @ d.P + d.P @ A_L)).min()
    assert lam_Q > 0
    tun = HighOrderTuner(*d.coeffs)
    P_h = sla.solve_continuous_lyapunov(tun.A_h.T, -np.eye(2))
    k = np.linalg.norm(P_h @ np.linalg.solve(tun.A_h, tun.b_h))
    SC2 = np.linalg.norm(d.S_m @ P.C, 2) ** 2
    gam, lmax = 0.1, 0.6
    c0 = make_controller("rd3", d, adapt=False)
    q_O, q_P = c0.shapes["Omega_p"][0], c0.shapes["Phi_p"][0]
    d_O, d_P = lmax / (gam * k), 1.0 / (gam * k)
    mu_O = 8 * q_O * lmax * gam * k * SC2 / lam_Q
    mu_P = 8 * q_P * gam * k * SC2 / lam_Q
    c, o = law_pair(d, gamma_omega=gam, gamma_phi=gam, mu_xi=mu_O, mu_nu=mu_P)
    Om_star = np.vstack([np.linalg.inv(Lam).T, np.zeros((q_O - m, m))])
    Ph_star = np.vstack([np.zeros((2 * m, m)), Lam.T])
    plant = LinearPlant.from_augmented(P.A, P.B @ Lam, P.C, 1)
    small = lambda t: 0.2 * cmd(t)  # noqa: E731

    def analysis(t, x, xc, y, u, e):
        sig = o.signals(t, xc, y, small(t), 0.0)
        w = Lam @ (sig["Omega"] - Om_star).T @ sig["xi"] + (sig["Phi"] - Ph_star).T @ sig["v"]
        return A_L @ e + d.B_paths[0] @ w

    out = simulate(timed(c), plant, small, 2.0, 1e-3, extra_rhs=analysis, extra0=np.zeros(P.n))
    assert_agree(c, o, out, small, every=4)
    V = []
    for k_, xc in enumerate(out["xc"][::4]):
        s = c.unpack(xc)
        e = out["extra"][4 * k_]
        Ot, Pt = s["Omega_p"] - Om_star, s["Phi_p"] - Ph_star
        zO = (s["X1d_Omega"], s["X2_Omega"])                     # (E.56): Z = D
        zP = (s["X1d_Phi"], s["X2_Phi"])
        quad = lambda z: float(np.sum(P_h[0, 0] * z[0] ** 2 + 2 * P_h[0, 1] * z[0] * z[1]  # noqa: E731
                                      + P_h[1, 1] * z[1] ** 2))
        V.append(e @ d.P @ e + np.trace(Ot.T @ Ot @ np.abs(Lam)) / gam
                 + np.trace(Pt.T @ Pt) / gam + d_O * quad(zO) + d_P * quad(zP))
    V = np.array(V)
    assert np.isfinite(V).all()
    assert V[-1] < (1 - 1e-7) * V[0]          # adaptation moved (observed: 1.1e-6 V0)
    assert np.diff(V).max() <= 1e-9 * V[0]    # never increased


# --- option known_wz_zero (rd3.py choice 9) and the high-gain instability it removes --------
# * The true Psi_2*, Psi_3* of (6.72) vanish on the integral errors w_z, so freezing those rows
#   at 0 keeps the error model (6.78) exact.
# * Plant = model, mu = 0: the frozen-time loop around a state with large integral-error
#   estimates (as in the VFA runs, /work/notes/closed_loop_debug.md) is unstable at a high
#   adaptation gain with the full regressor and stable with the rows frozen.


def _mimo_truth():
    d = rd3_design((1.0, 2.0, 1.0), True)
    Psi1T = np.zeros((2, 8))
    Psi1T[:, :2] = [[0.5, -0.4], [0.2, 0.3]]
    Psi3T = np.zeros((2, 8))
    Psi3T[:, 2:6] = [[0.3, -0.2, 0.1, 0.05], [-0.1, 0.25, 0.0, -0.1]]
    Lam = np.array([[0.8, 0.2], [-0.1, 0.6]])
    return d, Psi1T, Psi3T, Lam, true_parameters(d, Psi1T, Psi3T, Lam)


def test_rd3_true_psi23_vanish_on_integral_errors():
    """The true Psi_2*, Psi_3* vanish on w_z; the product law with known_wz_zero holds exactly
    these rows of Omega' (zero rate at random states, with and without sigma-modification),
    the other rows adapt."""
    d, _, _, _, tp = _mimo_truth()
    c, o = law_pair(d, known_wz_zero=True, gamma=2.0, mu_xi=0.0, mu_nu=0.0)
    rows = wz_rows(c)
    np.testing.assert_array_equal(rows, o._wz_rows)
    assert rows.size == 2 * d.plant.Bz.shape[1]
    assert np.abs(tp["Omega"]).max() > 0.05                      # nontrivial truth
    assert np.abs(tp["Omega"][rows]).max() < 1e-10               # ... but zero on w_z
    rng = np.random.default_rng(8)
    for cs in (c, make_controller("rd3", d, known_wz_zero=True, gamma=2.0, sigma=0.1,
                                  mu_xi=0.0, mu_nu=0.0)):
        for _ in range(5):
            xc = cs.initial_state() + 0.3 * rng.normal(size=cs.n_xc)
            dO = cs.unpack(cs.derivative(xc, rng.normal(size=3), rng.normal(size=2), 0.0))
            assert np.all(dO["Omega_p"][rows] == 0.0)
            assert np.abs(np.delete(dO["Omega_p"], rows, axis=0)).min() > 0


@pytest.mark.parametrize("leak", [0.0, 0.5])
def test_rd3_known_wz_zero_keeps_rows_and_error_model(leak):
    """Options known_wz_zero (choice 9) and ey0_leak (choice 10): the closed-loop e_y still
    equals C e'' of (6.78) with the independently computed true parameters."""
    d, _, _, Lam, tp = _mimo_truth()
    P = d.plant
    c, o = law_pair(d, gamma_omega=2.0, gamma_phi=2.0, mu_xi=0.3, mu_nu=0.3,
                    known_wz_zero=True, ey0_leak=leak)
    out, ey, ey_model = _closed_loop_vs_error_model(c, o, P, tp, Lam, cmd2)
    scale = np.abs(ey_model).max()
    assert scale > 1e-3
    _assert_error_model(c, o, P, tp, Lam, cmd2, np.abs(ey - ey_model).max() / scale)
    parts = [c.unpack(xc) for xc in out["xc"]]
    frozen = np.array([[p[k][wz_rows(c)] for k in ("Omega_p", "X1d_Omega", "X2_Omega")]
                       for p in parts])
    assert np.abs(frozen).max() == 0.0
    moved = np.abs(c.adaptive_parameters(out["xc"][-1]) - c.adaptive_parameters(out["xc"][0]))
    assert moved.max() > 1e-3
    if leak:
        ey0 = np.array([c.unpack(xc)["e_y0"] for xc in out["xc"]])
        ey0_int = np.array([c.unpack(xc)["e_y0"] for xc in
                            simulate(timed(make_controller(
                                         "rd3", d, gamma_omega=2.0, gamma_phi=2.0, mu_xi=0.3,
                                         mu_nu=0.3, known_wz_zero=True)),
                                     LinearPlant.from_augmented(tp["A_star"], P.B @ Lam, P.C,
                                                                P.Bz.shape[1]),
                                     cmd2, 4.0, 4e-3)["xc"]])
        assert np.abs(ey0 - ey0_int).max() > 1e-3 * np.abs(ey0_int).max()   # leak acts


def _vfa_rd3_equilibrium(gamma, known_wz_zero, z_cmd):
    """rd3 on the corrected (6.89) VFA plant with the table parameters, plant = model, at the
    steady state of the nominal loop for a constant command (e_y = 0, filters and tuners at
    rest, parameters nominal): ``(law, oracle, plant, x_p, xc)``."""
    import vfa.controller.tables  # noqa: F401  (registers rd3)
    from vfa.controller.design.designs import DESIGNS
    from vfa.controller.plants.vfa_plant import corrected_6_89
    from vfa.controller.tables import table_params

    if "vfa" not in _DESIGNS:
        P = corrected_6_89()
        _DESIGNS["vfa"] = DESIGNS["rd3"](P, **table_params("rd3", P))
    d = _DESIGNS["vfa"]
    P = d.plant
    n, k, a0 = P.n, P.Bz.shape[1], d.coeffs[2]
    c, o = law_pair(d, gamma_omega=gamma, gamma_phi=gamma, known_wz_zero=known_wz_zero,
                    mu_xi=0.0, mu_nu=0.0)
    x = -np.linalg.solve(P.A - P.B @ d.K, P.Bz @ z_cmd)          # (A - BK) x + Bz z_cmd = 0
    s = c.unpack(c.initial_state())
    s["x_m"], s["w_z"] = x, x[n - k:]
    s["chi_x"] = np.vstack([x / a0, np.zeros(n)])                  # pi(s) chi = x_m at rest
    u_bl = -d.K @ x
    s["chi_u"] = np.vstack([u_bl / a0, np.zeros_like(u_bl)])
    return c, o, LinearPlant.from_augmented(P.A, P.B, P.C, k), x[: n - k], c.pack(s)


def test_rd3_high_gain_instability_removed_by_known_wz_zero():
    """Equilibrium of the nominal loop (eta +1 deg, A_z +0.5 ft/s^2 held; e_y = 0): its
    linearization with adaptation on (mu = 0) is unstable with the full regressor - |xi|^2 is
    ~360, > 99 % from the integral-error entries (w_Az ~ -8 ft/s) - and stable when the
    Psi_2/Psi_3 rows on w_z are held at their true value 0 (measured: +0.79 vs 0 at gamma = 10;
    the full law is unstable already at gamma = 1, +0.017)."""
    z_cmd = np.array([np.radians(1.0), 0.5])
    worst = {}
    for flag in (False, True):
        c, o, plant, x_p, xc = _vfa_rd3_equilibrium(10.0, flag, z_cmd)
        y = plant.measure(x_p, None)
        sig = o.signals(0.0, xc, y, z_cmd, 0.0)
        assert np.abs(sig["e_y"]).max() < 1e-12                     # really at rest
        assert np.abs(c.derivative(xc, y, z_cmd, 0.0)).max() < 1e-9
        assert np.abs(sig["xc_dot"]).max() < 1e-9
        # product == oracle around the equilibrium (at rest xc_dot is round-off: compare u
        # there, and both at perturbed states, where the Jacobian below is taken)
        u, uo = c.output(xc, y, z_cmd, 0.0), sig["u"]
        assert np.abs(u - uo).max() <= AGREE * np.abs(uo).max()
        rng = np.random.default_rng(2)
        near = [(xc + 1e-4 * rng.normal(size=xc.size), y + 1e-4 * rng.normal(size=y.size),
                 z_cmd, 0.0) for _ in range(4)]
        assert max(agreement(c, o, near)) <= AGREE
        xi_r = np.delete(sig["xi"], wz_rows(c))
        assert xi_r @ xi_r < 0.01 * (sig["xi"] @ sig["xi"])
        J = closed_loop_jacobian(timed(c), plant, z_cmd=z_cmd, x0=x_p, xc0=xc)
        worst[flag] = np.linalg.eigvals(J).real.max()
    assert worst[False] > 0.1
    assert worst[True] < 1e-6


def _frozen_loop_margins(c, plant: LinearPlant, sched: float):
    """Return-difference margins of the snapshot loop (``vfa.sim.analysis.snapshot.frozen_loop``)
    with the controller frozen at its initial state."""
    from vfa.controller.analysis.margins import return_difference_margins
    from vfa.sim.analysis.snapshot import frozen_loop

    return return_difference_margins(frozen_loop(plant.A, plant.B, plant.Cy, c,
                                                 np.asarray(c.initial_state()), sched))


def test_rd3_vfa_ideal_parameters_follow_the_crm_but_leave_no_margin():
    """The rd3 VFA design (10 deg) on its own plant with fig6-1b's injected Lambda*, Theta_p*
    (nominal actuator): matched exactly in the coordinates w_u = Lambda* delta (6.46), so the
    ideal parameters of (6.71)/(6.72) exist - with them the plant follows the CRM to
    round-off, and their frozen loop has almost no margin (sim/NOTES.md "rd3 on fig6-1b and the
    ideal controller": why the
    fig6-1b end-of-run snapshot cannot come back to nominal)."""
    from vfa.sim.loop.controllers import build_design
    from vfa.sim.scenarios.scenario import load_scenario

    sc = load_scenario("fig6-1b-injected")
    d = build_design(sc.replace(controller=()), "rd3")      # fixed gains: the 10 deg design
    P = d.plant
    Lam = np.asarray(sc.uncertainty.Lambda, float)
    ThT = np.asarray(sc.uncertainty.Theta, float)
    Psi1T = np.zeros((P.m, P.n))
    Psi1T[:, :ThT.shape[1]] = Lam @ ThT  # surfaces Lambda* (delta + Theta_p*^T x_p)
    tp = true_parameters(d, Psi1T, np.zeros((P.m, P.n)), Lam)
    assert tp["res71"] < 1e-9 and tp["res72"] < 1e-9 and tp["psi1_support"] < 1e-9
    plant = LinearPlant.from_augmented(tp["A_star"], P.B @ Lam, P.C, P.Bz.shape[1])
    sched = np.radians(sc.plant.eta0_deg)

    def command(t):
        return np.array([0.02 * (1.0 - np.cos(0.5 * t)), 0.5 * np.sin(0.3 * t) ** 2])

    ideal, ideal_o = law_pair(d, adapt=False, Omega0=tp["Omega"], Phi0=tp["Phi"])
    out = simulate(timed(ideal), plant, command, 10.0, 5e-3, sched=sched)
    assert_agree(ideal, ideal_o, out, command, sched, every=10)
    ey = np.array([ideal_o.signals(t, xc, y, command(t), sched)["e_y"]
                   for t, xc, y in zip(out["t"], out["xc"], out["y"], strict=True)])
    assert np.abs(out["y"]).max() > 0.01  # the loop moves
    assert np.abs(ey).max() < 1e-10
    start = make_controller("rd3", d, adapt=False)  # Omega(0), Phi(0): the baseline
    assert np.abs(simulate(timed(start), plant, command, 10.0, 5e-3, sched=sched)["y"]
                  - out["y"]).max() > 1e-3  # ... which does not follow the CRM
    m0 = _frozen_loop_margins(make_controller("rd3", d, adapt=False, ey0_leak=0.1), plant, sched)
    ms = _frozen_loop_margins(make_controller("rd3", d, adapt=False, ey0_leak=0.1,
                                              Omega0=tp["Omega"], Phi0=tp["Phi"]), plant, sched)
    assert m0.pm_deg > 30.0  # measured 39.5 deg
    assert ms.pm_deg < 5.0 and -1.0 < ms.gm_db[0] and ms.gm_db[1] < 1.0  # measured 1.3 deg
