"""Assumption checks of the design procedure (Assumptions 4.1-4.6; generic helpers for 5.x-7.x).

Generic measurements (return numbers, never raise):

- :func:`transmission_zeros` - Definition 3.4, via SLICOT AB08ND (``slycot.ab08nd``)
- :func:`pbh_margins` / :func:`uncontrollable_modes` / :func:`unobservable_modes` - PBH tests
- :func:`input_relative_degree` - Definition 3.5 (per input)
- :func:`markov_rank` - ``rank(C A^(r-1) B)``

Checks (raise :class:`~vfa.controller.errors.AssumptionError` naming the assumption,
``assumption=`` is settable so D2 reuses them for 5.x/6.x/7.x):

- :func:`check_controllable`, :func:`check_observable` (4.1)
- :func:`check_minimum_phase` (4.2), :func:`check_no_zero_at_origin` (4.3)
- :func:`check_markov_rank` (4.4, e.g. ``rank(CB) = m``), :func:`check_uniform_relative_degree`
- :func:`check_dimensions`, :func:`check_lambda_bound` (4.5), :func:`check_theta_bound` (4.6)
- :func:`check_rd1_assumptions` - Step 4.1 on a :class:`~vfa.controller.plants.plant.Plant`

Examples
--------
>>> import numpy as np
>>> from vfa.controller.design.assumptions import check_markov_rank
>>> B = np.array([[1.0, 2.0], [0.0, 0.0], [0.0, 0.0]]); C = np.eye(3)[:2]
>>> try:
...     check_markov_rank(np.zeros((3, 3)), np.array([[1.0, 2.0], [2.0, 4.0], [0, 0]]), C)
... except ValueError as e:
...     print(e)
Assumption 4.4 violated: rank(CB) = 1 < m = 2
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from vfa.controller.errors import AssumptionError
from vfa.controller.plants.plant import Plant, to_jsonable

__all__ = [
    "RANK_RTOL",
    "transmission_zeros",
    "numerical_rank",
    "pbh_margins",
    "pbh_sigma_min",
    "uncontrollable_modes",
    "unobservable_modes",
    "input_relative_degree",
    "markov_rank",
    "AssumptionCheck",
    "AssumptionReport",
    "check_controllable",
    "check_observable",
    "check_minimum_phase",
    "check_no_zero_at_origin",
    "check_markov_rank",
    "check_uniform_relative_degree",
    "check_dimensions",
    "check_lambda_bound",
    "check_theta_bound",
    "check_rd1_assumptions",
]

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


def _distinct(eigs: np.ndarray, tol: float) -> list[complex]:
    out: list[complex] = []
    for lam in eigs:
        if all(abs(lam - mu) > tol for mu in out):
            out.append(complex(lam))
    return out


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


# --------------------------------------------------------------------------------------
# Checks
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AssumptionCheck:
    """Outcome of one check: ``holds`` and what was measured."""

    assumption: str
    holds: bool
    detail: str
    value: float | None = None

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return to_jsonable(self.__dict__)


@dataclass(frozen=True)
class AssumptionReport:
    """All checks of a step (e.g. Step 4.1); ``ok`` when all hold."""

    checks: tuple[AssumptionCheck, ...]

    @property
    def ok(self) -> bool:
        """True when every check holds."""
        return all(c.holds for c in self.checks)

    def raise_first(self) -> None:
        """Raise :class:`AssumptionError` for the first failed check (if any)."""
        for c in self.checks:
            if not c.holds:
                raise AssumptionError(c.assumption, c.detail, c.value)

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {"ok": self.ok, "checks": [c.to_dict() for c in self.checks]}


def _fmt(z) -> str:
    z = complex(z)
    return f"{z.real:.4g}" if abs(z.imag) < 1e-12 else f"{z.real:.4g}{z.imag:+.4g}j"


def check_controllable(A, B, assumption: str = "4.1", what: str = "(A, B)") -> AssumptionCheck:
    """Controllability by the PBH test; raises :class:`AssumptionError` if violated.

    Examples
    --------
    >>> check_controllable(np.diag([-1.0, -2.0]), np.array([[1.0], [1.0]])).holds
    True
    """
    return _pbh_check(A, B, assumption, what, "controllable")


def check_observable(A, C, assumption: str = "4.1", what: str = "(A, C)") -> AssumptionCheck:
    """Observability by the PBH test; raises :class:`AssumptionError` if violated."""
    return _pbh_check(np.asarray(A).T, np.asarray(C).T, assumption, what, "observable")


def _pbh_check(A, B, assumption: str, what: str, word: str) -> AssumptionCheck:
    """PBH test of ``(A, B)``: ``word`` controllable (or, on ``(A^T, C^T)``, observable)."""
    pbh = pbh_margins(A, B)
    worst = min((s for _, s in pbh), default=1.0)
    bad = [lam for lam, s in pbh if s <= RANK_RTOL]
    if bad:
        raise AssumptionError(
            assumption,
            f"{what} is not {word}: un{word} mode(s) {', '.join(map(_fmt, bad))}",
            worst,
        )
    return AssumptionCheck(assumption, True, f"{what} {word} (PBH margin {worst:.3g})", worst)


def check_minimum_phase(
    A, B, C, D=None, assumption: str = "4.2", what: str = "{A, B, C}", margin: float = 0.0
) -> AssumptionCheck:
    """All transmission zeros have real part < ``-margin`` (stable transmission zeros).

    Examples
    --------
    >>> A = np.diag([-1.0, -2.0]); B = np.array([[1.0], [1.0]])
    >>> try:
    ...     check_minimum_phase(A, B, np.array([[-2.0, 3.0]]))  # zero at +1
    ... except ValueError as e:
    ...     print(str(e)[:56])
    Assumption 4.2 violated: {A, B, C} has unstable transmis
    """
    z = transmission_zeros(A, B, C, D)
    scale = max(1.0, np.linalg.norm(np.asarray(A, dtype=float), 2))
    bad = [zi for zi in z if zi.real >= -margin - STABILITY_TOL * scale]
    mu = float(max(z.real)) if z.size else -np.inf
    if bad:
        raise AssumptionError(
            assumption,
            f"{what} has unstable transmission zero(s) {', '.join(map(_fmt, bad))}",
            mu,
        )
    txt = ", ".join(map(_fmt, z)) if z.size else "none"
    return AssumptionCheck(assumption, True, f"{what} transmission zeros: {txt}", mu)


def check_no_zero_at_origin(A, B, C, D=None, assumption: str = "4.3",
                            what: str = "{Ap, Bp, Cpz, Dpz}") -> AssumptionCheck:
    """No transmission zero at ``s = 0`` (Assumption 4.3)."""
    z = transmission_zeros(A, B, C, D)
    scale = max(1.0, np.linalg.norm(np.asarray(A, dtype=float), 2))
    near = [zi for zi in z if abs(zi) <= 1e-8 * scale]
    if near:
        raise AssumptionError(assumption, f"{what} has a transmission zero at the origin", 0.0)
    dist = float(min(abs(z))) if z.size else np.inf
    return AssumptionCheck(assumption, True, f"{what}: no transmission zero at 0", dist)


def check_markov_rank(A, B, C, r: int = 1, assumption: str = "4.4",
                      what: str | None = None) -> AssumptionCheck:
    """``rank(C A^(r-1) B) = m`` (Assumption 4.4 for ``r = 1``: ``rank(CB) = m``).

    Examples
    --------
    >>> check_markov_rank(np.zeros((2, 2)), np.eye(2), np.eye(2)).holds
    True
    """
    m = np.asarray(B).shape[1]
    rk = markov_rank(A, B, C, r)
    name = what or ("CB" if r == 1 else ("CAB" if r == 2 else f"CA^{r - 1}B"))
    if rk < m:
        raise AssumptionError(assumption, f"rank({name}) = {rk} < m = {m}", rk)
    return AssumptionCheck(assumption, True, f"rank({name}) = {rk} = m", rk)


def check_uniform_relative_degree(A, B, C, r: int, assumption: str = "4.4",
                                  what: str = "{A, B, C}") -> AssumptionCheck:
    """Uniform input relative degree ``r`` (Definition 3.5 b)) incl. the rank condition.

    Examples
    --------
    >>> A = np.array([[0.0, 1.0], [0.0, 0.0]]); C = np.array([[1.0, 0.0]])
    >>> try:
    ...     check_uniform_relative_degree(A, np.array([[0.0], [1.0]]), C, 1)
    ... except ValueError as e:
    ...     print(e)
    Assumption 4.4 violated: {A, B, C} has input relative degree (2,), not uniform 1
    """
    rd = input_relative_degree(A, B, C)
    if any(rj != r for rj in rd):
        raise AssumptionError(assumption, f"{what} has input relative degree {rd}, not uniform {r}",
                              float(max(rd)))
    check_markov_rank(A, B, C, r, assumption)
    return AssumptionCheck(assumption, True, f"{what} has uniform relative degree {r}", r)


def check_dimensions(n: int, m: int, p: int, d: int | None = None, assumption: str = "4.1",
                     require_nonsquare: bool = False) -> AssumptionCheck:
    """Dimension conditions of Section 4.1: ``n > p >= m`` (``p > m`` if
    ``require_nonsquare``), and ``m >= d`` when the tracking dimension ``d`` is given."""
    if p < m:
        raise AssumptionError(assumption, f"p = {p} outputs < m = {m} inputs (need p >= m)")
    if n <= p:
        raise AssumptionError(assumption, f"n = {n} states <= p = {p} outputs (need n > p)")
    if require_nonsquare and p == m:
        raise AssumptionError(assumption, f"p = m = {p}: plant is square, need p > m")
    if d is not None and not (m >= d):
        raise AssumptionError(assumption, f"m = {m} < d = {d} tracked outputs (need m >= d)")
    return AssumptionCheck(assumption, True, f"n = {n}, m = {m}, p = {p}" +
                           ("" if d is None else f", d = {d}"))


def check_lambda_bound(Lambda, Lambda_max: float | None = None,
                       assumption: str = "4.5") -> AssumptionCheck:
    """Lambda* diagonal, full rank and ``||Lambda*|| < Lambda_max`` (Assumption 4.5)."""
    L = np.atleast_2d(np.asarray(Lambda, dtype=float))
    if np.linalg.norm(L - np.diag(np.diag(L))) > 0:
        raise AssumptionError(assumption, "Lambda* is not diagonal")
    if np.any(np.diag(L) == 0):
        raise AssumptionError(assumption, "Lambda* is singular")
    nrm = float(np.linalg.norm(L, 2))
    if Lambda_max is not None and not nrm < Lambda_max:
        raise AssumptionError(assumption, f"||Lambda*|| = {nrm:.4g} >= Lambda_max = {Lambda_max}",
                              nrm)
    return AssumptionCheck(assumption, True, f"||Lambda*|| = {nrm:.4g}", nrm)


def check_theta_bound(Theta, Theta_max: float | None = None,
                      assumption: str = "4.6") -> AssumptionCheck:
    """``||Theta*|| < Theta_max`` (Assumption 4.6; Phi(x) = x assumed, l_phi = 1)."""
    nrm = float(np.linalg.norm(np.atleast_2d(np.asarray(Theta, dtype=float)), 2))
    if Theta_max is not None and not nrm < Theta_max:
        raise AssumptionError(assumption, f"||Theta*|| = {nrm:.4g} >= Theta_max = {Theta_max}",
                              nrm)
    return AssumptionCheck(assumption, True, f"||Theta*|| = {nrm:.4g}", nrm)


def check_rd1_assumptions(plant: Plant, Lambda_max: float | None = None,
                          Theta_max: float | None = None,
                          uncertainty: bool = False) -> AssumptionReport:
    """Step 4.1 on the augmented plant {A, B, C} of (4.5): Assumptions 4.1, 4.2, 4.4 and
    the dimension conditions; 4.5/4.6 on the true Lambda*/Theta* only when
    ``uncertainty`` is set and they are given. Raises on the first violation.

    On the augmented plant, Assumption 4.3 (no zero at the origin of
    {Ap, Bp, Cpz, Dpz}) is equivalent to controllability of the integral state and is
    reported as part of 4.1/4.3.

    Examples
    --------
    >>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
    >>> check_rd1_assumptions(thesis_plant_4_43()).ok
    True
    """
    A, B, C = plant.A, plant.B, plant.C
    checks = [
        check_dimensions(plant.n, plant.m, plant.p, assumption="4.1"),
        check_controllable(A, B, assumption="4.1/4.3"),
        check_observable(A, C, assumption="4.1"),
        check_minimum_phase(A, B, C, assumption="4.2"),
        check_markov_rank(A, B, C, 1, assumption="4.4"),
    ]
    if uncertainty and plant.Lambda is not None:
        checks.append(check_lambda_bound(plant.Lambda, Lambda_max))
    if uncertainty and plant.Theta is not None:
        checks.append(check_theta_bound(plant.Theta, Theta_max))
    return AssumptionReport(tuple(checks))
