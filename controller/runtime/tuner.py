"""High-order tuner (6.80)-(6.83) on CasADi SX (Morse 1992; Evesque, Annaswamy et al. 2003).

Each entry :math:`\\omega` of :math:`\\Omega` (and of :math:`\\Phi`) is the output of a
second-order filter of the "first-order" parameter :math:`\\omega'` driven by the adaptive
law (6.86), with the time scale :math:`g = 1 + \\mu\\,w^T w` (6.83):

.. math::

    \\dot X = (A_h X + b_h \\omega') g,\\quad
    A_h = \\begin{bmatrix} 0 & 1 \\\\ -a_2^0/a_2^2 & -a_2^1/a_2^2 \\end{bmatrix},\\;
    b_h = \\begin{bmatrix} 0 \\\\ a_2^0/a_2^2 \\end{bmatrix},\\;
    \\omega = X_1 \\qquad (6.80), (6.81)

(unit DC gain).

**Coordinates (choice).** The state is stored as the deviation
:math:`D = X - [\\omega'; 0]` (blocks ``X1d = X_1 - \\omega'`` and ``X2``), in which (6.80) reads

.. math::

    \\dot D = g A_h D - [\\dot\\omega'; 0],\\qquad
    \\omega = \\omega' + D_1,\\quad \\dot\\omega = g X_2,\\quad
    \\ddot\\omega = g^2 (A_h D)_2 \\quad(\\dot g = 0 \\text{ within a step}).

With :math:`\\mu` of (6.84) ``g`` reaches 1e6..1e12 on the VFA; then :math:`D = O(1/g)` and
:math:`g^2 (A_h D)_2` is a difference of terms of size :math:`g|\\dot\\omega'|`: stored as
deviations these keep their relative precision (stored as :math:`X_1 \\approx \\omega'`
they would lose all of it).

**Time scale held over each integration step (choice).** ``g`` is a held state
(``g_Omega``, ``g_Phi``) set to (6.83) once per step by the law's ``sample`` function, so that
within a step the tuner is the linear system :math:`\\dot D = g A_h D + \\ldots` with
constant ``g``: the closed loop integrates it exactly (an exponential Runge-Kutta step,
:func:`vfa.model.integrate.etdrk4`) for any ``g``. The law's derivatives are those of (6.80)
with the time-varying ``g``, :math:`\\dot\\omega = g X_2`,
:math:`\\ddot\\omega = \\dot g X_2 + g^2 (A_h D)_2` with :math:`\\dot g = 2\\mu w^T\\dot w`
from the loop's signals: as the step goes to 0 the implemented law is (6.80)-(6.83) with exact
derivatives (the held ``g`` is an :math:`O(h\\dot g)` discretisation). Measured on the
error-model test: without the :math:`\\dot g X_2` term the error model (6.78) is off by 17 %
at any step size; rescaling ``D`` or ``X_2`` at the updates instead breaks it at small ``g``
or unbalances :math:`g^2 (A_h D)_2` at large ``g``. The printed (6.82) is the ``g = 1`` case.

Examples
--------
>>> import casadi as ca
>>> t = HighOrderTuner(1.0, 2.0, 1.0, mu=0.5)
>>> x = ca.SX.sym("x", 2)
>>> float(ca.Function("g", [x], [t.gain(x)])([1.0, 1.0]))
2.0
>>> t.A_h.tolist()
[[0.0, 1.0], [-1.0, -2.0]]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["HighOrderTuner"]


@dataclass(frozen=True)
class HighOrderTuner:
    """Element-wise second-order tuner in deviation coordinates (module docstring).

    Parameters
    ----------
    a2, a1, a0 : float or SX
        Coefficients of :math:`\\pi_2^2(s)` (6.49).
    mu : float
        Normalisation gain :math:`\\mu` of (6.83), >= 0 (0: ``g = 1``, no held state).
    """

    a2: Any
    a1: Any
    a0: Any
    mu: float = 0.0

    def __post_init__(self) -> None:
        if not self.mu >= 0:
            raise ValueError(f"high-order tuner needs mu >= 0, got {self.mu}")

    @property
    def A_h(self) -> np.ndarray:
        """:math:`A_h` of (6.81) (numeric coefficients only)."""
        a2, a1, a0 = (float(c) for c in (self.a2, self.a1, self.a0))
        return np.array([[0.0, 1.0], [-a0 / a2, -a1 / a2]])

    def gain(self, w):
        """:math:`g = 1 + \\mu w^T w` (6.83)."""
        return 1.0 + self.mu * ca.dot(w, w) if self.mu else ca.SX(1.0)

    def inner(self, D1, X2):
        """:math:`(A_h D)_2 = (-a_2^0 D_1 - a_2^1 X_2)/a_2^2`."""
        return (-self.a0 * D1 - self.a1 * X2) / self.a2

    def rhs(self, D1, X2, target_rate, g):
        """``(dD1/dt, dX2/dt)`` with :math:`\\dot\\omega'` = ``target_rate``."""
        return g * X2 - target_rate, g * self.inner(D1, X2)

    def gain_rate(self, w, w_dot):
        """:math:`\\dot g = 2\\mu w^T\\dot w` of (6.83) along the loop's trajectory."""
        return 2.0 * self.mu * ca.dot(w, w_dot) if self.mu else ca.SX(0.0)

    def derivatives(self, D1, X2, target, g, g_dot):
        """``(omega, omega_dot, omega_ddot)``: :math:`\\omega' + D_1`, :math:`g X_2`,
        :math:`\\dot g X_2 + g^2 (A_h D)_2` (exact for (6.80))."""
        return target + D1, g * X2, g_dot * X2 + g * g * self.inner(D1, X2)
