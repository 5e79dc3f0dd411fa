"""Structural invariants of ``{A, B, C, D}`` the assumptions are stated in (Definitions 3.4-3.5).

Measurements that return numbers and never raise:

- :func:`numerical_rank` - rank by singular values relative to the largest (:data:`RANK_RTOL`);
- :func:`transmission_zeros` - the finite invariant zeros (Definition 3.4), via SLICOT
  AB08ND (``slycot.ab08nd``);
- :func:`input_relative_degree` - the relative degree of each input (Definition 3.5 i));
- :func:`markov_rank` - ``rank(C A^(r-1) B)`` (Definition 3.5 ii)).

Examples
--------
>>> A = np.array([[0.0, 1.0], [0.0, 0.0]]); B = np.array([[0.0], [1.0]])
>>> input_relative_degree(A, B, np.array([[1.0, 0.0]])), markov_rank(A, B, np.eye(2)[:1], 2)
((2,), 1)
"""

from __future__ import annotations

import numpy as np
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = ["RANK_RTOL", "STABILITY_TOL", "numerical_rank", "transmission_zeros",
           "input_relative_degree", "markov_rank"]

#: Relative tolerance for rank decisions (singular value / largest singular value).
RANK_RTOL = 1e-9
#: Zeros/eigenvalues with real part >= -STABILITY_TOL * scale count as not stable.
STABILITY_TOL = 1e-9


def numerical_rank(M: np.ndarray, rtol: float = RANK_RTOL) -> int:
    """Rank of ``M``: number of singular values above ``rtol * sigma_max``.

    Examples
    --------
    >>> numerical_rank(np.array([[1.0, 2.0], [2.0, 4.0]]))
    1
    """
    M = np.atleast_2d(np.asarray(M, dtype=float))
    if M.size == 0:
        return 0
    sv = np.linalg.svd(M, compute_uv=False)
    if sv[0] == 0.0:
        return 0
    return int(np.sum(sv > rtol * sv[0]))


def transmission_zeros(A, B, C, D=None) -> np.ndarray:
    """Finite transmission (invariant) zeros of {A, B, C, D} (Definition 3.4).

    Uses SLICOT AB08ND: a regular pencil ``(Af - lambda Bf)`` whose generalized
    eigenvalues are the invariant zeros; works for non-square systems (non-square
    systems generically have none). Sorted by real part.

    Examples
    --------
    >>> A = np.array([[-1.0, 0.0], [0.0, -2.0]]); B = np.array([[1.0], [1.0]])
    >>> C = np.array([[1.0, 1.0]])  # (s+1.5)*2 / ((s+1)(s+2))
    >>> transmission_zeros(A, B, C).round(6).tolist()
    [(-1.5+0j)]
    """
    from slycot import ab08nd

    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    C = np.asarray(C, dtype=float)
    n, m = B.shape
    p = C.shape[0]
    D = np.zeros((p, m)) if D is None else np.asarray(D, dtype=float)
    if n == 0:
        return np.zeros(0, dtype=complex)
    out = ab08nd(n, m, p, A, B, C, D, equil="S")
    nu = int(out[0])
    if nu == 0:
        return np.zeros(0, dtype=complex)
    Af, Bf = out[-2][:nu, :nu], out[-1][:nu, :nu]
    z = sla.eigvals(Af, Bf)
    z = z[np.isfinite(z)]
    return np.asarray(z[np.lexsort((z.imag, z.real))], dtype=complex)


def input_relative_degree(A, B, C, rtol: float = RANK_RTOL) -> tuple[int, ...]:
    """Input relative degree of each input (Definition 3.5 i)): the smallest ``r_j``
    with ``C A^(r_j - 1) b_j != 0``; ``0`` is never returned (no feedthrough here);
    an input with ``C A^k b_j = 0`` for all ``k < n`` gets ``n + 1`` (no relative degree).

    Examples
    --------
    >>> A = np.array([[0.0, 1.0], [0.0, 0.0]]); C = np.array([[1.0, 0.0]])
    >>> input_relative_degree(A, np.array([[0.0], [1.0]]), C)
    (2,)
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    C = np.asarray(C, dtype=float)
    n = A.shape[0]
    out = []
    for j in range(B.shape[1]):
        v = B[:, j].copy()
        ref = max(np.linalg.norm(v), 1e-300)
        rj = n + 1
        for k in range(n):
            ref = max(ref, np.linalg.norm(v))
            if np.linalg.norm(C @ v) > rtol * np.linalg.norm(C, 2) * ref * 1e2:
                rj = k + 1
                break
            v = A @ v
        out.append(rj)
    return tuple(out)


def markov_rank(A, B, C, r: int = 1) -> int:
    """``rank(C A^(r-1) B)`` (Definition 3.5 ii) for uniform relative degree ``r``).

    Examples
    --------
    >>> markov_rank(np.zeros((2, 2)), np.eye(2), np.eye(2))
    2
    """
    A = np.asarray(A, dtype=float)
    M = np.asarray(C, dtype=float) @ np.linalg.matrix_power(A, r - 1) @ np.asarray(B, dtype=float)
    return numerical_rank(M)
