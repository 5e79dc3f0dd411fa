"""NumPy oracle of the rd1 law (4.6)-(4.11), projection (4.56): the pre-refactor
implementation (equations and choices: ``vfa.controller.runtime.rd1``)."""

from __future__ import annotations

import numpy as np
from vfa.controller.runtime.config import RD1Config

from .base import ControllerBase, StateLayout, parameter_rate, sign_matrix
from .baseline import baseline_control_4_7, observer_rhs_4_8

__all__ = ["RD1Controller", "adaptive_control_4_9", "adaptive_laws_4_11"]


def adaptive_control_4_9(Lambda, Theta, u_bl, phi) -> np.ndarray:
    """:math:`u = u_{bl} + u_{ad} = \\Lambda^T u_{bl} - \\Theta^T \\Phi` ((4.6) with (4.9))."""
    return Lambda.T @ u_bl - Theta.T @ phi


def adaptive_laws_4_11(phi, u_bl, e_y, S1, sgn):
    """Unscaled directions of (4.11): ``(Phi e_y^T S_1^T sign, -u_bl e_y^T S_1^T sign)``
    (the rates are ``Gamma`` times these)."""
    v = S1 @ e_y
    return np.outer(phi, v) @ sgn, -np.outer(u_bl, v) @ sgn


class RD1Controller(ControllerBase):
    """Adaptive output-feedback controller of Section 4.2 (fixed or gain-scheduled gains)."""

    name = "rd1"
    feedthrough = False
    parameter_components = ("Theta", "Lambda")

    def __init__(self, gains, config: RD1Config | None = None, names=None,
                 Theta0: np.ndarray | None = None, Lambda0: np.ndarray | None = None):
        self.config = config or RD1Config()
        ref = gains.reference
        if ref.S is None:
            raise ValueError("rd1 controller needs the output mixing S (4.16) in the design")
        self.n_phi = ref.n_p if self.config.regressor == "x_p" else ref.n
        layout = StateLayout((("w_z", (ref.d,)), ("x_m", (ref.n,)),
                              ("Theta", (self.n_phi, ref.m)), ("Lambda", (ref.m, ref.m))))
        super().__init__(gains, layout, names)
        self._sgn = sign_matrix(self.config, ref.m)
        self._Theta0 = np.zeros((self.n_phi, ref.m)) if Theta0 is None else np.asarray(Theta0)
        self._Lambda0 = np.eye(ref.m) if Lambda0 is None else np.asarray(Lambda0)

    def initial_parts(self):
        return {"Theta": self._Theta0, "Lambda": self._Lambda0}

    def regressor(self, x_m: np.ndarray) -> np.ndarray:
        """:math:`\\Phi(x_{mp})` of (4.9)."""
        return x_m[: self.n_phi]

    def output(self, t, xc, y, z_cmd, sched):
        """``u`` of (4.6)/(4.9) (no feedthrough)."""
        M = self.gains.at(sched)
        s = self.unpack(xc)
        u_bl = baseline_control_4_7(M.K, s["x_m"])
        return adaptive_control_4_9(s["Lambda"], s["Theta"], u_bl, self.regressor(s["x_m"]))

    def evaluate(self, t, xc, y, z_cmd, sched):
        """Return ``(u, xc_dot)``."""
        M = self.gains.at(sched)
        s = self.unpack(xc)
        x_m = s["x_m"]
        u_bl = baseline_control_4_7(M.K, x_m)
        phi = self.regressor(x_m)
        u = adaptive_control_4_9(s["Lambda"], s["Theta"], u_bl, phi)
        y_p, z = self.split_measurements(y)
        z_cmd = np.asarray(z_cmd, dtype=float).ravel()
        e_y = self.augmented_output(y_p, s["w_z"]) - M.C @ x_m
        dx = observer_rhs_4_8(M, x_m, u_bl, z_cmd, e_y)
        d_theta, d_lambda = adaptive_laws_4_11(phi, u_bl, e_y, M.S_m, self._sgn)
        cfg = self.config
        rates = {
            "w_z": z - z_cmd,
            "x_m": dx,
            "Theta": parameter_rate("Theta", s["Theta"], d_theta, cfg.gamma_theta, cfg),
            "Lambda": parameter_rate("Lambda", s["Lambda"], d_lambda, cfg.gamma_lambda, cfg),
        }
        return u, self.pack(rates)
