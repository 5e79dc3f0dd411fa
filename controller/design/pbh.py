"""Popov-Belevitch-Hautus (PBH) tests of controllability, stabilizability and observability.

For each distinct eigenvalue ``lambda`` of ``A``, the relative smallest singular value of
``[A - lambda I, B]`` (0: an uncontrollable mode) (:func:`pbh_margins`); one dense SVD per
eigenvalue below :data:`PBH_ITERATIVE_MIN_N` states, above it Hessenberg reduction, Givens
sweeps and subspace inverse iteration on all eigenvalues of a batch at once
(:func:`pbh_sigma_min`). :func:`uncontrollable_modes` / :func:`unobservable_modes` are
the modes that fail the rank test (``unstable_only``: the stabilizability test).

Examples
--------
>>> uncontrollable_modes(np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]))
[(-2+0j)]
"""

from __future__ import annotations

import numpy as np
from vfa.controller.design.system_invariants import RANK_RTOL
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = ["PBH_ITERATIVE_MIN_N", "pbh_sigma_min", "pbh_margins", "uncontrollable_modes",
           "unobservable_modes"]


def _distinct(eigs: np.ndarray, tol: float) -> list[complex]:
    """The eigenvalues in order, each dropped that lies within ``tol`` of one kept before it
    (greedy; the distances of all pairs computed at once).

    Examples
    --------
    >>> _distinct(np.array([1.0, 1.0 + 1e-12, 2.0]), 1e-9)
    [(1+0j), (2+0j)]
    """
    eigs = np.asarray(eigs, dtype=complex).reshape(-1)
    near = np.abs(eigs[:, None] - eigs[None, :]) <= tol
    kept = np.zeros(eigs.size, dtype=bool)
    for i in range(eigs.size):
        kept[i] = not near[i, :i][kept[:i]].any()
    return [complex(lam) for lam in eigs[kept]]


#: From this many states on, :func:`pbh_margins` uses :func:`pbh_sigma_min` (below it one
#: dense SVD per eigenvalue is faster; every 3-wing design plant is below).
PBH_ITERATIVE_MIN_N = 64
#: Eigenvalues per batch of :func:`pbh_sigma_min` (rows of the Givens sweeps).
_PBH_BATCH = 32
#: Vectors of the subspace inverse iteration of :func:`pbh_sigma_min`.
_PBH_BLOCK = 3
#: Inverse-iteration sweeps of :func:`pbh_sigma_min` before it falls back to an SVD.
_PBH_MAX_SWEEPS = 200


def _givens_rows(X: np.ndarray, i: int, k: int, j: int) -> None:
    """In place, for every matrix of the batch ``X``: rotate rows ``i`` and ``k`` (columns
    ``j:``) so that ``X[:, k, j]`` becomes zero."""
    a, c = X[:, i, j].copy(), X[:, k, j].copy()
    r = np.sqrt(np.abs(a) ** 2 + np.abs(c) ** 2)
    ok = r > 0
    ca, cc = np.ones_like(a), np.zeros_like(c)
    ca[ok], cc[ok] = a[ok] / r[ok], c[ok] / r[ok]
    xi, xk = X[:, i, j:].copy(), X[:, k, j:]
    X[:, i, j:] = ca.conj()[:, None] * xi + cc.conj()[:, None] * xk
    X[:, k, j:] = -cc[:, None] * xi + ca[:, None] * xk


def pbh_sigma_min(A, B, lams) -> np.ndarray:
    """``sigma_min([A - lambda I, B])`` for each ``lambda`` of ``lams`` in ``O(n^2 m)`` each.

    ``A = Q H^T Q^T`` with ``H`` the upper Hessenberg form of ``A^T`` (once), so the
    singular values are those of ``X = [H - conj(lambda) I; (Q^T B)^T]`` (``(n + m) x n``):
    Givens rotations (``n - 1``, batched over the eigenvalues) make its Hessenberg part
    triangular, LAPACK's triangular-pentagonal QR (``ztpqrt``) takes in the ``m`` rows of
    ``B``, giving ``R``, and subspace inverse iteration on ``R^H R`` (triangular solves,
    :func:`_smallest_singular_value`) gives its smallest singular value. Any eigenvalue
    whose iteration has not settled to rounding after :data:`_PBH_MAX_SWEEPS` sweeps (or
    meets an exactly singular ``R``) gets a dense SVD. Agrees with the SVD of
    ``[A - lambda I, B]`` to rounding (``~1e-16 ||[A, B]||``).

    Examples
    --------
    >>> A = np.diag([-1.0, -2.0]); B = np.array([[1.0], [0.0]])
    >>> [round(float(s), 12) for s in pbh_sigma_min(A, B, [-1.0, -2.0])]
    [1.0, 0.0]
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    lams = np.asarray(lams, dtype=complex).reshape(-1)
    n, m = B.shape
    out = np.empty(lams.size)
    if n == 0 or lams.size == 0:
        out[:] = 1.0
        return out
    H, Q = sla.hessenberg(A.T, calc_q=True)
    BtT = (Q.T @ B).T
    upper = ~np.tri(n, n, -1, dtype=bool)  # np.triu's mask, built once
    for b0 in range(0, lams.size, _PBH_BATCH):
        lam = lams[b0:b0 + _PBH_BATCH]
        X = np.empty((lam.size, n + m, n), dtype=complex)
        X[:, :n] = H[None]
        X[:, np.arange(n), np.arange(n)] -= lam.conj()[:, None]
        X[:, n:] = BtT[None]
        for j in range(n - 1):
            _givens_rows(X, j, j + 1, j)
        R = np.empty((lam.size, n, n), dtype=complex)
        for b in range(lam.size):  # [R0; B^T rows]: LAPACK's triangular-pentagonal QR
            R[b], _, _, info = sla.lapack.ztpqrt(0, min(n, 32), np.where(upper, X[b, :n], 0),
                                                 X[b, n:])
            if info != 0:
                raise ValueError(f"LAPACK ztpqrt failed (argument {-info})")
        # ztpqrt writes on and above the diagonal only: R is upper triangular as it stands
        out[b0:b0 + lam.size] = _smallest_singular_value(R, A, B, lam)
    return out


def _smallest_singular_value(R: np.ndarray, A, B, lam) -> np.ndarray:
    """Subspace inverse iteration for ``sigma_min`` of each upper triangular ``R`` of the
    batch (:func:`pbh_sigma_min`): sweeps ``V <- orth(R^-1 R^-H V)`` on
    :data:`_PBH_BLOCK` vectors with a Rayleigh-Ritz estimate (rate ``(s_1 / s_4)^2``
    instead of ``(s_1 / s_2)^2`` when the smallest singular values cluster) until the
    estimate's remaining error, extrapolated from two successive changes (geometric
    convergence), is below ``1e-14`` relative; an exactly singular ``R`` or no convergence
    -> dense SVD."""
    nb, n = R.shape[0], R.shape[1]
    k = min(_PBH_BLOCK, n)
    out = np.empty(nb)
    eye = np.eye(A.shape[0])
    V0 = np.linalg.qr(np.vander(np.linspace(1.0, 2.0, n), k, increasing=True))[0]
    # the LAPACK calls sla.solve_triangular makes, without its per-call checks: R^-H V on a
    # Fortran copy of R made once (a C-ordered R would be copied in every sweep), R^-1 W as
    # the transposed lower-triangular solve on the C-ordered R (no copy)
    trtrs = sla.lapack.ztrtrs
    for b in range(nb):
        Rb = R[b]
        Rf = np.asfortranarray(Rb)
        s = np.nan
        if np.all(np.diag(Rb) != 0):
            V = V0.astype(complex)
            est, d_prev = np.inf, np.inf
            with np.errstate(all="ignore"):
                for sweep in range(_PBH_MAX_SWEEPS):
                    W, _ = trtrs(Rf, V, lower=0, trans=2)   # no zero on R's diagonal
                    mu = np.linalg.eigvalsh(W.conj().T @ W)[-1]  # Ritz value of (R^H R)^-1
                    new = 1.0 / np.sqrt(mu)
                    d = abs(est - new)
                    ratio = d / d_prev if np.isfinite(d_prev) and d_prev > 0 else 1.0
                    est, d_prev = new, d
                    if not np.isfinite(new):
                        break
                    # error left ~ d r / (1 - r) for a geometric rate r = d_k / d_(k-1)
                    if d <= 1e-16 * new or (sweep >= 2 and ratio < 1.0
                                            and d * ratio <= 1e-14 * new * (1.0 - ratio)):
                        s = new
                        break
                    V = np.linalg.qr(trtrs(Rb.T, W, lower=1, trans=1)[0])[0]
        out[b] = s if np.isfinite(s) else \
            np.linalg.svd(np.hstack([A - lam[b] * eye, B]), compute_uv=False)[-1]
    return out


def pbh_margins(A, B, unstable_only: bool = False) -> list[tuple[complex, float]]:
    """PBH test: for each distinct eigenvalue of ``A`` (``unstable_only``: each with
    ``Re >= 0``, the stabilizability test), the relative smallest singular value of
    ``[A - lambda I, B]`` (0 = uncontrollable mode). Use with ``(A^T, C^T)`` for
    observability.

    Examples
    --------
    >>> [round(s, 3) for _, s in pbh_margins(np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]))]
    [0.5, 0.0]
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n = A.shape[0]
    scale = max(1.0, np.linalg.norm(np.hstack([A, B]), 2))
    lams = [lam for lam in _distinct(np.linalg.eigvals(A), 1e-8 * scale)
            if not (unstable_only and lam.real < 0)]
    # A, B real: [A - conj(lam) I, B] is the conjugate matrix, same singular values
    # (LAPACK returns exact conjugate pairs): one value per pair
    todo = [lam for lam in lams if lam.imag >= 0 or lam.conjugate() not in lams]
    if n >= PBH_ITERATIVE_MIN_N:
        vals = pbh_sigma_min(A, B, todo)
    else:
        vals = [np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)[-1]
                if n else 1.0 for lam in todo]
    done = {lam: float(v / scale) if n else 1.0 for lam, v in zip(todo, vals, strict=True)}
    return [(lam, done[lam] if lam in done else done[lam.conjugate()]) for lam in lams]


def uncontrollable_modes(A, B, rtol: float = RANK_RTOL,
                         unstable_only: bool = False) -> list[complex]:
    """Eigenvalues of ``A`` that fail the PBH rank test for ``(A, B)`` (``unstable_only``:
    only those with ``Re >= 0`` are tested - the stabilizability test).

    Examples
    --------
    >>> uncontrollable_modes(np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]))
    [(-2+0j)]
    >>> uncontrollable_modes(np.diag([-1.0, 2.0]), np.zeros((2, 1)), unstable_only=True)
    [(2+0j)]
    """
    return [lam for lam, s in pbh_margins(A, B, unstable_only) if s <= rtol]


def unobservable_modes(A, C, rtol: float = RANK_RTOL) -> list[complex]:
    """Eigenvalues of ``A`` that fail the PBH rank test for ``(A, C)``."""
    return uncontrollable_modes(np.asarray(A).T, np.asarray(C).T, rtol)
