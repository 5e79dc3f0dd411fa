"""Frequency responses ``C (sI - A)^-1 B`` at many points after one factorisation of ``A``.

- :class:`SchurCascade` - the complex Schur form of each diagonal block of a block lower
  triangular ``A`` (:func:`cascade_blocks`; the observer loop (C.48) splits into plant and
  observer blocks), then per point triangular solves (blocked back-substitution) and one
  step of iterative refinement: backward stable, ``O(n^2 m)`` per point;
- :class:`ModalResponse` - ``C V (sI - Lambda)^-1 V^-1 B`` for a well diagonalisable ``A``
  (eigenvector condition number below :data:`MODAL_MAX_COND`), ``O(n p m)`` per point, for
  the search grids of the margins.

Examples
--------
>>> A = np.array([[-1.0, 0.0], [1.0, -2.0]]); B = np.array([[1.0], [0.0]])
>>> C = np.array([[0.0, 1.0]])
>>> G = SchurCascade.of(A).transfer(B, C, np.array([1j]))   # 1 / ((s + 1)(s + 2))
>>> bool(np.allclose(G[0, 0, 0], 1 / ((1j + 1) * (1j + 2))))
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = ["MODAL_MAX_COND", "cascade_blocks", "SchurCascade", "ModalResponse"]

#: Rows of a diagonal block of the blocked back-substitution (:func:`_solve_shifted`; the
#: updates above a block are one matrix product; 64 measured best for n = 80..1280 here).
_BLOCK = 64
#: Complex right-hand-side entries per frequency chunk of :meth:`LoopGain.freqresp`.
_CHUNK = 2 ** 22
#: Largest eigenvector condition number (LAPACK's 1-norm estimate) for which a search grid
#: is evaluated in modal coordinates (:attr:`LoopGain.modal`): its forward error is
#: ``~cond * 1e-16`` relative, far below what places a minimum or a crossing; every reported
#: number is a refined Schur point value either way.
MODAL_MAX_COND = 1e6
#: Smallest diagonal block kept separate by :func:`cascade_blocks` (smaller ones merge).
_MIN_CASCADE = 32


def cascade_blocks(A: np.ndarray, min_size: int = _MIN_CASCADE) -> list[tuple[int, int]]:
    """Diagonal blocks ``[(i0, i1), ...]`` of a block lower triangular ``A`` (exact zeros
    above them), neighbours merged until each has ``min_size`` rows (the last may be
    smaller only when it is the only one).

    The observer loop (C.48) ``[[A, 0], [L C, A - BK - LC]]`` splits at ``n``: its two
    blocks are factorised apart, which is 4x cheaper than one ``2n`` Schur form and keeps
    the plant block's rounding at the scale of ``A`` instead of the (often 1e4 times
    larger) observer block's.

    Examples
    --------
    >>> F = np.ones((40, 40))
    >>> A = np.block([[F, np.zeros((40, 40))], [F, F]])
    >>> cascade_blocks(A) == [(0, 40), (40, 80)], cascade_blocks(A, min_size=50) == [(0, 80)]
    (True, True)
    """
    n = A.shape[0]
    if n == 0:
        return []
    nz = A != 0
    last = np.where(nz.any(axis=1), n - 1 - np.argmax(nz[:, ::-1], axis=1), -1)
    reach = np.maximum.accumulate(last)
    cuts = [k for k in range(1, n) if reach[k - 1] < k]
    edges = [0]
    for k in cuts:
        if k - edges[-1] >= min_size:
            edges.append(k)
    if n - edges[-1] < min_size and len(edges) > 1:
        edges.pop()
    edges.append(n)
    return list(zip(edges[:-1], edges[1:], strict=False))


def _solve_shifted(T: np.ndarray, X: np.ndarray, s: np.ndarray) -> None:
    """In place: ``X[:, k, :] <- (s_k I - T)^-1 X[:, k, :]`` for an upper triangular ``T``
    and ``X`` of shape ``(n, len(s), m)``.

    A few points: one LAPACK triangular solve each. Many: blocked back-substitution on all
    points at once - inside a diagonal block of :data:`_BLOCK` rows one row at a time
    (vectorised over the points), above the block one matrix product.
    """
    n, nf, m = X.shape
    if nf <= 4:
        for k, sk in enumerate(s):
            M = -T
            M.flat[:: n + 1] += sk
            X[:, k, :] = sla.solve_triangular(M, X[:, k, :], check_finite=False)
        return
    X2 = X.reshape(n, nf * m)
    inv = 1.0 / (s[None, :] - np.diag(T)[:, None])
    for i1 in range(n, 0, -_BLOCK):
        i0 = max(0, i1 - _BLOCK)
        for i in range(i1 - 1, i0 - 1, -1):
            if i + 1 < i1:
                X2[i] += T[i, i + 1:i1] @ X2[i + 1:i1]
            X[i] *= inv[i][:, None]
        if i0:
            X2[:i0] += T[:i0, i0:i1] @ X2[i0:i1]


@dataclass(frozen=True)
class SchurCascade:
    """Solves ``(sI - A) X = R`` for many points ``s`` after one factorisation of ``A``.

    Per diagonal block ``j`` of a block lower triangular ``A`` (:func:`cascade_blocks`; a
    general ``A`` is one block): ``A_jj = Z_j T_j Z_j^H``, the complex Schur form (``T_j``
    upper triangular). A solve is block forward substitution in the original coordinates,
    ``X_j = Z_j (sI - T_j)^-1 Z_j^H (R_j + sum_(i<j) A_ji X_i)``, ``O(n^2 m)`` per point;
    :meth:`transfer` adds one step of iterative refinement (residual with ``A`` itself).
    """

    A: np.ndarray
    blocks: tuple[tuple[int, int], ...]
    T: tuple[np.ndarray, ...]
    Z: tuple[np.ndarray, ...]

    @classmethod
    def of(cls, A: np.ndarray) -> SchurCascade:
        """Factorise ``A``: the real Schur form of each block (LAPACK ``dgees``) made
        complex-triangular by :func:`scipy.linalg.rsf2csf` (about 2.5x cheaper than
        ``zgees`` and as backward stable)."""
        blocks = tuple(cascade_blocks(A))
        Ts, Zs = [], []
        for i0, i1 in blocks:
            T, Z = sla.schur(A[i0:i1, i0:i1], output="real")
            T, Z = sla.rsf2csf(T, Z, check_finite=False)
            Ts.append(T)
            Zs.append(Z)
        return cls(A, blocks, tuple(Ts), tuple(Zs))

    def solve(self, R: np.ndarray, s: np.ndarray) -> np.ndarray:
        """``X[:, k, :] = (s_k I - A)^-1 R[:, k, :]`` for ``R`` of shape ``(n, len(s), m)``."""
        n, nf, m = R.shape
        X = np.empty((n, nf, m), dtype=complex)
        X2 = X.reshape(n, nf * m)
        R2 = R.reshape(n, nf * m)
        for (j0, j1), T, Z in zip(self.blocks, self.T, self.Z, strict=True):
            rhs = R2[j0:j1].astype(complex)
            if j0:
                rhs += self.A[j0:j1, :j0] @ X2[:j0]
            Y = (Z.conj().T @ rhs).reshape(j1 - j0, nf, m)
            _solve_shifted(T, Y, s)
            X2[j0:j1] = Z @ Y.reshape(j1 - j0, nf * m)
        return X

    def transfer(self, B: np.ndarray, C: np.ndarray, s: np.ndarray,
                 refine: bool = True) -> np.ndarray:
        """``C (s_k I - A)^-1 B`` stacked ``(len(s), p, m)``.

        ``refine``: one step of fixed-precision iterative refinement, the residual
        ``B - (s I - A) X`` formed with ``A`` itself. It brings the Schur solve's error at
        ill-conditioned points (lightly damped modes, ``cond ~ 1e9``: 4e-9 relative
        without, measured) down to that of a dense LU solve (5e-11), for about 5x the
        ``O(n^2 m)`` work per point.
        """
        s = np.asarray(s, dtype=complex)
        n, m = B.shape
        out = np.zeros((len(s), C.shape[0], m), dtype=complex)
        if n == 0 or len(s) == 0:
            return out
        step = max(1, _CHUNK // (n * m))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for k0 in range(0, len(s), step):
                sk = s[k0:k0 + step]
                nf = len(sk)
                Rb = np.broadcast_to(B[:, None, :], (n, nf, m))
                X = self.solve(Rb, sk)
                X2 = X.reshape(n, nf * m)
                if refine:
                    res = Rb - sk[None, :, None] * X + (self.A @ X2).reshape(n, nf, m)
                    X += self.solve(res, sk)
                out[k0:k0 + nf] = (C @ X2).reshape(-1, nf, m).transpose(1, 0, 2)
        return out


@dataclass(frozen=True)
class ModalResponse:
    """``C (sI - A)^-1 B = CV (sI - Lambda)^-1 V^-1 B`` for a diagonalisable ``A = V Lambda
    V^-1``: ``O(n p m)`` per point instead of the Schur solve's ``O(n^2 m)``."""

    CV: np.ndarray
    lam: np.ndarray
    WB: np.ndarray

    @classmethod
    def of(cls, A: np.ndarray, B: np.ndarray, C: np.ndarray,
           max_cond: float | None = None) -> ModalResponse | None:
        """The modal form, or None when ``A``'s eigenvectors are worse conditioned than
        ``max_cond`` (default :data:`MODAL_MAX_COND`; or singular: a defective ``A``)."""
        max_cond = MODAL_MAX_COND if max_cond is None else max_cond
        lam, V = np.linalg.eig(A)
        lu, piv, info = sla.lapack.zgetrf(V.astype(complex))
        if info != 0:
            return None
        rcond, _ = sla.lapack.zgecon(lu, np.linalg.norm(V, 1), norm="1")
        if not rcond * max_cond > 1.0:
            return None
        WB, _ = sla.lapack.zgetrs(lu, piv, B.astype(complex))
        return cls(C @ V, lam, WB)

    def transfer(self, s: np.ndarray) -> np.ndarray:
        """``C (s_k I - A)^-1 B`` stacked ``(len(s), p, m)``."""
        out = np.empty((len(s), self.CV.shape[0], self.WB.shape[1]), dtype=complex)
        step = max(1, _CHUNK // max(1, self.lam.size))
        for k0 in range(0, len(s), step):
            R = 1.0 / (s[k0:k0 + step, None] - self.lam[None, :])
            out[k0:k0 + step] = np.einsum("pk,sk,km->spm", self.CV, R, self.WB, optimize=True)
        return out
