"""High-order tuner (6.80)-(6.83) (Morse 1992; Evesque, Annaswamy et al. 2003).

Each scalar parameter :math:`\\omega` of :math:`\\Omega^T` (and of :math:`\\Phi^T`) is the output of
a second-order filter of the "first-order" parameter :math:`\\omega'` driven by the adaptive law
(6.86), with a state-dependent time scale :math:`g = 1 + \\mu \\bar\\xi^T\\bar\\xi` (6.83):

.. math::

    \\dot X = (A_h X + b_h \\omega') g,\\quad
    A_h = \\begin{bmatrix} 0 & 1 \\\\ -a_2^0/a_2^2 & -a_2^1/a_2^2 \\end{bmatrix},\\;
    b_h = \\begin{bmatrix} 0 \\\\ a_2^0/a_2^2 \\end{bmatrix},\\;
    \\omega = c_h X = X_1 \\qquad (6.80), (6.81)

so :math:`c_h(sI - A_h)^{-1} b_h = \\pi_2^2(0)/\\pi_2^2(s)` (unit DC gain). ``X`` is stored as two
arrays ``X1, X2`` of the parameter's shape (the block-diagonal :math:`A_H, B_H, C_H` of (6.80)
act element-wise).

**Exact derivatives (choice, differs from (6.82) as printed).** (6.82) gives
:math:`\\dot\\Omega^T = C_H^1 X`, :math:`\\ddot\\Omega^T = C_H^2 X`; these are the derivatives only
for :math:`g \\equiv 1` and the second one also omits the :math:`b_h\\omega'` term. The error
model (6.78) needs the true derivatives of :math:`\\Omega(t)` inside
:math:`\\pi_2^2(s)[\\Omega^T\\bar\\xi]`, so we use

.. math::

    \\dot\\omega = g X_2,\\qquad
    \\ddot\\omega = \\dot g X_2 + g^2\\big(-\\tfrac{a_2^0}{a_2^2}X_1 - \\tfrac{a_2^1}{a_2^2}X_2
        + \\tfrac{a_2^0}{a_2^2}\\omega'\\big),\\qquad \\dot g = 2\\mu\\,\\bar\\xi^T\\dot{\\bar\\xi},

which need :math:`\\omega'` (a state) but not :math:`\\dot\\omega'` - the point of the tuner.

The error coordinate of the proof of Theorem 6.2, :math:`Z = X + A_h^{-1}b_h\\omega'
= [X_1 - \\omega';\\, X_2]` (E.56), gives :math:`\\Omega - \\Omega' = C_H Z` (E.58).

Examples
--------
>>> import numpy as np
>>> t = HighOrderTuner(1.0, 2.0, 1.0, mu=0.0)
>>> X1, X2 = t.steady_state(np.array([3.0]))
>>> [a.tolist() for a in t.rhs(X1, X2, np.array([3.0]), g=1.0)]  # at rest
[[0.0], [0.0]]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HighOrderTuner"]


@dataclass(frozen=True)
class HighOrderTuner:
    """Element-wise second-order tuner with time scale ``g(x) = 1 + mu x^T x``.

    Parameters
    ----------
    a2, a1, a0 : float
        Coefficients of :math:`\\pi_2^2(s) = a_2^2 s^2 + a_2^1 s + a_2^0` (6.49).
    mu : float
        Normalisation gain :math:`\\mu` of (6.83), >= 0.

    Examples
    --------
    >>> HighOrderTuner(1.0, 2.0, 1.0, mu=0.5).gain(np.array([1.0, 1.0]))
    2.0
    """

    a2: float
    a1: float
    a0: float
    mu: float = 0.0

    def __post_init__(self) -> None:
        if not (self.a2 > 0 and self.a1 > 0 and self.a0 > 0):
            raise ValueError("high-order tuner needs a2, a1, a0 > 0 (Hurwitz pi_2^2)")
        if self.mu < 0:
            raise ValueError(f"high-order tuner needs mu >= 0, got {self.mu}")

    @property
    def A_h(self) -> np.ndarray:
        """:math:`A_h` of (6.81)."""
        return np.array([[0.0, 1.0], [-self.a0 / self.a2, -self.a1 / self.a2]])

    @property
    def b_h(self) -> np.ndarray:
        """:math:`b_h` of (6.81)."""
        return np.array([0.0, self.a0 / self.a2])

    def gain(self, x: np.ndarray) -> float:
        """:math:`g(x;\\mu) = 1 + \\mu x^T x` (6.83)."""
        xv = np.asarray(x, dtype=float).ravel()
        return float(1.0 + self.mu * (xv @ xv))

    def gain_rate(self, x: np.ndarray, x_dot: np.ndarray) -> float:
        """:math:`\\dot g = 2\\mu x^T\\dot x`."""
        xv = np.asarray(x, dtype=float).ravel()
        return float(2.0 * self.mu * (xv @ np.asarray(x_dot, dtype=float).ravel()))

    def _inner(self, X1, X2, target):
        return (-self.a0 * X1 - self.a1 * X2 + self.a0 * target) / self.a2

    def rhs(self, X1: np.ndarray, X2: np.ndarray, target: np.ndarray, g: float):
        """``(dX1/dt, dX2/dt)`` of (6.80) with input ``target`` = :math:`\\omega'`."""
        return g * X2, g * self._inner(X1, X2, target)

    def derivatives(self, X1, X2, target, g: float, g_dot: float):
        """``(omega, omega_dot, omega_ddot)`` - exact derivatives of the tuner output."""
        return X1, g * X2, g_dot * X2 + g * g * self._inner(X1, X2, target)

    @staticmethod
    def steady_state(theta0: np.ndarray):
        """Tuner state at rest with output ``theta0`` (``X1 = theta0``, ``X2 = 0``)."""
        th = np.asarray(theta0, dtype=float)
        return th.copy(), np.zeros_like(th)

    @staticmethod
    def error_coordinate(X1, X2, target):
        """:math:`Z = [X_1 - \\omega';\\, X_2]` (E.56)."""
        return X1 - target, X2
