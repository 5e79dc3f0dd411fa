"""NumPy oracle of the rd2 law (5.5)-(5.11), (5.25): the pre-refactor implementation
(equations and choices: ``vfa.controller.runtime.rd2``)."""

from __future__ import annotations

import numpy as np
from vfa.controller.runtime.config import RD2Config

from .base import ControllerBase, StateLayout, parameter_rate
from .baseline import baseline_control_4_7
from .filters import FirstOrderFilter

__all__ = ["RD2Controller", "crm_rhs_5_9", "adaptive_laws_5_25"]


def crm_rhs_5_9(M, x_m, u_bl, pi_psi_e, z_cmd, e_y) -> np.ndarray:
    """(5.9): :math:`A x_m + B_2 u_{bl} + B_2\\pi(s)[\\psi_2^{1T}\\bar e_{sy}] + B_z z_{cmd} +
    L e_y` (``pi_psi_e`` is the already evaluated :math:`\\pi(s)[\\cdot]`)."""
    return M.A @ x_m + M.B @ (u_bl + pi_psi_e) + M.Bz @ z_cmd + M.L @ e_y


def adaptive_laws_5_25(xi, e_bar, e_y, S2):
    """Unscaled directions of (5.25): ``(-xi e_y^T S_2^T, e_bar e_y^T S_2^T)``."""
    v = S2 @ e_y
    return -np.outer(xi, v), np.outer(e_bar, v)


class RD2Controller(ControllerBase):
    """Adaptive controller of Section 5.2 (fixed or gain-scheduled gains)."""

    name = "rd2"
    feedthrough = True
    parameter_components = ("Omega", "psi")

    def __init__(self, gains, config: RD2Config | None = None, names=None,
                 Omega0: np.ndarray | None = None, psi0: np.ndarray | None = None):
        self.config = config or RD2Config()
        ref = gains.reference
        if len(ref.coeffs) != 2:
            raise ValueError(f"rd2 needs filter coefficients (a_1^1, a_1^0), got {ref.coeffs}")
        if ref.S is None or ref.Rinv is None:
            raise ValueError("rd2 needs S (5.13) and R^-1 (5.14) in the design")
        n, m, p, d = ref.n, ref.m, ref.p, ref.d
        self.n_xi = m + 2 * n
        layout = StateLayout((
            ("w_z", (d,)), ("x_m", (n,)),
            ("chi_u", (m,)), ("chi_x", (n,)), ("chi_e", (p,)),
            ("Omega", (self.n_xi, m)), ("psi", (p, m)),
        ))
        super().__init__(gains, layout, names)
        self._Omega0 = (np.vstack([np.eye(m), np.zeros((2 * n, m))]) if Omega0 is None
                        else np.asarray(Omega0, dtype=float))
        self._psi0 = np.zeros((p, m)) if psi0 is None else np.asarray(psi0, dtype=float)

    def initial_parts(self):
        return {"Omega": self._Omega0, "psi": self._psi0}

    def signals(self, t, xc, y, z_cmd, sched) -> dict[str, np.ndarray]:
        """All internal signals of (5.5)-(5.11), (5.25) (for evaluation, tests and logging)."""
        M = self.gains.at(sched)
        a1, a0 = M.coeffs
        flt = FirstOrderFilter(a1, a0)
        s = self.unpack(xc)
        cfg = self.config
        x_m = s["x_m"]
        y_p, z = self.split_measurements(y)
        z_cmd = np.asarray(z_cmd, dtype=float).ravel()
        e_y = self.augmented_output(y_p, s["w_z"]) - M.C @ x_m            # (5.10)
        e_sy = M.Rinv @ (M.S @ e_y)                                       # (5.10)
        u_bl = baseline_control_4_7(M.K, x_m)                             # (5.6)
        # filters (5.11)
        d_chi_u = flt.rhs(s["chi_u"], u_bl)
        d_chi_x = flt.rhs(s["chi_x"], x_m)
        d_chi_e = flt.rhs(s["chi_e"], e_sy)
        u_bar, x_bar, e_bar = s["chi_u"], a1 * s["chi_x"], a1 * s["chi_e"]
        d_e_bar = a1 * d_chi_e
        xi = np.concatenate([u_bar, -x_m, -x_bar])                        # (5.8)
        # adaptive laws (5.25)
        g_om, g_psi = adaptive_laws_5_25(xi, e_bar, e_y, M.S_m)
        d_Omega = parameter_rate("Omega", s["Omega"], g_om, cfg.gamma_omega, cfg)
        d_psi = parameter_rate("psi", s["psi"], g_psi, cfg.gamma_psi, cfg)
        # CRM (5.9) with pi(s)[psi^T e_bar] by the product rule
        psi = s["psi"]
        pi_psi_e = a1 * (d_psi.T @ e_bar + psi.T @ d_e_bar) + a0 * (psi.T @ e_bar)
        d_x_m = crm_rhs_5_9(M, x_m, u_bl, pi_psi_e, z_cmd, e_y)
        # control (5.7): u = pi(s)[Omega^T xi]
        d_xi = np.concatenate([d_chi_u, -d_x_m, -a1 * d_chi_x])
        Om = s["Omega"]
        u = a1 * (d_Omega.T @ xi + Om.T @ d_xi) + a0 * (Om.T @ xi)
        return {
            "u": u, "u_bl": u_bl, "e_y": e_y, "e_sy": e_sy, "e_bar": e_bar, "xi": xi,
            "d_xi": d_xi,
            "xc_dot": self.pack({
                "w_z": z - z_cmd, "x_m": d_x_m, "chi_u": d_chi_u, "chi_x": d_chi_x,
                "chi_e": d_chi_e, "Omega": d_Omega, "psi": d_psi,
            }),
        }

    def evaluate(self, t, xc, y, z_cmd, sched):
        """Return ``(u, xc_dot)``."""
        sig = self.signals(t, xc, y, z_cmd, sched)
        return sig["u"], sig["xc_dot"]
