"""rd2 law (5.5)-(5.11), (5.25) against the thesis' error model (5.22)-(5.24) and the
Lyapunov function of Theorem 5.1 (independent formulations of the same law).

The product law (``make_controller``) runs in the oracle's linear RK4 loop
(``oracles.linear_loop`` via ``oracles.adapter.timed``). The internal signals the error model
needs (``xi``, ``e_bar``, ``e_y``) come from the NumPy oracle law (``oracles.factory``) at the
product's states; at every sampled state the product's ``(u, xc_dot)`` is checked to equal the
oracle's (1e-12 relative), so the identities hold for the product law."""

from __future__ import annotations

import numpy as np
import pytest
from oracles.adapter import agreement, timed
from oracles.factory import make_oracle
from oracles.linear_loop import LinearPlant, closed_loop_jacobian, simulate
from vfa.controller.design.rd_general import design_rd
from vfa.controller.plants.plant import Plant
from vfa.controller.runtime import make_controller

#: product vs oracle: max relative difference of u and of xc_dot (per array, to its max)
AGREE = 1e-12


def small_rd2_plant(tau: float = 0.5) -> Plant:
    """x = [alpha, q, w_u, w_z]: 2-state airframe, first-order actuator (5.2), A_z integral."""
    A = np.zeros((4, 4))
    A[:2, :2] = [[-1.0, 1.0], [-4.0, -0.5]]
    A[:2, 2] = [-0.1, 3.0]
    A[2, 2] = -1.0 / tau
    A[3, :3] = [-10.0, 0.0, -1.0]
    B = np.array([[0.0], [0.0], [1.0 / tau], [0.0]])
    B1 = np.array([[-0.1], [3.0], [0.0], [-1.0]])
    C = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    Bz = np.array([[0.0], [0.0], [0.0], [-1.0]])
    return Plant(A=A, B=B, C=C, B1=B1, Bz=Bz, Cz=A[3:].copy(), Dz=np.zeros((1, 1)),
                 state_names=("alpha", "q", "w_u", "w_Az"), input_names=("u",),
                 output_names=("q", "w_Az"))


def mimo_rd2_plant() -> Plant:
    """(5.3) with m = 2, p = 3 (q and two integral errors), x_p of 2 states."""
    tau = np.array([0.5, 0.8])
    n = 6
    A = np.zeros((n, n))
    A[:2, :2] = [[-1.0, 1.0], [-4.0, -0.5]]
    Bp = np.array([[-0.1, 0.2], [3.0, -1.5]])
    Dz = np.array([[-1.0, 0.3], [0.0, 0.0]])
    A[:2, 2:4] = Bp
    A[2:4, 2:4] = -np.diag(1 / tau)
    A[4:, :2] = [[-10.0, 0.0], [1.0, 0.5]]
    A[4:, 2:4] = Dz
    B = np.vstack([np.zeros((2, 2)), np.diag(1 / tau), np.zeros((2, 2))])
    B1 = np.vstack([Bp, np.zeros((2, 2)), Dz])
    C = np.zeros((3, n))
    C[0, 1] = C[1, 4] = C[2, 5] = 1.0
    Bz = np.vstack([np.zeros((4, 2)), -np.eye(2)])
    return Plant(A=A, B=B, C=C, B1=B1, Bz=Bz, Cz=A[4:].copy(), Dz=np.zeros((2, 2)))


@pytest.fixture(scope="module")
def design():
    return design_rd(small_rd2_plant(), 2)


@pytest.fixture(scope="module")
def mimo_design():
    return design_rd(mimo_rd2_plant(), 2)


def true_parameters(d, Psi1T, Psi2T, Lam):
    """Omega*, psi* and L* of (5.18)-(5.22) from the true uncertainty (independent algebra)."""
    P = d.plant
    A, B = P.A, P.B
    a1, a0 = d.coeffs
    n, m, p = P.n, P.m, P.p
    A_star = A + P.B1 @ Psi1T + B @ Psi2T
    B1s = A_star @ B * a1 + B * a0                  # (5.19)
    B22 = B * a1                                    # Lemma 5.2
    X, *_ = np.linalg.lstsq(np.hstack([B1s, B22]), A_star - A, rcond=None)
    resid = np.linalg.norm(np.hstack([B1s, B22]) @ X - (A_star - A))
    Lam_inv = np.linalg.inv(Lam)
    Psi1bT, Psi2bT = Lam_inv @ X[:m], Lam_inv @ X[m:]
    Omega_star = np.vstack([Lam_inv.T, Psi1bT.T, Psi2bT.T])   # rows of Omega (5.8)
    psi1T = Psi2T @ B                                # B_2^{1*} - B_2^1 = B_2^2 psi^T (5.20)
    psi_star = np.vstack([psi1T.T, np.zeros((p - m, m))])
    B1 = A @ B * a1 + B * a0
    L_star = d.L + np.hstack([B1s - B1, np.zeros((n, p - m))]) @ d.Rinv @ d.S   # (5.21)
    return dict(A_star=A_star, B1s=B1s, Omega=Omega_star, psi=psi_star, L_star=L_star,
                resid=resid, B1=B1, Psi1bT=Psi1bT)


def smooth_cmd(t):
    return np.array([0.5 * (1.0 - np.cos(0.7 * t)) + 0.3 * np.sin(0.31 * t) ** 2])


@pytest.mark.parametrize("mimo", [False, True])
def test_rd2_error_model_identity(design, mimo_design, mimo):
    """e_y of the closed loop = C e_mx of (5.23) driven by the logged parameter errors,
    and e_mx = e_x - B_2 a_1^1 (Lambda* Omega~^T xi - psi~^T e_bar - Lambda* Psi1b*^T x_m)
    (Lemma 3.3, (3.18); the Psi1b* term enters (5.22) through B_2^{1*} directly)."""
    d = mimo_design if mimo else design
    P = d.plant
    if mimo:
        Psi1T = np.zeros((2, 6))
        Psi1T[:, :2] = [[0.4, -0.3], [0.1, 0.2]]
        Psi2T = np.zeros((2, 6))
        Psi2T[:, 2:4] = [[0.5, -0.2], [0.1, 0.3]]
        Lam = np.array([[0.8, 0.2], [-0.1, 0.6]])
        smooth = lambda t: np.concatenate([smooth_cmd(t), 0.5 * smooth_cmd(1.3 * t)])  # noqa: E731
    else:
        Psi1T = np.array([[0.4, -0.3, 0.0, 0.0]])
        Psi2T = np.array([[0.0, 0.0, 0.5, 0.0]])
        Lam = np.array([[0.6]])
        smooth = smooth_cmd
    tp = true_parameters(d, Psi1T, Psi2T, Lam)
    assert tp["resid"] < 1e-12                      # Assumptions 5.4/5.5 hold
    assert np.allclose(P.C @ tp["B1s"], P.C @ tp["B1"])  # C B_2^{1*} = C B_2^1 (S is exact)
    c = make_controller("rd2", d, gamma_omega=3.0, gamma_psi=3.0)
    o = make_oracle("rd2", d, gamma_omega=3.0, gamma_psi=3.0)
    plant = LinearPlant.from_augmented(tp["A_star"], P.B @ Lam, P.C, P.Bz.shape[1])
    a1, _ = d.coeffs
    A_L = tp["A_star"] - tp["L_star"] @ P.C
    n = P.n

    def analysis(t, x, xc, y, u, e):
        sig = o.signals(t, xc, y, smooth(t), 0.0)
        s = c.unpack(xc)
        w = (Lam @ (s["Omega"] - tp["Omega"]).T @ sig["xi"]
             - (s["psi"] - tp["psi"]).T @ sig["e_bar"])
        return A_L @ e + tp["B1s"] @ w

    out = simulate(timed(c), plant, smooth, 6.0, 2e-3, extra_rhs=analysis, extra0=np.zeros(n))
    e_y, e_mx = [], out["extra"]
    gap = []
    ks = range(0, out["t"].size, 50)
    assert max(agreement(c, o, [(out["xc"][k], out["y"][k], smooth(out["t"][k]), 0.0)
                                for k in ks])) <= AGREE
    for k in ks:
        t, xc, y = out["t"][k], out["xc"][k], out["y"][k]
        sig = o.signals(t, xc, y, smooth(t), 0.0)
        s = c.unpack(xc)
        x_true = np.concatenate([out["x"][k], s["w_z"]])
        e_x = x_true - s["x_m"]
        w = (Lam @ (s["Omega"] - tp["Omega"]).T @ sig["xi"]
             - (s["psi"] - tp["psi"]).T @ sig["e_bar"] - Lam @ tp["Psi1bT"] @ s["x_m"])
        gap.append(np.abs(e_x - P.B @ (a1 * w) - e_mx[k]).max())
        e_y.append(np.abs(sig["e_y"] - P.C @ e_mx[k]).max())
    scale = np.abs(out["xc"][:, c.layout.slice("x_m")]).max()
    ey_scale = max(np.abs(P.C @ e_mx.T).max(), 1e-12)
    assert ey_scale > 1e-3 * scale                   # the parameter errors do excite e_y
    assert max(e_y) < 1e-6 * ey_scale
    assert max(gap) < 1e-6 * max(np.abs(e_mx).max(), 1e-12)
    # the adaptive parameters moved (the test exercised the adaptation)
    p0, p1 = c.adaptive_parameters(out["xc"][0]), c.adaptive_parameters(out["xc"][-1])
    assert np.abs(p1 - p0).max() > 1e-3


def test_rd2_lyapunov_decreases(design):
    """Theorem 5.1 with Psi* = 0: V = e^T P e + tr(Omega~^T Gamma^-1 Omega~ Lambda*)
    + tr(psi~^T Gamma_psi^-1 psi~) is non-increasing (P = D2's certificate, P B_2^1 = C^T S_2^T).
    """
    d = design
    P = d.plant
    assert d.spr.certified
    assert np.allclose(d.P @ d.B_paths[0], P.C.T @ d.S_m.T, atol=1e-8 * np.abs(d.P).max())
    Lam = np.array([[0.5]])
    g_om, g_psi = 2.0, 1.5
    c = make_controller("rd2", d, gamma_omega=g_om, gamma_psi=g_psi)
    o = make_oracle("rd2", d, gamma_omega=g_om, gamma_psi=g_psi)
    plant = LinearPlant.from_augmented(P.A, P.B @ Lam, P.C, 1)
    m = P.m
    n_xi = c.shapes["Omega"][0]
    Omega_star = np.vstack([np.linalg.inv(Lam), np.zeros((n_xi - m, m))])
    a1, _ = d.coeffs
    cmd = lambda t: np.array([1.0 if (t % 10) < 5 else -0.5])  # noqa: E731
    out = simulate(timed(c), plant, cmd, 20.0, 2e-3)
    V = []
    ks = range(0, out["t"].size, 5)
    assert max(agreement(c, o, [(out["xc"][k], out["y"][k], cmd(out["t"][k]), 0.0)
                                for k in ks])) <= AGREE
    for k in ks:
        t, xc, y = out["t"][k], out["xc"][k], out["y"][k]
        sig = o.signals(t, xc, y, cmd(t), 0.0)
        s = c.unpack(xc)
        Om_t, psi_t = s["Omega"] - Omega_star, s["psi"]
        e_x = np.concatenate([out["x"][k], s["w_z"]]) - s["x_m"]
        e_mx = e_x - P.B @ (a1 * (Lam @ Om_t.T @ sig["xi"] - psi_t.T @ sig["e_bar"]))
        V.append(e_mx @ d.P @ e_mx + np.trace(Om_t.T @ Om_t @ Lam) / g_om
                 + np.trace(psi_t.T @ psi_t) / g_psi)
    V = np.array(V)
    assert V[0] > 0.2 and V[-1] < 0.99 * V[0]
    assert np.diff(V).max() < 1e-7 * V[0]


def test_rd2_adaptation_off_equals_baseline(design):
    """With adaptation off and nominal parameters the rd2 loop contains the baseline loop:
    every eigenvalue of baseline (= eig(A-BK) U eig(A-LC)) appears, the rest are filter
    poles (-a_1^0/a_1^1) and frozen parameters (0)."""
    d = design
    P = d.plant
    plant = LinearPlant.from_augmented(P.A, P.B, P.C, 1)
    c = make_controller("rd2", d, adapt=False)
    ev = np.linalg.eigvals(closed_loop_jacobian(timed(c), plant))
    sep = np.concatenate([np.linalg.eigvals(P.A - P.B @ d.K), np.linalg.eigvals(P.A - d.L @ P.C)])
    a1, a0 = d.coeffs
    extra = [-a0 / a1] * (P.m + P.n + P.p) + [0.0] * (c.shapes["Omega"][0] * P.m + P.p * P.m)
    want = np.sort_complex(np.concatenate([sep, extra]))
    assert ev.size == want.size
    got = np.sort_complex(ev)
    # match each expected eigenvalue to a computed one (multiplicities make sorting fragile)
    rem = list(got)
    for w in want:
        i = int(np.argmin([abs(w - g) for g in rem]))
        assert abs(w - rem[i]) < 1e-5 * max(1.0, abs(w)), (w, rem[i])
        rem.pop(i)
