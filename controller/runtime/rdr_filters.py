"""The filters and high-order tuner of the relative-degree-``r`` law (chapter 7).

Polynomials by power (``c[q]`` multiplies ``s^q``) from ``cf = (a_{r-1}, ..., a_0)``:
:math:`\\pi^i(s)` (:func:`pi_upper`, the (6.49) reading of (7.5)) and
:math:`\\underline\\pi^i(s)` (:func:`pi_lower`, (7.5)); the product rule for
:math:`\\pi(s)[P^T w]` with exact derivatives (:func:`product_derivs`, :func:`product_k`);
the filter bank :math:`\\bar w^{[i]} = \\tfrac{\\pi^{r-1-i}}{\\pi} w` (7.9)
(:class:`PiFilter`) and the order ``r - 1`` high-order tuner ((6.80)-(6.83) generalised,
:class:`TunerR`).

Examples
--------
>>> pi_upper((1.0, 2.0, 1.0), 1), pi_lower((1.0, 2.0, 1.0), 1)   # s + 2, 2 s + 1
([2.0, 1.0], [1.0, 2.0])
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import comb

import casadi as ca
import numpy as np

__all__ = ["pi_upper", "pi_lower", "product_derivs", "product_k", "PiFilter", "TunerR"]


# -- polynomials (coefficients by power: c[q] multiplies s^q) ----------------------------
def _a(cf, q: int):
    """:math:`a_q` of :math:`\\pi(s)` from ``cf = (a_{r-1}, ..., a_0)``."""
    return cf[len(cf) - 1 - q]


def pi_upper(cf, i: int) -> list:
    """:math:`\\pi^i(s)` by power (degree ``i``): coefficient of :math:`s^q` is
    :math:`a_{r-1-i+q}`."""
    r1 = len(cf) - 1
    return [_a(cf, r1 - i + q) for q in range(i + 1)]


def pi_lower(cf, i: int) -> list:
    """:math:`\\underline\\pi^i(s) = \\sum_{j \\le i} a_j s^j` by power (empty for i < 0)."""
    return [_a(cf, q) for q in range(i + 1)]


def product_derivs(P: list, w: list, poly: list):
    """:math:`\\mathrm{poly}(s)[P^T w]` by the product rule; ``P[l]``, ``w[l]`` the
    ``l``-th derivatives."""
    out = 0
    for q, c in enumerate(poly):
        if isinstance(c, (int, float)) and c == 0:
            continue
        term = 0
        for j in range(q + 1):
            term = term + comb(q, j) * ca.mtimes(P[j].T, w[q - j])
        out = out + c * term
    return out


def product_k(P: list, w: list, k: int):
    """``k``-th derivative of :math:`P^T w` (Leibniz)."""
    return sum((comb(k, j) * ca.mtimes(P[j].T, w[k - j]) for j in range(k + 1)),
               ca.SX.zeros(P[0].shape[1], w[0].shape[1]))


@dataclass(frozen=True)
class PiFilter:
    """``1/pi(s)`` of order ``N = r - 1``: state ``X`` (``(N, k)``, rows
    :math:`\\chi, \\dot\\chi, ..., \\chi^{(N-1)}`), outputs ``num(s)/pi(s) w``.

    Examples
    --------
    >>> import casadi as ca
    >>> f = PiFilter((1.0, 3.0, 3.0, 1.0))   # (s + 1)^3
    >>> X = ca.SX.sym("X", 3, 1)
    >>> ca.Function("r", [X], [f.rhs(X, ca.SX(1.0))])([0, 0, 0]).full().ravel().tolist()
    [0.0, 0.0, 1.0]
    """

    cf: tuple

    @property
    def N(self) -> int:
        return len(self.cf) - 1

    def chis(self, X, w: list, J: int) -> list:
        """:math:`\\chi^{(0..J)}`; :math:`\\chi^{(N+l)}` needs ``w[l]``."""
        N, cf = self.N, self.cf
        ch = [X[j, :].T for j in range(N)]
        for j in range(N, J + 1):
            l = j - N
            ch.append((w[l] - sum(_a(cf, q) * ch[q + l] for q in range(N))) / _a(cf, N))
        return ch

    def out(self, X, w: list, num: list, J: int) -> list:
        """Derivatives ``0..J`` of ``num(s)/pi(s) w`` (``num`` by power)."""
        ch = self.chis(X, w, len(num) - 1 + J)
        return [sum(c * ch[q + j] for q, c in enumerate(num)) for j in range(J + 1)]

    def rhs(self, X, w):
        """:math:`\\frac{d}{dt}X`."""
        ch = self.chis(X, [w], self.N)
        return ca.horzcat(*ch[1:]).T


@dataclass(frozen=True)
class TunerR:
    """Element-wise order-``N`` high-order tuner (6.80)-(6.83), ``N = r - 1``, in deviation
    coordinates :math:`D = X - [\\omega'; 0; ...]` (:mod:`.tuner`):

    .. math::

        \\dot D_i = g D_{i+1} - \\delta_{i1}\\dot\\omega'\\;(i < N),\\quad
        \\dot D_N = g (A_h D)_N,\\quad \\omega = \\omega' + D_1,

    :math:`A_h` the companion matrix of :math:`\\pi(s)/a_{r-1}` (unit DC gain). The output
    derivatives :math:`\\omega^{(l)} = \\sum_i c_{l,i}(g, \\dot g, ...) D_i` come from Lie
    derivatives of a template (exact for time-varying ``g``; ``N = 2`` is :mod:`.tuner`).
    """

    cf: tuple
    mu: float = 0.0
    _coef: ca.Function = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.mu >= 0:
            raise ValueError(f"high-order tuner needs mu >= 0, got {self.mu}")
        N = len(self.cf) - 1
        D, G = ca.SX.sym("D", N), ca.SX.sym("G", N)
        aN = float(_a(self.cf, N))
        last = -sum(float(_a(self.cf, q)) / aN * D[q] for q in range(N))
        fD = ca.vertcat(*[G[0] * D[i + 1] for i in range(N - 1)], G[0] * last)
        fG = ca.vertcat(G[1:], ca.SX(0.0)) if G.numel() > 1 else ca.SX(0.0)
        z, fz = ca.vertcat(D, G), ca.vertcat(fD, fG)
        e, rows = D[0], []
        for _ in range(N):
            e = ca.jtimes(e, z, fz)
            rows.append(ca.jacobian(e, D))
        object.__setattr__(self, "_coef", ca.Function("tuner_coef", [G], [ca.vertcat(*rows)]))

    @property
    def N(self) -> int:
        return len(self.cf) - 1

    @property
    def A_h(self) -> np.ndarray:
        """Companion matrix of :math:`\\pi(s)/a_{r-1}` (the exponential group's ``A``)."""
        N = self.N
        A = np.diag(np.ones(N - 1), 1) if N > 1 else np.zeros((1, 1))
        A[-1, :] = [-float(_a(self.cf, q)) / float(_a(self.cf, N)) for q in range(N)]
        return A

    def gain(self, w):
        """:math:`g = 1 + \\mu w^T w` (6.83)."""
        return 1.0 + self.mu * ca.dot(w, w) if self.mu else ca.SX(1.0)

    def gain_rate(self, w, w_dot):
        """:math:`\\dot g = 2\\mu w^T\\dot w`."""
        return 2.0 * self.mu * ca.dot(w, w_dot) if self.mu else ca.SX(0.0)

    def rhs(self, D: list, target_rate, g) -> list:
        """Rates of the blocks ``D_1..D_N``."""
        N, aN = self.N, _a(self.cf, self.N)
        last = -sum(_a(self.cf, q) / aN * D[q] for q in range(N))
        rates = [g * D[i + 1] for i in range(N - 1)] + [g * last]
        rates[0] = rates[0] - target_rate
        return rates

    def derivatives(self, D: list, target, gders: list) -> list:
        """``[omega, omega', ..., omega^(N)]``; ``gders = [g, g', ...]`` (missing = 0)."""
        N = self.N
        G = list(gders) + [ca.SX(0.0)] * max(0, N - len(gders))
        C = self._coef(ca.vertcat(*G[:N]))
        out = [target + D[0]]
        for l in range(N):
            out.append(sum(C[l, i] * D[i] for i in range(N)))
        return out
