"""Input-loop gains and stability margins (classical and return-difference).

The loop is broken at the plant input (negative feedback, ``u = -w``):

- LQR: :math:`L_u^*(s) = K (sI - A)^{-1} B` (C.47) - :func:`lqr_loop`;
- observer-based: :math:`L_u(s) = K (sI - A + BK + LC)^{-1} L C (sI - A)^{-1} B` (C.48) -
  :func:`observer_loop`.

Return-difference (Lavretsky-Wise) margins, :func:`return_difference_margins`:
:math:`r_S = \\min_\\omega \\underline\\sigma(I + L_u(j\\omega))`,
:math:`r_T = \\min_\\omega \\underline\\sigma(I + L_u(j\\omega)^{-1})`,
``GM = [20 log10(1 - r_T), -20 log10(1 - r_S)]`` dB (an end is infinite when its r >= 1),
``PM = 2 asin(r / 2)`` with ``r = min(r_S, r_T)`` (``pm_S_deg``/``pm_T_deg`` give each).
These are the thesis' "[-44, 42] dB, +-59 deg" of Section 4.3.1.

Classical margins, :func:`classical_margins`: gain/phase crossovers of the SISO loop;
for ``m > 1`` loop-at-a-time (each channel broken with the others closed), worst case.

Examples
--------
>>> import numpy as np
>>> lg = lqr_loop(np.array([[0.0]]), np.array([[1.0]]), np.array([[1.0]]))  # L = 1/s
>>> mg = input_loop_margins(lg)
>>> round(mg.classical.pm_deg, 3), mg.gm_db[1]
(90.0, inf)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import lapack, rsf2csf, schur, solve_triangular
from vfa.controller.analysis.crossings import batched_roots
from vfa.controller.plants.plant import from_jsonable_float, to_jsonable
from vfa.model.lazy import lazy_property

__all__ = [
    "LoopGain",
    "lqr_loop",
    "observer_loop",
    "ClassicalMargins",
    "LoopMargins",
    "classical_margins",
    "return_difference_margins",
    "input_loop_margins",
    "default_omega",
    "freqresp_dense",
    "SchurCascade",
    "cascade_blocks",
]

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
            X[:, k, :] = solve_triangular(M, X[:, k, :], check_finite=False)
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
            T, Z = schur(A[i0:i1, i0:i1], output="real")
            T, Z = rsf2csf(T, Z, check_finite=False)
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
        lu, piv, info = lapack.zgetrf(V.astype(complex))
        if info != 0:
            return None
        rcond, _ = lapack.zgecon(lu, np.linalg.norm(V, 1), norm="1")
        if not rcond * max_cond > 1.0:
            return None
        WB, _ = lapack.zgetrs(lu, piv, B.astype(complex))
        return cls(C @ V, lam, WB)

    def transfer(self, s: np.ndarray) -> np.ndarray:
        """``C (s_k I - A)^-1 B`` stacked ``(len(s), p, m)``."""
        out = np.empty((len(s), self.CV.shape[0], self.WB.shape[1]), dtype=complex)
        step = max(1, _CHUNK // max(1, self.lam.size))
        for k0 in range(0, len(s), step):
            R = 1.0 / (s[k0:k0 + step, None] - self.lam[None, :])
            out[k0:k0 + step] = np.einsum("pk,sk,km->spm", self.CV, R, self.WB, optimize=True)
        return out


def freqresp_dense(loop: LoopGain, omega: np.ndarray) -> np.ndarray:
    """``L(j omega)`` by one dense complex solve per frequency (the reference the Schur
    path of :meth:`LoopGain.freqresp` replaced; kept for tests and ``make bench``).

    Examples
    --------
    >>> lg = lqr_loop(np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]))
    >>> w = np.array([0.5, 2.0])
    >>> bool(np.allclose(freqresp_dense(lg, w), lg.freqresp(w), rtol=1e-14))
    True
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    n = loop.A.shape[0]
    out = np.empty((len(omega), loop.C.shape[0], loop.B.shape[1]), dtype=complex)
    eye = np.eye(n)
    for k0 in range(0, len(omega), 512):
        w = omega[k0:k0 + 512]
        M = 1j * w[:, None, None] * eye[None] - loop.A[None]
        X = np.linalg.solve(M, np.broadcast_to(loop.B, (len(w),) + loop.B.shape))
        out[k0:k0 + 512] = loop.C[None] @ X + loop.D[None]
    return out


@dataclass(frozen=True, eq=False)
class LoopGain:
    """State-space loop gain ``L(s) = C (sI - A)^-1 B + D`` (m x m), negative feedback."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @lazy_property
    def factors(self) -> SchurCascade:
        """The Schur factorisation behind :meth:`freqresp` (computed once per loop)."""
        return SchurCascade.of(self.A)

    def freqresp(self, omega: np.ndarray) -> np.ndarray:
        """``L(j omega)`` stacked, shape ``(len(omega), m, m)``.

        One Schur factorisation (:attr:`factors`, cached; the two blocks of an observer
        loop apart) and per frequency triangular solves (:class:`SchurCascade`). Agrees
        with the dense solve of :func:`freqresp_dense` to rounding: both are backward
        stable, their forward errors are ``~1e-16 cond(j omega I - A)``.
        """
        return self._response(omega, refine=True)

    def _response(self, omega: np.ndarray, refine: bool) -> np.ndarray:
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        G = self.factors.transfer(self.B, self.C, 1j * omega, refine=refine)
        return G + self.D[None]

    @lazy_property
    def modal(self) -> ModalResponse | None:
        """The modal form behind the search grids (:func:`_grid_response`), or None when
        ``A`` is not well enough diagonalisable (:data:`MODAL_MAX_COND`)."""
        if self.A.shape[0] == 0:
            return None
        with np.errstate(all="ignore"):
            return ModalResponse.of(self.A, self.B, self.C)

    @lazy_property
    def _poles(self) -> np.ndarray:
        out = np.linalg.eigvals(self.A) if self.A.size else np.zeros(0, complex)
        out.setflags(write=False)
        return out

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` (computed once per loop)."""
        return self._poles


def lqr_loop(A, B, K) -> LoopGain:
    """:math:`L_u^* = K (sI - A)^{-1} B` (C.47)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    K = np.asarray(K, dtype=float)
    return LoopGain(A, B, K, np.zeros((K.shape[0], B.shape[1])))


def observer_loop(A, B, C, K, L) -> LoopGain:
    """(C.48): plant ``x' = A x + B v``, observer ``x_m' = (A - BK - LC) x_m + L C x``,
    ``w = K x_m``; ``L_u`` maps ``v -> w``."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    C = np.asarray(C, dtype=float)
    K = np.asarray(K, dtype=float)
    L = np.asarray(L, dtype=float)
    n, m = B.shape
    Acl = np.block([[A, np.zeros((n, n))], [L @ C, A - B @ K - L @ C]])
    Bcl = np.vstack([B, np.zeros((n, m))])
    Ccl = np.hstack([np.zeros((m, n)), K])
    return LoopGain(Acl, Bcl, Ccl, np.zeros((m, m)))


def default_omega(loop: LoopGain, n: int = 600, per_mode: int = 41) -> np.ndarray:
    """Frequency grid for the margin searches.

    A log grid over ``[1e-4, 1e4]`` widened to the loop's pole magnitudes ``x/ 100``, plus
    ``per_mode`` points at ``Im p + |Re p| [-5, 5]`` around every lightly damped pole
    (``|Re p| < |p| / 2``) of the loop and of its closed loop ``A - B (I + D)^-1 C``: near
    such a pole ``sigma_min(I + L)`` dips over a band of width ``~|Re p|``, which a log grid
    steps over (a 0.015-damped short period at 6.8 rad/s, sim/NOTES.md "The injected stress
    family").
    Numerically zero poles (integrators, ``|p| < 1e-8 max|p|``) do not widen the range:
    they would start the grid at ~1e-17 rad/s and thin it to ~27 points per decade.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[0.0, 1.0], [-49.0, -0.14]])  # zeta = 0.01 at 7 rad/s
    >>> w = default_omega(LoopGain(A, np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]),
    ...                            np.zeros((1, 1))))
    >>> int(np.sum(np.abs(w - 7.0) < 0.1)) >= 20
    True
    """
    m = loop.B.shape[1]
    ol = loop.poles()
    try:
        cl = np.linalg.eigvals(loop.A - loop.B @ np.linalg.solve(np.eye(m) + loop.D, loop.C)) \
            if loop.A.size else np.zeros(0, complex)
    except np.linalg.LinAlgError:
        cl = np.zeros(0, complex)
    p = np.concatenate([ol, cl])
    mag = np.abs(p)
    sig = mag[mag > 1e-8 * max(1.0, float(mag.max()))] if mag.size else mag
    lo = min(1e-4, sig.min() / 100) if sig.size else 1e-4
    hi = max(1e4, sig.max() * 100) if sig.size else 1e4
    parts = [np.logspace(np.log10(lo), np.log10(hi), n)]
    light = p[(p.imag > 0) & (np.abs(p.real) < 0.5 * mag)]
    for lam in np.unique(np.round(light, 12)):
        width = max(abs(lam.real), 1e-9 * abs(lam))
        parts.append(lam.imag + width * np.linspace(-5.0, 5.0, per_mode))
    w = np.unique(np.concatenate(parts))
    return w[(w >= lo) & (w <= hi)]


def _smin_S(loop: LoopGain, w: float) -> float:
    Lw = loop.freqresp(np.array([w]))[0]
    return float(np.linalg.svd(np.eye(Lw.shape[0]) + Lw, compute_uv=False)[-1])


def _smin_T(loop: LoopGain, w: float) -> float:
    Lw = loop.freqresp(np.array([w]))[0]
    m = Lw.shape[0]
    try:
        X = np.eye(m) + np.linalg.inv(Lw)
    except np.linalg.LinAlgError:
        return float("inf")
    return float(np.linalg.svd(X, compute_uv=False)[-1])


def _smin_stack(X: np.ndarray) -> np.ndarray:
    return np.linalg.svd(X, compute_uv=False)[:, -1]


def _grid_response(loop: LoopGain, omega: np.ndarray) -> np.ndarray:
    """``L(j omega)`` on a search grid: in modal coordinates when ``A`` is well
    diagonalisable (:attr:`LoopGain.modal`), else the Schur solve without refinement (its
    values only place the minima and crossings; every reported number is a refined point
    value), unless a subclass has its own :meth:`LoopGain.freqresp`."""
    if type(loop).freqresp is LoopGain.freqresp:
        if loop.modal is not None:
            return loop.modal.transfer(1j * np.asarray(omega, dtype=float)) + loop.D[None]
        return loop._response(omega, refine=False)
    return loop.freqresp(omega)


def _grid_S(Lw: np.ndarray) -> np.ndarray:
    return _smin_stack(np.eye(Lw.shape[1])[None] + Lw)


def _grid_T(Lw: np.ndarray, omega: np.ndarray) -> np.ndarray:
    m = Lw.shape[1]
    # sigma_min(I + L^-1) = sigma_min(L^-1 (L + I)); singular L -> treat as +inf
    out = np.full(len(omega), np.inf)
    ok = np.abs(np.linalg.det(Lw)) > 1e-300
    if np.any(ok):
        out[ok] = _smin_stack(np.eye(m)[None] + np.linalg.inv(Lw[ok]))
    return out


def _min_over_omega(f, omega: np.ndarray, grid=None) -> tuple[float, float]:
    from scipy.optimize import minimize_scalar  # 0.3 s to import: only where it is used

    vals = np.array([f(w) for w in omega]) if grid is None else grid
    i = int(np.nanargmin(vals))
    lo, hi = np.log(omega[max(i - 1, 0)]), np.log(omega[min(i + 1, len(omega) - 1)])
    best_w, best = float(omega[i]), (float(f(float(omega[i]))) if grid is not None
                                     else float(vals[i]))
    if hi > lo:
        res = minimize_scalar(lambda lw: f(float(np.exp(lw))), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-8})
        if res.fun < best:
            best_w, best = float(np.exp(res.x)), float(res.fun)
    return best, best_w


@dataclass(frozen=True)
class ClassicalMargins:
    """Classical margins: ``gm_db = (lower, upper)`` (dB; lower <= 0 <= upper; +-inf if
    no phase crossover on that side), ``pm_deg`` (smallest over gain crossovers; inf if
    none), the crossover frequencies, and ``method`` ("siso" / "loop-at-a-time")."""

    gm_db: tuple[float, float]
    pm_deg: float
    w_gc: float
    w_pc: float
    method: str = "siso"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (inf -> None)."""
        return to_jsonable({"gm_db": list(self.gm_db), "pm_deg": self.pm_deg, "w_gc": self.w_gc,
                            "w_pc": self.w_pc, "method": self.method})

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ClassicalMargins:
        """Inverse of :meth:`to_dict`."""
        lo, hi = d["gm_db"]
        return cls((from_jsonable_float(lo, -np.inf), from_jsonable_float(hi, np.inf)),
                   from_jsonable_float(d["pm_deg"]), from_jsonable_float(d.get("w_gc"), np.nan),
                   from_jsonable_float(d.get("w_pc"), np.nan), d.get("method", "siso"))


def _siso_margins(loop: LoopGain, omega: np.ndarray,
                  grid: np.ndarray | None = None) -> ClassicalMargins:
    """Crossovers of a SISO loop from its frequency response on ``omega`` (``grid``, when
    given: that response, shape ``(len(omega),)``), refined in log-frequency on refined
    point values, all crossings of a kind together (:func:`~.crossings.batched_roots`;
    where the point values do not bracket a grid sign change, the interval is widened by
    one grid point on either side, and a crossing without a bracket is dropped). Phase
    crossovers: ``Im L = 0`` with ``Re L < 0`` (also at ``omega = 0`` when ``L(0)`` is
    finite, real and negative)."""
    def L_at(w: np.ndarray) -> np.ndarray:
        return loop.freqresp(np.asarray(w, dtype=float))[:, 0, 0]

    def log_mag(x: np.ndarray) -> np.ndarray:
        return np.log(np.abs(L_at(np.exp(x))) + 1e-300)

    def imag(x: np.ndarray) -> np.ndarray:
        return L_at(np.exp(x)).imag

    omega = np.asarray(omega, dtype=float)
    Lw = _grid_response(loop, omega)[:, 0, 0] if grid is None else grid
    lw = np.log(omega)
    mag = np.log(np.abs(Lw) + 1e-300)
    idx = np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]
    gcs = [float(np.exp(x)) for x in batched_roots(log_mag, lw, idx) if x is not None]
    im = Lw.imag
    idx = np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]
    w_pcs = np.array([float(np.exp(x)) for x in batched_roots(imag, lw, idx) if x is not None])
    pcs: list[tuple[float, float]] = [
        (float(w), -1.0 / val.real) for w, val in zip(w_pcs, L_at(w_pcs), strict=True)
        if val.real < 0]
    poles = loop.poles()
    scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    if not (poles.size and np.min(np.abs(poles)) < 1e-9 * scale):
        L0 = complex((loop.C @ np.linalg.solve(-loop.A, loop.B) + loop.D)[0, 0]) \
            if loop.A.size else complex(loop.D[0, 0])
        if L0.real < 0 and abs(L0.imag) <= 1e-12 * abs(L0):
            pcs.append((0.0, -1.0 / L0.real))
    up = [(g, w) for w, g in pcs if g > 1]
    dn = [(g, w) for w, g in pcs if 0 < g < 1]
    gm_hi = 20 * np.log10(min(up)[0]) if up else np.inf
    gm_lo = 20 * np.log10(max(dn)[0]) if dn else -np.inf
    w_pc = (min(up)[1] if up else (max(dn)[1] if dn else float("nan")))
    if gcs:
        pms = [abs(180.0 + np.degrees(np.angle(v))) for v in L_at(np.array(gcs))]
        pms = [min(p, 360.0 - p) for p in pms]
        k = int(np.argmin(pms))
        pm_deg, w_gc = float(pms[k]), float(gcs[k])
    else:
        pm_deg, w_gc = float("inf"), float("nan")
    return ClassicalMargins((float(gm_lo), float(gm_hi)), pm_deg, w_gc, float(w_pc), "siso")


def classical_margins(loop: LoopGain, omega: np.ndarray | None = None) -> ClassicalMargins:
    """Classical gain/phase margins (SISO) or loop-at-a-time worst case (MIMO)."""
    if omega is None:
        omega = default_omega(loop)
    return _classical(loop, omega, None)


def _channel_grid(Lw: np.ndarray, i: int) -> np.ndarray:
    """Loop-at-a-time response of input ``i`` with the others closed, from the full loop's
    ``L(j omega)`` (``L_ii - L_io (I + L_oo)^-1 L_oi``, the state-space loop of
    :func:`classical_margins` for ``D = 0``): the search grid without one more Schur form."""
    m = Lw.shape[1]
    o = [j for j in range(m) if j != i]
    Loo = np.eye(m - 1)[None] + Lw[:, o][:, :, o]
    X = np.linalg.solve(Loo, Lw[:, o][:, :, [i]])
    return Lw[:, i, i] - (Lw[:, [i]][:, :, o] @ X)[:, 0, 0]


@dataclass(frozen=True, eq=False)
class _ChannelLoop(LoopGain):
    """The loop-at-a-time loop of input ``channel`` of a ``D = 0`` loop ``parent`` (the
    other inputs closed: ``A - B_o C_o``), its point values from the parent's refined
    response by the formula of :func:`_channel_grid` - the parent's one Schur form serves
    every channel (no ``2n`` Schur form per channel)."""

    parent: LoopGain | None = None
    channel: int = 0

    def freqresp(self, omega: np.ndarray) -> np.ndarray:
        """``L_i(j omega)`` stacked, shape ``(len(omega), 1, 1)``."""
        assert self.parent is not None
        with np.errstate(all="ignore"):
            return _channel_grid(self.parent.freqresp(omega), self.channel)[:, None, None]


def _classical(loop: LoopGain, omega: np.ndarray, Lw: np.ndarray | None) -> ClassicalMargins:
    """:func:`classical_margins` on ``omega``; ``Lw``: the loop's grid response if known."""
    m = loop.B.shape[1]
    if m == 1:
        return _siso_margins(loop, omega, None if Lw is None else Lw[:, 0, 0])
    shared = not np.any(loop.D) and type(loop).freqresp is LoopGain.freqresp
    if shared and Lw is None:
        Lw = _grid_response(loop, omega)
    worst: ClassicalMargins | None = None
    for i in range(m):
        others = [j for j in range(m) if j != i]
        Ai = loop.A - loop.B[:, others] @ loop.C[others, :]
        li = (_ChannelLoop(Ai, loop.B[:, [i]], loop.C[[i], :], np.zeros((1, 1)), loop, i)
              if shared else LoopGain(Ai, loop.B[:, [i]], loop.C[[i], :], np.zeros((1, 1))))
        grid = None
        if shared:
            with np.errstate(all="ignore"):
                grid = _channel_grid(Lw, i)
            if not np.all(np.isfinite(grid)):
                grid = None
        cm = _siso_margins(li, omega, grid)
        if worst is None:
            worst = cm
        else:
            worst = ClassicalMargins(
                (max(worst.gm_db[0], cm.gm_db[0]), min(worst.gm_db[1], cm.gm_db[1])),
                min(worst.pm_deg, cm.pm_deg), worst.w_gc if worst.pm_deg <= cm.pm_deg else cm.w_gc,
                worst.w_pc, "loop-at-a-time")
    assert worst is not None
    return ClassicalMargins(worst.gm_db, worst.pm_deg, worst.w_gc, worst.w_pc, "loop-at-a-time")


@dataclass(frozen=True)
class LoopMargins:
    """Return-difference margins (and the classical ones) of an input loop gain."""

    r_S: float
    r_T: float
    w_S: float
    w_T: float
    gm_db: tuple[float, float]
    pm_deg: float
    pm_S_deg: float
    pm_T_deg: float
    classical: ClassicalMargins | None = None

    def to_summary(self) -> dict[str, Any]:
        """``{"margins": {...}, "classical_margins": {...}}`` (JSON-ready)."""
        out = {
            "margins": to_jsonable({
                "gm_db": list(self.gm_db), "pm_deg": self.pm_deg, "r_S": self.r_S,
                "r_T": self.r_T, "w_S": self.w_S, "w_T": self.w_T, "pm_S_deg": self.pm_S_deg,
                "pm_T_deg": self.pm_T_deg, "kind": "return-difference (Lavretsky-Wise)",
            }),
            "classical_margins": None if self.classical is None else self.classical.to_dict(),
        }
        return out

    @classmethod
    def from_summary(cls, d: dict[str, Any]) -> LoopMargins:
        """Inverse of :meth:`to_summary` (reads ``d["margins"]``, ``d["classical_margins"]``)."""
        mg = d["margins"]
        lo, hi = mg["gm_db"]
        cm = d.get("classical_margins")
        return cls(
            r_S=from_jsonable_float(mg["r_S"]), r_T=from_jsonable_float(mg["r_T"]),
            w_S=from_jsonable_float(mg["w_S"], np.nan), w_T=from_jsonable_float(mg["w_T"], np.nan),
            gm_db=(from_jsonable_float(lo, -np.inf), from_jsonable_float(hi, np.inf)),
            pm_deg=from_jsonable_float(mg["pm_deg"]), pm_S_deg=from_jsonable_float(mg["pm_S_deg"]),
            pm_T_deg=from_jsonable_float(mg["pm_T_deg"]),
            classical=None if cm is None else ClassicalMargins.from_dict(cm),
        )


def _pm(r: float) -> float:
    return 180.0 if r >= 2 else float(np.degrees(2 * np.arcsin(r / 2)))


def return_difference_margins(loop: LoopGain, omega: np.ndarray | None = None) -> LoopMargins:
    """Return-difference margins (module docstring); classical left empty."""
    if omega is None:
        omega = default_omega(loop)
    return _return_difference(loop, omega, _grid_response(loop, omega))


def _return_difference(loop: LoopGain, omega: np.ndarray, Lw: np.ndarray) -> LoopMargins:
    """:func:`return_difference_margins` on ``omega`` with the grid response ``Lw``."""
    rS, wS = _min_over_omega(lambda w: _smin_S(loop, w), omega, _grid_S(Lw))
    rT, wT = _min_over_omega(lambda w: _smin_T(loop, w), omega, _grid_T(Lw, omega))
    lo = 20 * np.log10(1 - rT) if rT < 1 else -np.inf
    hi = -20 * np.log10(1 - rS) if rS < 1 else np.inf
    return LoopMargins(rS, rT, wS, wT, (float(lo), float(hi)), _pm(min(rS, rT)), _pm(rS), _pm(rT))


def input_loop_margins(loop: LoopGain, omega: np.ndarray | None = None) -> LoopMargins:
    """Return-difference and classical margins of ``loop``."""
    if omega is None:
        omega = default_omega(loop)
    Lw = _grid_response(loop, omega)
    rd = _return_difference(loop, omega, Lw)
    return LoopMargins(rd.r_S, rd.r_T, rd.w_S, rd.w_T, rd.gm_db, rd.pm_deg, rd.pm_S_deg,
                       rd.pm_T_deg, _classical(loop, omega, Lw))
