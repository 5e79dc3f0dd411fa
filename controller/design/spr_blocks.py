"""Building blocks of the SPR/LTR observer (Section 4.2.2), matrices only.

Shared by the relative-degree-one design (:mod:`vfa.controller.design.spr`) and the equivalent
relative-degree-one input paths of chapters 5-7 (:mod:`vfa.controller.design.rd_spr_pair`,
:mod:`vfa.controller.design.rd_certificate`):

- :func:`mixing_matrix` - ``S`` by (4.16) ``(C Bbar)^T`` or by the svd rule of (4.38)/(4.39)
  ``S = U V^T`` with ``U Sigma V^T = svd(Bbar^T C^T)`` (what the thesis used; default),
- :func:`null_pair` - ``M, N`` of Corollary 3.2 (``Cbar M = 0``, ``N Bbar = 0``, ``N M = I``),
- :func:`rinv_4_21` - ``R^-1`` (4.21), :func:`eps_bound` - (4.22)-(4.24),
  :func:`lyapunov_PI` / :class:`ZeroDynamicsLyapunov` - ``P_I`` of (4.24), :func:`h_4_23`,
- :func:`kyp_P` - the closed form ``P = Cbar^T (Cbar Bbar)^-1 Cbar + N^T P_I N`` (4.34)/(C.24),
- :func:`q_tilde` - (4.30), :func:`rho_star` - (4.29), :func:`psi_max` - (4.27).

Examples
--------
>>> import numpy as np
>>> M, N = null_pair(np.array([[1.0], [0.0]]), np.array([[1.0, 0.0]]))
>>> (N @ M).round(12).tolist()
[[1.0]]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vfa.controller.design.lqr import weight_matrix
from vfa.controller.design.squaring_up import sign_normalize
from vfa.controller.design.system_invariants import numerical_rank
from vfa.controller.errors import DesignError
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = [
    "mixing_matrix",
    "null_pair",
    "rinv_4_21",
    "lyapunov_PI",
    "ZeroDynamicsLyapunov",
    "h_4_23",
    "eps_bound",
    "qi_minimising_eps_bound",
    "kyp_P",
    "q_tilde",
    "psi_max",
    "rho_star",
    "EpsBound",
]


def mixing_matrix(Bbar, C, variant: str = "svd") -> np.ndarray:
    """Output mixing ``S`` (p x p) with ``S C Bbar`` symmetric positive definite.

    ``variant="svd"`` (4.38)/(4.39) with ``R_v0 = I``: ``S = U V^T``, where
    ``U Sigma V^T = svd(Bbar^T C^T)``; then ``S C Bbar = U Sigma U^T``.
    ``variant="transpose"`` (4.16): ``S = (C Bbar)^T``; then ``S C Bbar = (C Bbar)^T C Bbar``.

    Examples
    --------
    >>> mixing_matrix(np.eye(2), np.array([[0.0, 2.0], [1.0, 0.0]])).tolist()
    [[0.0, 1.0], [1.0, 0.0]]
    """
    Bbar = np.asarray(Bbar, dtype=float)
    C = np.asarray(C, dtype=float)
    CB = C @ Bbar
    if CB.shape[0] != CB.shape[1] or numerical_rank(CB) < CB.shape[0]:
        raise DesignError(f"C Bbar must be square and invertible (shape {CB.shape}, rank "
                          f"{numerical_rank(CB)})")
    if variant == "svd":
        U, _, Vt = np.linalg.svd(Bbar.T @ C.T)
        return U @ Vt
    if variant in ("transpose", "4.16"):
        return CB.T.copy()
    raise DesignError(f"mixing matrix variant must be 'svd' or 'transpose', got {variant!r}")


def null_pair(Bbar, Cbar) -> tuple[np.ndarray, np.ndarray]:
    """``M`` (orthonormal basis of null(Cbar), n x (n-p)) and
    ``N = M^T [I - Bbar (Cbar Bbar)^-1 Cbar]`` ((n-p) x n), so ``Cbar M = 0``,
    ``N Bbar = 0``, ``N M = I`` (Corollary 3.2, (3.10) with r = 1); ``N A M`` are the
    zero dynamics of {A, Bbar, Cbar}."""
    Bbar = np.asarray(Bbar, dtype=float)
    Cbar = np.asarray(Cbar, dtype=float)
    n = Bbar.shape[0]
    M = sign_normalize(sla.null_space(Cbar))
    N = M.T @ (np.eye(n) - Bbar @ np.linalg.solve(Cbar @ Bbar, Cbar))
    return M, N


def rinv_4_21(Abar, Bbar, Cbar, eps: float) -> np.ndarray:
    """(4.21): ``R^-1 = (CB)^-1 ((C A B)^T + C A B) (CB)^-1 + eps I`` with bars.

    Returns the matrix even when it is not positive definite (the caller checks)."""
    CB = Cbar @ Bbar
    CAB = Cbar @ Abar @ Bbar
    CBi = np.linalg.inv(CB)
    R = CBi @ (CAB.T + CAB) @ CBi
    R = 0.5 * (R + R.T)
    return R + eps * np.eye(R.shape[0])


@dataclass(frozen=True, eq=False)
class ZeroDynamicsLyapunov:
    """(4.24) for any ``Q_I`` of one ``Z = N Abar M``: Hurwitz check and real Schur form of
    ``Z^T`` once, then per ``Q_I`` the rest of Bartels-Stewart exactly as
    :func:`scipy.linalg.solve_continuous_lyapunov` does it (same LAPACK calls in the same
    order, so the same bits) - the ``Q_I`` search of :func:`qi_minimising_eps_bound` solves
    (4.24) ~70 times on one ``Z``.

    Examples
    --------
    >>> import numpy as np
    >>> zl = ZeroDynamicsLyapunov.of(np.diag([-1.0, -2.0]), np.eye(2), np.eye(2))
    >>> zl.solve(2.0).round(3).tolist()
    [[1.0, 0.0], [0.0, 0.5]]
    """

    Z: np.ndarray
    r: np.ndarray
    u: np.ndarray

    @classmethod
    def of(cls, Abar, M, N) -> ZeroDynamicsLyapunov:
        """Raises :class:`DesignError` when ``N Abar M`` is not Hurwitz (then ``P_I`` is not
        positive definite - e.g. when the shift of Abar violates (4.18))."""
        Z = np.atleast_2d(np.asarray(N @ Abar @ M, dtype=float))
        k = Z.shape[0]
        ez = np.linalg.eigvals(Z)
        if k and not np.all(ez.real < 0):
            raise DesignError(
                f"(4.24): zero dynamics N Abar M not Hurwitz (max Re = {max(ez.real):.4g}); "
                "the shift of Abar must satisfy (4.18)"
            )
        r, u = sla.schur(Z.T, output="real") if k else (Z.T, Z.T)
        return cls(Z, r, u)

    def solve(self, QI) -> np.ndarray:
        """``P_I`` of (4.24) (symmetrised)."""
        k = self.Z.shape[0]
        q = -weight_matrix(QI, k, "QI")
        if k == 0:
            return np.zeros((0, 0))
        f = self.u.conj().T.dot(q.dot(self.u))
        y, scale, info = sla.lapack.dtrsyl(self.r, self.r, f, tranb="T")
        if info < 0:
            raise DesignError(f"(4.24): LAPACK dtrsyl failed (argument {-info})")
        y *= scale
        P = self.u.dot(y).dot(self.u.conj().T)
        return 0.5 * (P + P.T)


def lyapunov_PI(Abar, M, N, QI) -> np.ndarray:
    """(4.24): ``P_I (N Abar M) + (N Abar M)^T P_I = -Q_I`` (:class:`ZeroDynamicsLyapunov`).

    Raises :class:`DesignError` when ``N Abar M`` is not Hurwitz (then ``P_I`` is not
    positive definite - e.g. when the shift of Abar violates (4.18))."""
    return ZeroDynamicsLyapunov.of(Abar, M, N).solve(QI)


def h_4_23(Abar, Bbar, Cbar, M, N, PI) -> np.ndarray:
    """(4.23): ``H = M^T Abar^T Cbar^T + P_I N Abar Bbar`` ((n-p) x p)."""
    return M.T @ Abar.T @ Cbar.T + PI @ N @ Abar @ Bbar


@dataclass(frozen=True)
class EpsBound:
    """The bound (4.22): ``eps_bar = max(eps1, eps2)``."""

    eps1: float
    eps2: float
    QI: float

    @property
    def eps_bar(self) -> float:
        """``max(eps1, eps2)``."""
        return max(self.eps1, self.eps2)


def eps_bound(Abar_R, Abar_P, Bbar, Cbar, M, N, QI, PI: np.ndarray | None = None
              ) -> EpsBound:
    """(4.22) with ``eps1`` from ``Abar_R`` (the Abar of (4.21)) and ``eps2`` from
    ``H``, ``P_I`` built with ``Abar_P`` ((4.23)-(4.24)); ``QI`` scalar (``PI``: the
    solution of (4.24) for this ``QI`` when known)."""
    CB = Cbar @ Bbar
    CBi = np.linalg.inv(CB)
    CAB = Cbar @ Abar_R @ Bbar
    e1 = float(np.max(np.linalg.eigvals(-CBi @ (CAB.T + CAB) @ CBi).real))
    if PI is None:
        PI = lyapunov_PI(Abar_P, M, N, QI)
    H = h_4_23(Abar_P, Bbar, Cbar, M, N, PI)
    k = M.shape[1]
    QIm = weight_matrix(QI, k, "QI")
    E2 = CBi.T @ H.T @ np.linalg.solve(QIm, H) @ CBi
    e2 = float(np.max(np.linalg.eigvals(E2).real)) if k else 0.0
    return EpsBound(e1, e2, float(np.mean(np.diag(QIm))) if k else float(np.asarray(QI).mean()))


def qi_minimising_eps_bound(Abar_R, Abar_P, Bbar, Cbar, M, N) -> EpsBound:
    """The scalar ``Q_I = q I`` that minimises ``eps_bar`` of (4.22) (1-D search in log q;
    (4.24) factorised once).

    The 57-point grid that brackets the minimum uses ``P_I(q I) = q P_I(I)`` ((4.24) is
    linear in ``Q_I``: one Lyapunov solve for the grid); the bounded refinement and the
    returned bound solve (4.24) at each of their ``q``."""
    from scipy.optimize import minimize_scalar  # 0.3 s to import: only where it is used

    lyap = ZeroDynamicsLyapunov.of(Abar_P, M, N)
    P1 = lyap.solve(1.0)

    def bound(q: float) -> EpsBound:
        return eps_bound(Abar_R, Abar_P, Bbar, Cbar, M, N, q, PI=lyap.solve(q))

    def f(lq: float) -> float:
        return bound(float(np.exp(lq))).eps_bar

    def f_grid(lq: float) -> float:
        q = float(np.exp(lq))
        return eps_bound(Abar_R, Abar_P, Bbar, Cbar, M, N, q, PI=q * P1).eps_bar

    grid = np.linspace(np.log(1e-6), np.log(1e8), 57)
    vals = [f_grid(g) for g in grid]
    i = int(np.argmin(vals))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    q = float(np.exp(res.x)) if res.fun <= f(grid[i]) else float(np.exp(grid[i]))
    return bound(q)


def kyp_P(Bbar, Cbar, N, PI) -> np.ndarray:
    """(4.34)/(C.24): ``P = Cbar^T (Cbar Bbar)^-1 Cbar + N^T P_I N`` (then ``P Bbar = Cbar^T``)."""
    P = Cbar.T @ np.linalg.solve(Cbar @ Bbar, Cbar) + N.T @ PI @ N
    return 0.5 * (P + P.T)


def q_tilde(Bbar, Cbar, N, H, Rinv, eps: float, QI) -> np.ndarray:
    """(4.30): ``-N^T H (CB)^-1 Cbar - Cbar^T (CB)^-1 H^T N + Cbar^T (R^-1 + eps I) Cbar
    + N^T Q_I N``."""
    CBi = np.linalg.inv(Cbar @ Bbar)
    X = N.T @ H @ CBi @ Cbar
    k = N.shape[0]
    Qt = -X - X.T + Cbar.T @ (Rinv + eps * np.eye(Rinv.shape[0])) @ Cbar
    Qt = Qt + N.T @ weight_matrix(QI, k, "QI") @ N
    return 0.5 * (Qt + Qt.T)


def psi_max(S1C, Lambda_max: float, Theta_max: float, l_phi: float = 1.0) -> float:
    """(4.27): ``Psi_max = l_phi^2 / 4 * Lambda_max^2 * Theta_max^2 * ||S_1 C||``."""
    return float(l_phi**2 / 4.0 * Lambda_max**2 * Theta_max**2 * np.linalg.norm(S1C, 2))


def rho_star(Psi_max: float, S1, S, mu: float, Qt) -> float:
    """(4.29): ``Psi_max^2 ||S_1||^2 / (2 mu^2 lambda_min(Q~) lambda_min(S^T S))``
    (``inf`` when ``lambda_min(Q~) <= 0``)."""
    lq = float(np.min(np.linalg.eigvalsh(Qt)))
    ls = float(np.min(np.linalg.eigvalsh(S.T @ S)))
    if lq <= 0 or mu <= 0:
        return float("inf")
    return float(Psi_max**2 * np.linalg.norm(S1, 2) ** 2 / (2 * mu**2 * lq * ls))
