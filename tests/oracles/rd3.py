"""NumPy oracle of the rd3 law (6.50)-(6.66), tuners (6.80)-(6.86): the pre-refactor
implementation (equations and the eleven documented choices: ``vfa.controller.runtime.rd3``),
with the tuner in deviation coordinates and the held time scales ``g_Omega, g_Phi`` (choice
11): :meth:`RD3Controller.sample` sets them, :attr:`RD3Controller.exponential` declares the
tuner blocks whose linear part the loops integrate exactly (``oracles.etd``)."""

from __future__ import annotations

import numpy as np
from vfa.controller.runtime.config import RD3Config

from .base import ControllerBase, StateLayout, parameter_rate, sign_matrix
from .baseline import baseline_control_4_7
from .filters import SecondOrderFilter
from .tuner import HighOrderTuner

__all__ = ["RD3Controller", "f32_6_59", "f33_6_59", "product_pi"]


def product_pi(coeffs, P, dP, ddP, w, dw, ddw) -> np.ndarray:
    """:math:`\\pi(s)[P^T w]` by the product rule (choice 5 of the module docstring)."""
    a2, a1, a0 = coeffs
    return (a2 * (ddP.T @ w + 2.0 * dP.T @ dw + P.T @ ddw) + a1 * (dP.T @ w + P.T @ dw)
            + a0 * (P.T @ w))


def f32_6_59(B32, B3, a0, w, dw) -> np.ndarray:
    """:math:`F_3^2(w) = B_3^2\\dot w + B_3 a_2^0 w` (6.59)."""
    return B32 @ dw + a0 * (B3 @ w)


def f33_6_59(B3, coeffs, P, dP, ddP, w, dw, ddw) -> np.ndarray:
    """:math:`F_3^3(P^T w) = B_3\\pi(s)[P^T w]` (6.59)."""
    return B3 @ product_pi(coeffs, P, dP, ddP, w, dw, ddw)


def _mu_6_84(cfg: RD3Config, gains, key: str, gamma: float) -> float:
    """The tuner normalisation: given, or (6.84) of the design points scaled from the
    design's gamma to ``gamma`` (the largest over the points)."""
    given = getattr(cfg, key)
    if given is not None:
        return float(given)
    if not cfg.adapt or gamma == 0.0:
        return 0.0
    pts = getattr(gains, "points", None) or (gains.reference,)
    return max(float(p.extras[key]) * gamma / float(p.extras["gamma"]) for p in pts)


class RD3Controller(ControllerBase):
    """Adaptive controller of Section 6.3 (fixed or gain-scheduled gains)."""

    name = "rd3"
    feedthrough = True
    #: State components of the adaptation (first-order parameters and tuner states): what a
    #: frozen-parameter snapshot holds constant (``vfa.sim.analysis.snapshot``).
    adaptive_components = ("Omega_p", "X1d_Omega", "X2_Omega", "Phi_p", "X1d_Phi", "X2_Phi")

    def __init__(self, gains, config: RD3Config | None = None, names=None,
                 Omega0: np.ndarray | None = None, Phi0: np.ndarray | None = None):
        self.config = cfg = config or RD3Config()
        ref = gains.reference
        if len(ref.coeffs) != 3:
            raise ValueError(
                f"rd3 needs filter coefficients (a_2^2, a_2^1, a_2^0), got {ref.coeffs}")
        if ref.S is None or ref.Rinv is None:
            raise ValueError("rd3 needs S (6.53) and R^-1 (6.54) in the design")
        n, m, d, n_p = ref.n, ref.m, ref.d, ref.n_p
        B3, A = ref.B, ref.A
        scale = max(1.0, float(np.abs(B3).max()), float(np.abs(A @ B3).max()))
        if (np.abs(B3[:n_p]).max() > 1e-12 * scale or np.abs((A @ B3)[:n_p]).max() > 1e-12 * scale
                or np.abs(ref.Bz[:n_p]).max() > 0):
            raise ValueError("Assumption 6.5 / (6.65) structure violated: B_3, A B_3 and B_z must"
                             " vanish on the x_p rows (the support of Psi_1)")
        self.n_xi = m + n_p + 2 * n
        # rows of Omega (Psi2, Psi3 blocks) on the integral errors w_z (last d states of x_m)
        self._wz_rows = np.r_[m + n_p + n - d: m + n_p + n, m + n_p + 2 * n - d: self.n_xi]
        self.n_v = 3 * m
        self.mu_xi, self.mu_nu = (_mu_6_84(cfg, gains, k, g) for k, g in (
            ("mu_xi", cfg.gamma_omega), ("mu_nu", cfg.gamma_phi)))
        self.held = tuple(h for h, mu in (("g_Omega", self.mu_xi), ("g_Phi", self.mu_nu))
                          if mu > 0)
        layout = StateLayout((
            ("w_z", (d,)), ("x_m", (n,)),
            ("chi_u", (2, m)), ("chi_x", (2, n)), ("chi_e", (2, m)), ("chi_e12", (2, m)),
            ("e_y0", (n_p,)), ("chi_w", (2, m)), ("chi_w12", (2, m)),
            ("Omega_p", (self.n_xi, m)), ("X1d_Omega", (self.n_xi, m)),
            ("X2_Omega", (self.n_xi, m)),
            ("Phi_p", (self.n_v, m)), ("X1d_Phi", (self.n_v, m)), ("X2_Phi", (self.n_v, m)),
            *((h, (1,)) for h in self.held),
        ))
        super().__init__(gains, layout, names)
        self._sgn = sign_matrix(cfg, m)
        A_h = HighOrderTuner(*ref.coeffs).A_h
        self.exponential = tuple(((f"X1d_{w}", f"X2_{w}"), A_h, f"g_{w}")
                                 for w in ("Omega", "Phi") if f"g_{w}" in self.held)
        self._Omega0 = (np.vstack([np.eye(m), np.zeros((self.n_xi - m, m))]) if Omega0 is None
                        else np.asarray(Omega0, dtype=float))
        self._Phi0 = (np.vstack([np.zeros((2 * m, m)), np.eye(m)]) if Phi0 is None
                      else np.asarray(Phi0, dtype=float))

    # -- blocks ---------------------------------------------------------------------------
    def omega_blocks(self, Om: np.ndarray) -> dict[str, np.ndarray]:
        """Split :math:`\\Omega` (rows) into ``Lambda, Psi1, Psi2, Psi3``."""
        m, n_p, n = self._ref.m, self._ref.n_p, self._ref.n
        i0, i1, i2 = m, m + n_p, m + n_p + n
        return {"Lambda": Om[:i0], "Psi1": Om[i0:i1], "Psi2": Om[i1:i2], "Psi3": Om[i2:]}

    def phi_blocks(self, Ph: np.ndarray) -> dict[str, np.ndarray]:
        """Split :math:`\\Phi` (rows) into ``psi1, psi2, Lambda_phi_T`` (the last block is
        :math:`\\Lambda_\\phi^T`)."""
        m = self._ref.m
        return {"psi1": Ph[:m], "psi2": Ph[m: 2 * m], "Lambda_phi_T": Ph[2 * m:]}

    def initial_parts(self):
        z = {k: np.zeros(shape) for k, shape in self._layout.shapes.items()}
        return {**z, "Omega_p": self._Omega0, "Phi_p": self._Phi0,
                **{h: np.ones(1) for h in self.held}}

    def adaptive_parameters(self, xc: np.ndarray) -> np.ndarray:
        """Tuner outputs :math:`\\Omega = \\Omega' + D_1`, :math:`\\Phi` (flattened)."""
        s = self.unpack(xc)
        return np.concatenate([(s["Omega_p"] + s["X1d_Omega"]).ravel(),
                               (s["Phi_p"] + s["X1d_Phi"]).ravel()])

    def _g(self, s, which: str) -> float:
        return float(s[f"g_{which}"][0]) if f"g_{which}" in self.held else 1.0

    def sample(self, xc: np.ndarray) -> np.ndarray:
        """``xc`` with the held time scales set to (6.83) at this state (choice 11)."""
        if not self.held:
            return np.asarray(xc, dtype=float).copy()
        sig = self.signals(0.0, xc, np.zeros(self._ref.p), np.zeros(self._ref.d), 0.0)
        s = self.unpack(xc)
        a2, a1, a0 = self._ref.coeffs
        for which, mu, w in (("Omega", self.mu_xi, sig["xi"]), ("Phi", self.mu_nu, sig["v"])):
            if f"g_{which}" in self.held:
                s[f"g_{which}"] = np.array([HighOrderTuner(a2, a1, a0, mu).gain(w)])
        return self.pack(s)

    # -- the law --------------------------------------------------------------------------
    def signals(self, t, xc, y, z_cmd, sched) -> dict[str, np.ndarray]:
        """All internal signals of (6.50)-(6.66), (6.80)-(6.86) (evaluation, tests, logging)."""
        M = self.gains.at(sched)
        cf = M.coeffs
        a2, a1, a0 = cf
        flt = SecondOrderFilter(a2, a1, a0)
        tO = HighOrderTuner(a2, a1, a0, self.mu_xi)
        tP = HighOrderTuner(a2, a1, a0, self.mu_nu)
        cfg = self.config
        s = self.unpack(xc)
        m, n_p = M.m, M.n_p
        A, B3, C, L = M.A, M.B, M.C, M.L
        B32 = A @ B3 * a2 + B3 * a1                                    # (6.60)
        Lp = L[:n_p]
        x_m, w_z = s["x_m"], s["w_z"]
        y_p, z = self.split_measurements(y)
        z_cmd = np.asarray(z_cmd, dtype=float).ravel()
        e_y = self.augmented_output(y_p, w_z) - C @ x_m                # (6.61)
        e_sy = (M.Rinv @ (M.S @ e_y))[:m]                              # (6.61), choice 6
        u_bl = baseline_control_4_7(M.K, x_m)                          # (6.51)
        x_mp = x_m[:n_p]
        e_y0 = s["e_y0"]
        # filtered baseline signals (6.66)
        cu, cx = s["chi_u"], s["chi_x"]
        ub = (cu[0], cu[1], flt.chi_ddot(cu, u_bl))                    # 1/pi u_bl, 2 derivs
        xb1_0, xb1_1 = flt.out1(cx), flt.out1_d1(cx, x_m)              # pi^1/pi x_m
        xb2 = (flt.out2(cx), flt.out2_d1(cx), flt.out2_d2(cx, x_m))    # pi^0/pi x_m
        xi = np.concatenate([ub[0], -x_mp, -xb1_0, -xb2[0]])           # (6.79)
        # Omega tuner: value and two derivatives (6.80)-(6.83), g held (choice 11)
        g_xi = self._g(s, "Omega")
        D1O, X2O, OmP = s["X1d_Omega"], s["X2_Omega"], s["Omega_p"]
        Om, dOm, _ = tO.derivatives(D1O, X2O, OmP, g_xi, 0.0)
        bO, bdO = self.omega_blocks(Om), self.omega_blocks(dOm)
        # omega = s[Psi1^T e_y0] (6.62)
        de_y0 = Lp @ e_y - cfg.ey0_leak * e_y0                       # choice 10
        omega = bdO["Psi1"].T @ e_y0 + bO["Psi1"].T @ de_y0
        # filtered error signals (6.61), (6.62)
        ce, ce12, cw, cw12 = s["chi_e"], s["chi_e12"], s["chi_w"], s["chi_w12"]
        e1 = (flt.out1(ce), flt.out1_d1(ce, e_sy))
        e2 = (flt.out2(ce), flt.out2_d1(ce), flt.out2_d2(ce, e_sy))
        e12_01 = (flt.out2(ce12), flt.out2_d1(ce12))
        w1 = (flt.out1(cw), flt.out1_d1(cw, omega))
        w12_01 = (flt.out2(cw12), flt.out2_d1(cw12))
        v = np.concatenate([-(e1[0] + e12_01[0] + w12_01[0]), -e2[0], -w1[0]])      # (6.79)
        v_d = np.concatenate([-(e1[1] + e12_01[1] + w12_01[1]), -e2[1], -w1[1]])
        # Phi tuner: value and two derivatives
        g_v = self._g(s, "Phi")
        Ph, dPh, ddPh = tP.derivatives(s["X1d_Phi"], s["X2_Phi"], s["Phi_p"], g_v,
                                       tP.gain_rate(v, v_d))
        bP, bdP, bddP = self.phi_blocks(Ph), self.phi_blocks(dPh), self.phi_blocks(ddPh)
        psi1 = (bP["psi1"], bdP["psi1"], bddP["psi1"])
        psi2 = (bP["psi2"], bdP["psi2"], bddP["psi2"])
        LphT = (bP["Lambda_phi_T"], bdP["Lambda_phi_T"])
        # recursive adaptation signals
        s1 = psi1[0].T @ e1[0]
        s1_d = psi1[1].T @ e1[0] + psi1[0].T @ e1[1]                   # s[psi1^T e^[1]]
        e12 = (*e12_01, flt.out2_d2(ce12, s1_d))
        s2 = LphT[0].T @ w1[0]
        s2_d = LphT[1].T @ w1[0] + LphT[0].T @ w1[1]                   # s[Lambda_phi w^[1]]
        w12 = (*w12_01, flt.out2_d2(cw12, s2_d))
        F_L = (f32_6_59(B32, B3, a0, s1, s1_d) + f33_6_59(B3, cf, *psi1, *e12)
               + f33_6_59(B3, cf, *psi2, *e2))                         # (6.57)
        F_xm = f32_6_59(B32, B3, a0, s2, s2_d) + f33_6_59(B3, cf, *psi1, *w12)  # (6.58)
        d_x_m = A @ x_m + B3 @ u_bl + M.Bz @ z_cmd + L @ e_y + F_L + F_xm       # (6.52)
        # Omega second derivative (needs d xi/dt, hence d x_m/dt)
        xi_d = np.concatenate([ub[1], -d_x_m[:n_p], -xb1_1, -xb2[1]])
        _, _, ddOm = tO.derivatives(D1O, X2O, OmP, g_xi, tO.gain_rate(xi, xi_d))
        bddO = self.omega_blocks(ddOm)
        xb1 = (xb1_0, xb1_1, flt.out1_d2(cx, d_x_m))
        # control (6.63)
        blk = lambda k: (bO[k], bdO[k], bddO[k])  # noqa: E731
        dx_mp = d_x_m[:n_p]
        r0, r1 = x_mp - e_y0, dx_mp - de_y0                             # x_mp - e_y0 and rate
        r2 = A[:n_p] @ d_x_m + cfg.ey0_leak * de_y0                     # choices 3, 10
        P1, dP1, ddP1 = blk("Psi1")
        U_psi1 = (a2 * (ddP1.T @ r0 + 2.0 * dP1.T @ r1 + P1.T @ r2) + a1 * (dP1.T @ r0 + P1.T @ r1)
                  + a0 * (P1.T @ x_mp))
        u = (product_pi(cf, *blk("Lambda"), *ub) - product_pi(cf, *blk("Psi2"), *xb1)
             - product_pi(cf, *blk("Psi3"), *xb2) - U_psi1)
        # adaptive laws (6.86) (+ projection / sigma-modification (6.92))
        vS = M.S_m @ e_y
        d_OmP = parameter_rate("Omega", OmP, -np.outer(xi, vS) @ self._sgn, cfg.gamma_omega, cfg)
        if cfg.known_wz_zero:                                          # choice 9
            d_OmP[self._wz_rows] = 0.0
        d_PhP = parameter_rate("Phi", s["Phi_p"], -np.outer(v, vS), cfg.gamma_phi, cfg)
        dD1O, dX2O = tO.rhs(D1O, X2O, d_OmP, g_xi)
        dD1P, dX2P = tP.rhs(s["X1d_Phi"], s["X2_Phi"], d_PhP, g_v)
        xc_dot = self.pack({
            "w_z": z - z_cmd, "x_m": d_x_m,
            "chi_u": flt.rhs(cu, u_bl), "chi_x": flt.rhs(cx, x_m), "chi_e": flt.rhs(ce, e_sy),
            "chi_e12": flt.rhs(ce12, s1_d), "e_y0": de_y0, "chi_w": flt.rhs(cw, omega),
            "chi_w12": flt.rhs(cw12, s2_d),
            "Omega_p": d_OmP, "X1d_Omega": dD1O, "X2_Omega": dX2O,
            "Phi_p": d_PhP, "X1d_Phi": dD1P, "X2_Phi": dX2P,
            **{h: np.zeros(1) for h in self.held},
        })
        return {"u": u, "u_bl": u_bl, "e_y": e_y, "e_sy": e_sy, "xi": xi, "v": v,
                "Omega": Om, "Phi": Ph, "omega": omega, "F_L": F_L, "F_xm": F_xm,
                "xc_dot": xc_dot}

    def evaluate(self, t, xc, y, z_cmd, sched):
        """Return ``(u, xc_dot)``."""
        sig = self.signals(t, xc, y, z_cmd, sched)
        return sig["u"], sig["xc_dot"]
