"""Relative-degree-one adaptive SPR/LTR controller (4.6)-(4.11), with projection (4.56).

.. math::

    u &= u_{bl} + u_{ad},\\quad u_{bl} = -K x_m &(4.6),(4.7)\\\\
    \\dot x_m &= A x_m + B u_{bl} + B_z z_{cmd} + L_\\rho (y - C x_m) &(4.8)\\\\
    u_{ad} &= -u_{bl} + \\Lambda^T u_{bl} - \\Theta^T \\Phi(x_{mp}) &(4.9)\\\\
    \\dot\\Theta &= \\Gamma_\\theta \\Phi(x_{mp}) e_y^T S_1^T \\mathrm{sign}(\\Lambda^*),\\quad
    \\dot\\Lambda = -\\Gamma_\\lambda u_{bl} e_y^T S_1^T \\mathrm{sign}(\\Lambda^*) &(4.11)

with :math:`e_y = y - C x_m`, ``y = [y_p; w_z]`` (integral errors are controller states,
:math:`\\dot w_z = z - z_{cmd}`), :math:`\\Phi(x_{mp}) = x_{mp}` (first ``n_p`` observer
states; ``regressor="x"`` uses all of ``x_m``), :math:`\\Lambda` the estimate of
:math:`\\Lambda^{*-1}` (starts at ``I``) and :math:`\\Theta` of :math:`\\Theta^{*}` (starts at 0).
With projection, :math:`\\dot\\Theta = \\mathrm{Proj}_{\\Gamma}(\\Theta, \\cdot)` column-wise
(:mod:`.projection`); sigma-modification is available as an option (6.92).

The error model (4.10) and the Lyapunov function of the proof of Lemma 4.1/Theorem 4.1,
:math:`V = e_x^T P e_x
+ \\mathrm{tr}(\\tilde\\Lambda^T\\Gamma_\\lambda^{-1}\\tilde\\Lambda|\\Lambda^*|)
+ \\mathrm{tr}(\\tilde\\Theta^T\\Gamma_\\theta^{-1}\\tilde\\Theta|\\Lambda^*|)`, are checked in
``tests/controller/test_rt_rd1.py``. With adaptation off and the initial values, ``u = u_bl``:
the baseline SPR/LTR controller.

Examples
--------
>>> from vfa.controller.plants import thesis_plant_4_43
>>> from vfa.controller.spr import design_spr
>>> d = design_spr(thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10, eps=10,
...                shift=0.2, pshift=0.0, QI=80, rho=5)
>>> from vfa.controller.runtime import make_controller
>>> c = make_controller("rd1", d)
>>> c.shapes["Theta"], c.shapes["Lambda"], c.n_xc
((4, 1), (1, 1), 11)
"""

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
