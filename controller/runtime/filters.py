"""Zero-adding filters of the adaptive laws, (5.11), (6.61), (6.62), (6.66), on CasADi SX.

Relative degree two, :math:`\\pi_1(s) = a_1^1 s + a_1^0`: one first-order state
:math:`\\chi` with :math:`a_1^1\\dot\\chi + a_1^0\\chi = w` realises
:math:`\\tfrac{1}{\\pi_1} w = \\chi` and :math:`\\tfrac{a_1^1}{\\pi_1} w = a_1^1\\chi`.

Relative degree three, :math:`\\pi_2^2(s) = a_2^2 s^2 + a_2^1 s + a_2^0`,
:math:`\\pi_2^1(s) = a_2^2 s + a_2^1`, :math:`\\pi_2^0 = a_2^2`: one second-order state
``X = [chi; chi_dot]`` (a ``(2, k)`` block) with :math:`\\pi_2^2(s)\\chi = w` realises

.. math::

    \\tfrac{1}{\\pi_2^2} w = \\chi,\\qquad
    \\tfrac{\\pi_2^1}{\\pi_2^2} w = a_2^2\\dot\\chi + a_2^1\\chi \\;(\\cdot^{[1]}),\\qquad
    \\tfrac{\\pi_2^0}{\\pi_2^2} w = a_2^2\\chi \\;(\\cdot^{[2]}),

with the derivatives the laws need as explicit functions of the state and the input:
:math:`\\tfrac{d}{dt}(\\cdot^{[1]}) = w - a_2^0\\chi`, :math:`\\tfrac{d^2}{dt^2}(\\cdot^{[1]}) =
\\dot w - a_2^0\\dot\\chi`, :math:`\\ddot\\chi = (w - a_2^1\\dot\\chi - a_2^0\\chi)/a_2^2`.
The coefficients may be symbolic (gain-scheduled filters).

Examples
--------
>>> import casadi as ca
>>> X, w = ca.SX.sym("X", 2, 1), ca.SX.sym("w", 1)
>>> f = SecondOrderFilter(1.0, 2.0, 1.0)
>>> ca.Function("r", [X, w], [f.rhs(X, w)])(ca.DM([0.0, 0.0]), 1.0).full().ravel().tolist()
[0.0, 1.0]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

__all__ = ["FirstOrderFilter", "SecondOrderFilter"]


@dataclass(frozen=True)
class FirstOrderFilter:
    """:math:`(a_1 s + a_0)\\chi = w` (chapter 5, (5.11))."""

    a1: Any
    a0: Any

    def rhs(self, chi, w):
        """:math:`\\dot\\chi = (w - a_0\\chi)/a_1`."""
        return (w - self.a0 * chi) / self.a1


@dataclass(frozen=True)
class SecondOrderFilter:
    """State ``X = [chi; chi_dot]`` (``(2, k)``) of :math:`\\pi_2^2(s)\\chi = w` (chapter 6)."""

    a2: Any
    a1: Any
    a0: Any

    @staticmethod
    def rows(X):
        """``(chi, chi_dot)`` as column vectors."""
        return X[0, :].T, X[1, :].T

    def chi_ddot(self, X, w):
        """:math:`\\ddot\\chi = (w - a_2^1\\dot\\chi - a_2^0\\chi)/a_2^2`."""
        chi, chid = self.rows(X)
        return (w - self.a1 * chid - self.a0 * chi) / self.a2

    def rhs(self, X, w):
        """:math:`\\frac{d}{dt}[\\chi; \\dot\\chi]` as a ``(2, k)`` block."""
        return ca.vertcat(self.rows(X)[1].T, self.chi_ddot(X, w).T)

    def out1(self, X):
        """:math:`\\tfrac{\\pi_2^1}{\\pi_2^2} w = a_2^2\\dot\\chi + a_2^1\\chi`."""
        chi, chid = self.rows(X)
        return self.a2 * chid + self.a1 * chi

    def out1_d1(self, X, w):
        """First derivative of :meth:`out1`: :math:`w - a_2^0\\chi`."""
        return w - self.a0 * self.rows(X)[0]

    def out1_d2(self, X, w_dot):
        """Second derivative of :meth:`out1`: :math:`\\dot w - a_2^0\\dot\\chi`."""
        return w_dot - self.a0 * self.rows(X)[1]

    def out2(self, X):
        """:math:`\\tfrac{\\pi_2^0}{\\pi_2^2} w = a_2^2\\chi`."""
        return self.a2 * self.rows(X)[0]

    def out2_d1(self, X):
        """First derivative of :meth:`out2`: :math:`a_2^2\\dot\\chi`."""
        return self.a2 * self.rows(X)[1]

    def out2_d2(self, X, w):
        """Second derivative of :meth:`out2`: :math:`a_2^2\\ddot\\chi`."""
        return self.a2 * self.chi_ddot(X, w)
