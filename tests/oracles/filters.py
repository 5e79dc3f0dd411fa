"""Realisations of the zero-adding filters (5.11), (6.22), (6.30), (6.61), (6.62), (6.66).

Relative degree two (chapter 5), :math:`\\pi_1(s) = a_1^1 s + a_1^0`:

.. math::

    \\bar u_{bl} = \\frac{1}{\\pi_1(s)} u_{bl},\\quad
    \\bar x_m = \\frac{a_1^1}{\\pi_1(s)} x_m,\\quad
    \\bar e_{sy} = \\frac{a_1^1}{\\pi_1(s)} e_{sy}

are all realised by one first-order state :math:`\\chi`,
:math:`a_1^1\\dot\\chi + a_1^0\\chi = w` (output :math:`\\chi` or :math:`a_1^1\\chi`).

Relative degree three (chapter 6), :math:`\\pi_2^2(s) = a_2^2 s^2 + a_2^1 s + a_2^0`,
:math:`\\pi_2^1(s) = a_2^2 s + a_2^1`, :math:`\\pi_2^0 = a_2^2`. One second-order state
:math:`(\\chi, \\dot\\chi)` with :math:`\\pi_2^2(s)\\chi = w` realises *both*

.. math::

    \\frac{\\pi_2^1(s)}{\\pi_2^2(s)} w = a_2^2\\dot\\chi + a_2^1\\chi \\;(\\cdot^{[1]}),\\qquad
    \\frac{\\pi_2^0(s)}{\\pi_2^2(s)} w = a_2^2\\chi \\;(\\cdot^{[2]}),\\qquad
    \\frac{1}{\\pi_2^2(s)} w = \\chi,

so e.g. :math:`\\bar x_m^{[1]}` and :math:`\\bar x_m^{[2]}` of (6.66) share one filter of
:math:`2n` states (and :math:`\\bar e_{\\psi y}^{[1]}, \\bar e_{\\psi y}^{[2]}` of (6.61) one of
:math:`2m`). The derivatives the laws need are explicit functions of the state and of the
input (and, for the second derivative of a ``[1]`` output, of the input's derivative):

- :math:`\\frac{d}{dt}(a_2^2\\dot\\chi + a_2^1\\chi) = w - a_2^0\\chi`,
  :math:`\\frac{d^2}{dt^2}(\\cdot) = \\dot w - a_2^0\\dot\\chi`;
- :math:`\\ddot\\chi = (w - a_2^1\\dot\\chi - a_2^0\\chi)/a_2^2`.

Examples
--------
>>> import numpy as np
>>> f = SecondOrderFilter(1.0, 2.0, 1.0)
>>> chi = np.zeros((2, 1)); w = np.ones(1)
>>> f.rhs(chi, w).ravel().tolist()     # [chi_dot, chi_ddot]
[0.0, 1.0]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FirstOrderFilter", "SecondOrderFilter"]


@dataclass(frozen=True)
class FirstOrderFilter:
    """State :math:`\\chi` of :math:`(a_1 s + a_0)\\chi = w` (chapter 5, (5.11)).

    Examples
    --------
    >>> FirstOrderFilter(0.2, 1.0).rhs(np.array([1.0]), np.array([0.0])).tolist()
    [-5.0]
    """

    a1: float
    a0: float

    def __post_init__(self) -> None:
        if not (self.a1 > 0 and self.a0 > 0):
            raise ValueError(
                f"filter coefficients must be positive, got a1={self.a1}, a0={self.a0}")

    def rhs(self, chi: np.ndarray, w: np.ndarray) -> np.ndarray:
        """:math:`\\dot\\chi = (w - a_0\\chi)/a_1`."""
        return (w - self.a0 * chi) / self.a1


@dataclass(frozen=True)
class SecondOrderFilter:
    """State ``X = [chi; chi_dot]`` (shape ``(2, k)``) of :math:`\\pi_2^2(s)\\chi = w` (chapter 6).

    Examples
    --------
    >>> f = SecondOrderFilter(1.0, 2.0, 1.0)
    >>> X = np.array([[1.0], [0.0]])
    >>> float(f.out1(X)[0]), float(f.out2(X)[0])
    (2.0, 1.0)
    """

    a2: float
    a1: float
    a0: float

    def __post_init__(self) -> None:
        if not (self.a2 > 0 and self.a1 > 0 and self.a0 > 0):
            raise ValueError(
                f"filter coefficients must be positive, got {self.a2}, {self.a1}, {self.a0}"
            )

    def chi_ddot(self, X: np.ndarray, w: np.ndarray) -> np.ndarray:
        """:math:`\\ddot\\chi = (w - a_2^1\\dot\\chi - a_2^0\\chi)/a_2^2`."""
        return (w - self.a1 * X[1] - self.a0 * X[0]) / self.a2

    def rhs(self, X: np.ndarray, w: np.ndarray) -> np.ndarray:
        """:math:`\\frac{d}{dt}[\\chi; \\dot\\chi]`."""
        return np.stack([X[1], self.chi_ddot(X, w)])

    # -- outputs ----------------------------------------------------------------------
    def out1(self, X: np.ndarray) -> np.ndarray:
        """:math:`\\pi_2^1(s)/\\pi_2^2(s)\\, w = a_2^2\\dot\\chi + a_2^1\\chi`."""
        return self.a2 * X[1] + self.a1 * X[0]

    def out1_d1(self, X: np.ndarray, w: np.ndarray) -> np.ndarray:
        """First derivative of :meth:`out1`: :math:`w - a_2^0\\chi`."""
        return w - self.a0 * X[0]

    def out1_d2(self, X: np.ndarray, w_dot: np.ndarray) -> np.ndarray:
        """Second derivative of :meth:`out1`: :math:`\\dot w - a_2^0\\dot\\chi`."""
        return w_dot - self.a0 * X[1]

    def out2(self, X: np.ndarray) -> np.ndarray:
        """:math:`\\pi_2^0/\\pi_2^2(s)\\, w = a_2^2\\chi`."""
        return self.a2 * X[0]

    def out2_d1(self, X: np.ndarray) -> np.ndarray:
        """First derivative of :meth:`out2`."""
        return self.a2 * X[1]

    def out2_d2(self, X: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Second derivative of :meth:`out2`."""
        return self.a2 * self.chi_ddot(X, w)

    def apply(self, derivs: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
        """:math:`\\pi_2^2(s)[v] = a_2^2\\ddot v + a_2^1\\dot v + a_2^0 v` from ``(v, v', v'')``."""
        v, v1, v2 = derivs
        return self.a2 * v2 + self.a1 * v1 + self.a0 * v
