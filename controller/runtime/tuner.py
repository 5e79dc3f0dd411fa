"""High-order tuner (6.80)-(6.83) on CasADi SX (Morse 1992; Evesque, Annaswamy et al. 2003).

Each entry :math:`\\omega` of :math:`\\Omega` (and of :math:`\\Phi`) is the output of a
second-order filter of the "first-order" parameter :math:`\\omega'` driven by the adaptive
law (6.86), with the state-dependent time scale :math:`g = 1 + \\mu\\,w^T w` (6.83):

.. math::

    \\dot X = (A_h X + b_h \\omega') g,\\quad
    A_h = \\begin{bmatrix} 0 & 1 \\\\ -a_2^0/a_2^2 & -a_2^1/a_2^2 \\end{bmatrix},\\;
    b_h = \\begin{bmatrix} 0 \\\\ a_2^0/a_2^2 \\end{bmatrix},\\;
    \\omega = X_1 \\qquad (6.80), (6.81)

(unit DC gain). ``X`` is stored as two blocks ``X1, X2`` of the parameter's shape.

**Exact derivatives (choice; (6.82) as printed is exact only for** :math:`g \\equiv 1`
**and omits the** :math:`b_h\\omega'` **term):**

.. math::

    \\dot\\omega = g X_2,\\quad
    \\ddot\\omega = \\dot g X_2 + g^2\\big(-\\tfrac{a_2^0}{a_2^2}X_1 - \\tfrac{a_2^1}{a_2^2}X_2
        + \\tfrac{a_2^0}{a_2^2}\\omega'\\big),\\quad \\dot g = 2\\mu\\,w^T\\dot w.

Examples
--------
>>> import casadi as ca
>>> t = HighOrderTuner(1.0, 2.0, 1.0, mu=0.5)
>>> x = ca.SX.sym("x", 2)
>>> float(ca.Function("g", [x], [t.gain(x)])([1.0, 1.0]))
2.0
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

__all__ = ["HighOrderTuner"]


@dataclass(frozen=True)
class HighOrderTuner:
    """Element-wise second-order tuner with time scale ``g(w) = 1 + mu w^T w``.

    Parameters
    ----------
    a2, a1, a0 : float or SX
        Coefficients of :math:`\\pi_2^2(s)` (6.49).
    mu : float
        Normalisation gain :math:`\\mu` of (6.83), >= 0.
    """

    a2: Any
    a1: Any
    a0: Any
    mu: float = 0.0

    def __post_init__(self) -> None:
        if self.mu < 0:
            raise ValueError(f"high-order tuner needs mu >= 0, got {self.mu}")

    def gain(self, w):
        """:math:`g = 1 + \\mu w^T w` (6.83)."""
        return 1.0 + self.mu * ca.dot(w, w) if self.mu else ca.SX(1.0)

    def gain_rate(self, w, w_dot):
        """:math:`\\dot g = 2\\mu w^T\\dot w`."""
        return 2.0 * self.mu * ca.dot(w, w_dot) if self.mu else ca.SX(0.0)

    def inner(self, X1, X2, target):
        """:math:`(A_h X + b_h\\omega')_2 = (-a_2^0 X_1 - a_2^1 X_2 + a_2^0\\omega')/a_2^2`."""
        return (-self.a0 * X1 - self.a1 * X2 + self.a0 * target) / self.a2

    def rhs(self, X1, X2, target, g):
        """``(dX1/dt, dX2/dt)`` of (6.80) with input ``target`` = :math:`\\omega'`."""
        return g * X2, g * self.inner(X1, X2, target)

    def derivatives(self, X1, X2, target, g, g_dot):
        """``(omega, omega_dot, omega_ddot)``: exact derivatives of the tuner output."""
        return X1, g * X2, g_dot * X2 + g * g * self.inner(X1, X2, target)
