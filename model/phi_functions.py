"""The phi-functions of exponential integrators, for ``theta * A`` with a constant matrix ``A``
and a symbolic scale ``theta``, in CasADi SX (fixed-step, branch-free up to ``if_else``).

.. math::

    \\varphi_0(z) = e^z,\\qquad \\varphi_{k+1}(z) = \\frac{\\varphi_k(z) - 1/k!}{z}
    = \\sum_{i\\ge 0}\\frac{z^i}{(i+k+1)!},\\qquad
    z\\,\\varphi_{k+1}^{(j)}(z) = \\varphi_k^{(j)}(z) - j\\,\\varphi_{k+1}^{(j-1)}(z).

Scalars and their derivatives (:func:`phi`): the Taylor series for ``|z| < 1`` (21 terms), the
recursion above otherwise (the cancellation costs at most a few digits at ``|z| = 1``, none
for large ``|z|``).

Matrices ``f(theta A)``, ``f`` a combination of phi-functions, for the two structures a
filter polynomial :math:`\\pi(s)` of the adaptive laws gives its companion matrix:

* **one repeated root** :math:`\\lambda` (the thesis' :math:`(a s + 1)^k`): with
  :math:`N = A - \\lambda I` nilpotent (Cayley-Hamilton),
  :math:`f(\\theta A) = \\sum_{j<k} \\theta^j f^{(j)}(\\theta\\lambda) N^j / j!`;
* **distinct real roots** :math:`\\lambda_i`: :math:`f(\\theta A) = \\sum_i
  f(\\theta\\lambda_i) P_i` with the spectral projectors
  :math:`P_i = \\prod_{j\\ne i}(A - \\lambda_j I)/(\\lambda_i - \\lambda_j)` (Sylvester).

Complex or partly repeated roots are refused (:class:`ValueError` naming them).

Examples
--------
>>> import casadi as ca
>>> import numpy as np
>>> op = MatrixPhi(np.array([[0.0, 1.0], [-1.0, -2.0]]))     # (s + 1)^2
>>> th = ca.SX.sym("th")
>>> E = ca.Function("E", [th], [op.matrix({0: 1.0}, th)])(0.5).full()
>>> import scipy.linalg as sla
>>> bool(np.allclose(E, sla.expm(0.5 * op.A), rtol=1e-14, atol=1e-15))
True
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import casadi as ca
import numpy as np

__all__ = ["phi", "MatrixPhi"]

#: Series terms for |z| < 1: the first omitted term is below 1/21! = 2e-20.
_TERMS = 21


def phi(k: int, z, j: int = 0):
    """The ``j``-th derivative of :math:`\\varphi_k` at a real SX (or float) ``z``.

    ``|z| < 1``: the series :math:`\\sum_i \\frac{(i+j)!}{i!}\\frac{z^i}{(i+j+k)!}` (Horner);
    otherwise the recursions :math:`\\varphi_m = (\\varphi_{m-1} - 1/(m-1)!)/z` and
    :math:`\\varphi_m^{(d)} = (\\varphi_{m-1}^{(d)} - d\\,\\varphi_m^{(d-1)})/z`
    (from :math:`z\\varphi_m = \\varphi_{m-1} - 1/(m-1)!`), which stay accurate for large
    ``|z|`` (no cancellation once :math:`e^z` is small).

    Examples
    --------
    >>> round(float(phi(1, -2.0)), 12) == round((1 - math.exp(-2.0)) / 2.0, 12)
    True
    >>> round(float(phi(0, 0.5, j=2)), 12) == round(math.exp(0.5), 12)
    True
    """
    small = ca.fabs(z) < 1.0
    series = 0.0
    for i in range(_TERMS - 1, -1, -1):  # Horner
        series = series * z + math.factorial(i + j) / (math.factorial(i)
                                                      * math.factorial(i + j + k))
    zb = ca.if_else(small, -1.0, z)  # the unused branch never divides by ~0
    T = [[ca.exp(zb)] * (j + 1)]
    for m in range(1, k + 1):
        row = [(T[m - 1][0] - 1.0 / math.factorial(m - 1)) / zb]
        for d in range(1, j + 1):
            row.append((T[m - 1][d] - d * row[d - 1]) / zb)
        T.append(row)
    return ca.if_else(small, series, T[k][j])


class MatrixPhi:
    """``f(theta A)`` for combinations ``f`` of phi-functions, ``A`` constant (module
    docstring).

    Parameters
    ----------
    A : (k, k) array
        Constant matrix with one repeated real eigenvalue or ``k`` distinct real ones.
    rel_gap : float
        Distinct eigenvalues closer than ``rel_gap * max|lambda|`` (but not equal to within
        ``1e-9`` of it) are refused: the projectors would lose accuracy.
    """

    def __init__(self, A, rel_gap: float = 1e-3):
        self.A = np.array(A, dtype=float)
        k = self.A.shape[0]
        if self.A.shape != (k, k):
            raise ValueError(f"MatrixPhi needs a square matrix, got shape {self.A.shape}")
        lam_bar = float(np.trace(self.A)) / k
        scale = max(1.0, float(np.abs(np.linalg.eigvals(self.A)).max()))
        N = self.A - lam_bar * np.eye(k)
        if k == 1 or np.abs(np.linalg.matrix_power(N, k)).max() <= 1e-10 * scale**k:
            # one repeated eigenvalue (decided on N^k = 0: eigvals of a defective matrix
            # are perturbed by eps^(1/k))
            self.kind, self.lam = "repeated", lam_bar
            self._terms = [np.linalg.matrix_power(N, j) / math.factorial(j) for j in range(k)]
            return
        lam = np.linalg.eigvals(self.A)
        if np.abs(lam.imag).max() > 1e-9 * scale:
            raise ValueError(f"exponential step: eigenvalues {np.round(lam, 6).tolist()} are "
                             "complex; supported are one repeated real root (e.g. (a s + 1)^k) "
                             "or distinct real roots")
        lam = np.sort(lam.real)
        if np.diff(lam).min() < rel_gap * scale:
            raise ValueError(f"exponential step: eigenvalues {lam.tolist()} are partly "
                             f"repeated or closer than {rel_gap} x max|lambda|")
        self.kind, self.lams = "distinct", lam
        eye = np.eye(k)
        self._proj = []
        for i, li in enumerate(lam):
            P = eye.copy()
            for j, lj in enumerate(lam):
                if j != i:
                    P = P @ (self.A - lj * eye) / (li - lj)
            self._proj.append(P)

    def matrix(self, coeffs: Mapping[int, float], theta):
        """``sum_k c_k phi_k(theta A)`` as a ``(k, k)`` SX (``coeffs`` = ``{k: c_k}``)."""
        def f(z, j=0):
            return sum(c * phi(m, z, j) for m, c in coeffs.items())

        out = ca.SX.zeros(*self.A.shape)
        if self.kind == "repeated":
            for j, Nj in enumerate(self._terms):
                out += theta**j * f(theta * self.lam, j) * ca.DM(Nj)
        else:
            for li, P in zip(self.lams, self._proj, strict=True):
                out += f(theta * li) * ca.DM(P)
        return out
