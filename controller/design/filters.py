"""Filters and high-order tuners of the relative-degree-``r`` adaptive laws (state space).

- :class:`Filter` - a SISO filter ``num(s)/den(s)`` applied channel-wise, realized in
  controllable canonical form; ``C_der`` gives its output derivatives that are available
  without differentiating the input ("up to the i-th derivative of (.)^[i] is available",
  (6.61)/(6.66)).
- :func:`rd_filters` - the filters of (5.11) (``r = 2``) and (6.61), (6.62), (6.66)
  (``r = 3``), generically (7.9): :math:`\\bar\\omega^{[i]} = \\pi_{r-1}^{r-1-i}(s) /
  \\pi_{r-1}^{r-1}(s)\\,\\omega` for ``i = 0..r-1`` (with the convention of (6.49)), and
  the input filter :math:`1/\\pi_{r-1}^{r-1}(s)` of ``u_bl``. For ``r = 2`` the thesis
  writes :math:`\\bar x_m = a_1^1/(a_1^1 s + a_1^0) x_m`, i.e. :math:`\\pi_1^0/\\pi_1^1`.
- :func:`high_order_tuner` - (6.80)-(6.82): ``A_h`` companion matrix of
  :math:`\\pi_{r-1}^{r-1}(s)/\\pi_{r-1}^{r-1}(0)`, ``b_h = [0, ..., a^0/a^{r-1}]^T``,
  ``c_h = e_1``; derivative rows ``c_h^k`` (``k = 1..r-1``). With the varying gain
  ``g`` of (6.83) the exact derivatives are :math:`\\dot\\psi = g\\,c_h^1 x_h`,
  :math:`\\ddot\\psi = \\dot g\\,c_h^1 x_h + g^2 (c_h^2 x_h + d_h^2 \\psi')` - (6.82) prints
  ``c_h^2 = -[a^0, a^1]/a^2`` without the feedthrough ``d_h^2 = a^0/a^2`` and without the
  ``g`` factors (exact only for ``g = 1`` and ``psi' = 0``); both are exposed here.

Examples
--------
>>> f = Filter(num=(1.0,), den=(1.0, 2.0, 1.0))     # 1 / (s + 1)^2
>>> f.A.tolist(), f.B.ravel().tolist(), f.C.tolist()
([[0.0, 1.0], [-1.0, -2.0]], [0.0, 1.0], [[1.0, 0.0]])
>>> t = high_order_tuner([1.0, 2.0, 1.0], m=1)
>>> t["A_h"].tolist(), t["b_h"].ravel().tolist(), t["c_h2"].tolist()
([[0.0, 1.0], [-1.0, -2.0]], [0.0, 1.0], [[-1.0, -2.0]])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from vfa.controller.design.rd_operators import pi_poly
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant import to_jsonable

__all__ = ["Filter", "rd_filters", "high_order_tuner"]


@dataclass(frozen=True)
class Filter:
    """SISO filter ``num(s)/den(s)`` (coefficients highest power first, ``deg num <= deg den``).

    Attributes
    ----------
    num, den : tuple of float
    eq : str
        Thesis equation(s) it implements.
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    eq: str = ""

    @property
    def order(self) -> int:
        """Number of states per channel."""
        return len(self.den) - 1

    def _norm(self) -> tuple[np.ndarray, np.ndarray]:
        den = np.asarray(self.den, dtype=float)
        num = np.asarray(self.num, dtype=float)
        if den.size < 1 or den[0] == 0:
            raise DesignError("filter denominator must have a nonzero leading coefficient")
        if num.size > den.size:
            raise DesignError("filter must be proper")
        num = np.concatenate([np.zeros(den.size - num.size), num]) / den[0]
        return num, den / den[0]

    @property
    def A(self) -> np.ndarray:
        """Companion matrix (controllable canonical form, state = (w, w', ..., w^(k-1)),
        ``w = u / den``)."""
        _, den = self._norm()
        k = self.order
        A = np.zeros((k, k))
        if k:
            A[:-1, 1:] = np.eye(k - 1)
            A[-1, :] = -den[1:][::-1]
        return A

    @property
    def B(self) -> np.ndarray:
        """Input column ``e_k``."""
        k = self.order
        b = np.zeros((k, 1))
        if k:
            b[-1, 0] = 1.0
        return b

    @property
    def C(self) -> np.ndarray:
        """Output row (1 x k)."""
        return self.C_der(0)[0]

    @property
    def D(self) -> float:
        """Feedthrough (nonzero only for ``deg num = deg den``)."""
        return float(self.C_der(0)[1])

    def C_der(self, j: int) -> tuple[np.ndarray, float]:
        """Row ``c_j`` and feedthrough ``d_j`` with ``y^(j) = c_j x + d_j u`` for the
        derivatives that need no input derivative (``j <= order - deg num``)."""
        num, den = self._norm()
        k = self.order
        # y = sum_i num_asc[i] w^(i), num_asc ascending, num degree <= k
        asc = num[::-1]
        coeff = np.zeros(k + 1 + j)
        coeff[j : j + asc.size] = asc          # y^(j) = sum asc[i] w^(i+j)
        deg = int(np.max(np.nonzero(np.abs(coeff) > 0)[0])) if np.any(coeff) else 0
        if deg > k:
            raise DesignError(f"derivative {j} of this filter output needs input derivatives")
        c = coeff[:k].copy()
        d = 0.0
        if coeff.size > k and coeff[k] != 0:   # w^(k) = u - sum den_asc[i] w^(i)
            d = float(coeff[k])
            c = c - coeff[k] * den[1:][::-1]
        return c.reshape(1, -1), d

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (num, den, eq, A, B, C, D)."""
        return to_jsonable({"num": self.num, "den": self.den, "eq": self.eq, "A": self.A,
                            "B": self.B, "C": self.C, "D": self.D})


def rd_filters(coeffs: Any) -> dict[str, Filter]:
    """The filters of the relative-degree-``r`` law (``r = len(coeffs)``).

    Keys: ``"u_bl"`` (:math:`1/\\pi^{r-1}`), ``"w[i]"`` (:math:`\\pi^{r-1-i}/\\pi^{r-1}`,
    ``i = 0..r-1``; ``w[0]`` is the identity). For ``r = 2`` the thesis filters are
    ``u_bl`` (5.11 :math:`\\bar u_{bl}`), ``w[1]`` (5.11 :math:`\\bar x_m`,
    :math:`\\bar e_{sy}`); for ``r = 3``: ``u_bl`` (:math:`\\bar u_{bl}^{[2]}`), ``w[1]``
    (:math:`\\bar x_m^{[1]}, \\bar e_{\\psi y}^{[1]}`, (6.62) without the ``s``), ``w[2]``
    (:math:`\\bar x_m^{[2]}, \\bar e_{\\psi y}^{[2]}, \\bar e^{[1][2]}`).

    Examples
    --------
    >>> f = rd_filters([0.2, 1.0])
    >>> f["w[1]"].num, f["w[1]"].den
    ((0.2,), (0.2, 1.0))
    """
    c = np.asarray(coeffs, dtype=float)
    r = c.size
    den = tuple(float(v) for v in pi_poly(c, r - 1))
    eqs = {2: ("(5.11)", "(5.11)"), 3: ("(6.66)", "(6.61), (6.66)")}.get(r, ("(7.9)", "(7.9)"))
    out = {"u_bl": Filter((1.0,), den, eqs[0] + " u_bl filter")}
    for i in range(r):
        num = tuple(float(v) for v in pi_poly(c, r - 1 - i))
        out[f"w[{i}]"] = Filter(num, den, eqs[1] + f" [{i}] filter")
    return out


def high_order_tuner(coeffs: Any, m: int) -> dict[str, np.ndarray]:
    """Tuner matrices (6.81)-(6.82), generic order ``r - 1``; block diagonal for ``m``
    channels: ``A_H, B_H, C_H`` and ``C_H{k}`` (k = 1..r-1), ``D_H{r-1}`` (feedthrough
    of the highest derivative), plus the per-channel ``A_h, b_h, c_h, c_h{k}, d_h{r-1}``.

    Examples
    --------
    >>> t = high_order_tuner([1.0, 2.0, 1.0], m=2)
    >>> t["A_H"].shape, t["B_H"].shape, t["C_H"].shape
    ((4, 4), (4, 2), (2, 4))
    """
    c = np.asarray(coeffs, dtype=float)
    r = c.size
    k = r - 1
    if k < 1:
        raise DesignError("high-order tuner needs r >= 2")
    f = Filter((c[-1],), tuple(c))                 # pi(0) / pi(s)
    A_h, b_h = f.A, f.B * c[-1] / c[0]
    c_h = np.zeros((1, k))
    c_h[0, 0] = 1.0
    out: dict[str, np.ndarray] = {"A_h": A_h, "b_h": b_h, "c_h": c_h}
    I = np.eye(m)
    out["A_H"] = np.kron(I, A_h)
    out["B_H"] = np.kron(I, b_h)
    out["C_H"] = np.kron(I, c_h)
    for j in range(1, k + 1):
        if j < k:
            cj = np.zeros((1, k))
            cj[0, j] = 1.0
            dj = 0.0
        else:
            cj = A_h[-1:, :].copy()
            dj = float(b_h[-1, 0])
        out[f"c_h{j}"] = cj
        out[f"C_H{j}"] = np.kron(I, cj)
        if j == k:
            out[f"d_h{j}"] = np.array([[dj]])
            out[f"D_H{j}"] = dj * I
    return out
