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

**Deviation coordinates and a held time scale (the product's choices, vfa.controller.runtime.
tuner).** The state is :math:`D = X - [\\omega'; 0] = [X_1 - \\omega';\\, X_2]` (the error
coordinate :math:`Z` of (E.56)), with ``g`` constant over an integration step:

.. math::

    \\dot D = g A_h D - [\\dot\\omega'; 0],\\qquad
    \\omega = \\omega' + D_1,\\quad \\dot\\omega = g D_2,\\quad
    \\ddot\\omega = \\dot g D_2 + g^2 (A_h D)_2,\\qquad \\dot g = 2\\mu\\bar\\xi^T\\dot{\\bar\\xi}

(the derivatives of (6.80) with a time-varying ``g``; (6.82) as printed is the ``g = 1``
case).

Examples
--------
>>> import numpy as np
>>> t = HighOrderTuner(1.0, 2.0, 1.0, mu=0.0)
>>> D1, X2 = np.zeros(1), np.zeros(1)
>>> [a.tolist() for a in t.rhs(D1, X2, np.zeros(1), g=1.0)]  # at rest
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

    def _inner(self, D1, X2):
        return (-self.a0 * D1 - self.a1 * X2) / self.a2

    def rhs(self, D1: np.ndarray, X2: np.ndarray, target_rate: np.ndarray, g: float):
        """``(dD1/dt, dX2/dt)`` with :math:`\\dot\\omega'` = ``target_rate``."""
        return g * X2 - target_rate, g * self._inner(D1, X2)

    def gain_rate(self, x: np.ndarray, x_dot: np.ndarray) -> float:
        """:math:`\\dot g = 2\\mu x^T\\dot x`."""
        xv = np.asarray(x, dtype=float).ravel()
        return float(2.0 * self.mu * (xv @ np.asarray(x_dot, dtype=float).ravel()))

    def derivatives(self, D1, X2, target, g: float, g_dot: float):
        """``(omega, omega_dot, omega_ddot)`` - exact derivatives of the tuner output."""
        return target + D1, g * X2, g_dot * X2 + g * g * self._inner(D1, X2)
