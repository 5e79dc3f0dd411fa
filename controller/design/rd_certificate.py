"""The exact SPR certificate test and the certificate ``P`` of the relative-degree-``r`` design.

Every ``P`` with :math:`P\\bar B^1 = \\bar C^T` is :math:`P = \\bar C^T(\\bar C\\bar B^1)^{-1}
\\bar C + N^T W N`, ``W > 0`` (Lemma 3.5). In the coordinates :math:`[M, \\bar B^1]` the
Lyapunov matrix of :math:`A - LC` ((5.15)/(6.55)) is

.. math::

    \\begin{bmatrix} Z^T W + W Z & H_0 + W H_1 \\\\ (\\cdot)^T & -\\Gamma(\\varepsilon)
    \\end{bmatrix},\\; Z = N A M,\\; H_0 = M^T A^T \\bar C^T,\\; H_1 = N A \\bar B^1,\\;
    \\Gamma = 2 Y_{\\bar A} - Y_A + 2\\varepsilon (\\bar C \\bar B^1)^2

(:math:`Y_X = \\bar C X \\bar B^1 + (\\cdot)^T`; :class:`KypPieces`, :func:`kyp_pieces`), so
a certificate exists iff the Riccati inequality :math:`W A_r + A_r^T W + W B_r B_r^T W +
C_r^T C_r < 0` has a solution ``W > 0`` with :math:`A_r = Z + H_1\\Gamma^{-1}H_0^T`,
:math:`B_r = H_1 \\Gamma^{-1/2}`, :math:`C_r = \\Gamma^{-1/2} H_0^T`, i.e. (bounded-real
lemma) iff ``Gamma > 0``, ``A_r`` is Hurwitz and :math:`\\|C_r(sI-A_r)^{-1}B_r\\|_\\infty < 1`
(:func:`certificate_exists`). Feasibility is monotone in ``eps``: the smallest
certifiable ``eps`` is found to relative ``1e-6`` by a bracketing search on this exact
test (points chosen by interpolating the H-infinity norms of the tests;
:func:`min_certifiable_eps`). ``P`` is built from the stabilising solution of the Riccati
*equation* (plus ``delta I``) (:func:`certificate_P`); with ``Q_I`` given, the thesis'
closed form (4.34) with :math:`P_I` from (4.24) is used instead.

Examples
--------
>>> A = -np.eye(2); B = np.eye(2); C = np.eye(2)
>>> pc = kyp_pieces(A, B, C)
>>> certificate_exists(pc, 3.0)[0], certificate_exists(pc, 0.5)[0]   # Gamma = -2 + 2 eps
(True, False)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from vfa.controller.design.rd_spr_pair import mixing_weighted
from vfa.controller.design.riccati import care
from vfa.controller.design.spr_blocks import kyp_P, lyapunov_PI, null_pair
from vfa.controller.errors import DesignError
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = ["KypPieces", "kyp_pieces", "certificate_exists", "min_certifiable_eps",
           "certificate_P"]


@dataclass(frozen=True, eq=False)
class KypPieces:
    """eps-independent pieces of the Lyapunov matrix in ``[M, Bbar1]`` coordinates."""

    Bbar1: np.ndarray
    S: np.ndarray
    Cbar: np.ndarray
    M: np.ndarray
    N: np.ndarray
    Z: np.ndarray
    H0: np.ndarray
    H1: np.ndarray
    Y0: np.ndarray      # 2 Y_Abar - Y_A
    G2: np.ndarray      # (Cbar Bbar1)^2

    def gamma(self, eps: float) -> np.ndarray:
        """:math:`\\Gamma(\\varepsilon) = Y_0 + 2 \\varepsilon (\\bar C\\bar B^1)^2`."""
        G = self.Y0 + 2.0 * eps * self.G2
        return 0.5 * (G + G.T)

    def eps_gamma_min(self) -> float:
        """Smallest ``eps`` with ``Gamma(eps) > 0``."""
        ev = sla.eigvalsh(-self.Y0, 2.0 * self.G2)
        return float(max(ev))


def kyp_pieces(A: Any, Bbar1: Any, C: Any, shift: float = 0.0, d: Any = None,
               variant: str = "transpose", S: Any = None) -> KypPieces:
    """Compute :class:`KypPieces` (module docstring) for ``S`` = :func:`mixing_weighted`
    (``d``, ``variant``) or the given ``S``."""
    A = np.asarray(A, dtype=float)
    Bbar1 = np.asarray(Bbar1, dtype=float)
    S = mixing_weighted(Bbar1, C, d, variant) if S is None else np.asarray(S, dtype=float)
    Cbar = S @ np.asarray(C, dtype=float)
    M, N = null_pair(Bbar1, Cbar)
    CB = Cbar @ Bbar1
    YA = Cbar @ A @ Bbar1
    YA = YA + YA.T
    Yb = YA + 2.0 * shift * (CB + CB.T) / 2.0
    return KypPieces(Bbar1=Bbar1, S=S, Cbar=Cbar, M=M, N=N, Z=N @ A @ M, H0=M.T @ A.T @ Cbar.T,
                     H1=N @ A @ Bbar1, Y0=2.0 * Yb - YA, G2=CB @ CB)


def _hinf(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> float:
    from slycot import ab13dd

    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if n == 0:
        return 0.0
    g, _ = ab13dd("C", "I", "N", "Z", n, m, p, A, np.eye(n), B, C, np.zeros((p, m)))
    return float(g)


def _riccati_data(pc: KypPieces, eps: float):
    Gam = pc.gamma(eps)
    w, V = np.linalg.eigh(Gam)
    if w.min() <= 0:
        return None
    Gi = (V / w) @ V.T
    Gih = (V / np.sqrt(w)) @ V.T
    Ar = pc.Z + pc.H1 @ Gi @ pc.H0.T
    return Ar, pc.H1 @ Gih, Gih @ pc.H0.T


def certificate_exists(pc: KypPieces, eps: float) -> tuple[bool, float]:
    """Whether some ``P`` certifies ``eps`` (bounded-real test); returns ``(ok, gamma)``
    with ``gamma`` the H-infinity norm (``inf`` if ``Gamma`` is not positive definite or
    ``A_r`` not Hurwitz)."""
    data = _riccati_data(pc, eps)
    if data is None:
        return False, math.inf
    Ar, Br_, Cr = data
    if Ar.size and np.max(np.linalg.eigvals(Ar).real) >= 0:
        return False, math.inf
    g = _hinf(Ar, Br_, Cr) if Ar.size else 0.0
    return g < 1.0, g


def _fixed_P_min_eps(pc: KypPieces, W: np.ndarray) -> float:
    """Smallest eps certified by the fixed ``P = Cbar^T (CB)^-1 Cbar + N^T W N``."""
    QW = -(pc.Z.T @ W + W @ pc.Z)
    if QW.size and np.min(np.linalg.eigvalsh(0.5 * (QW + QW.T))) <= 0:
        return math.inf
    H = pc.H0 + W @ pc.H1
    X = H.T @ np.linalg.solve(QW, H) if QW.size else np.zeros_like(pc.G2)
    ev = sla.eigvalsh(0.5 * (X + X.T) - pc.Y0, 2.0 * pc.G2)
    return float(max(ev))


def min_certifiable_eps(pc: KypPieces, W: np.ndarray | None = None, rtol: float = 1e-6,
                        eps_max: float = 1e12) -> float:
    """The smallest ``eps`` for which a certificate exists (bracketing search on
    :func:`certificate_exists`, :func:`_threshold_search`: the returned eps certified, one
    ``rtol`` below it refused), or - with ``W`` given - for which the fixed
    ``P = Cbar^T (CB)^-1 Cbar + N^T W N`` certifies (closed form).

    Raises :class:`DesignError` if none up to ``eps_max``.
    """
    if W is not None:
        e = _fixed_P_min_eps(pc, W)
        if not e < eps_max:
            raise DesignError("no eps certifies the closed-form P (4.34) with this Q_I")
        return e
    lo = pc.eps_gamma_min()
    hi = max(abs(lo), 1.0) * 2.0 if lo > 0 else 1.0
    g_lo = math.inf
    ok, g_hi = certificate_exists(pc, hi)
    while not ok:
        lo, hi, g_lo = hi, hi * 4.0, g_hi
        if hi > eps_max:
            raise DesignError(f"no eps <= {eps_max:g} admits an SPR certificate")
        ok, g_hi = certificate_exists(pc, hi)
    return _threshold_search(pc, lo, hi, g_lo, g_hi, rtol)


def _log_norm(g: float) -> float:
    return math.log(g) if 0 < g < math.inf else (math.inf if g > 0 else -math.inf)


def _threshold_search(pc: KypPieces, lo: float, hi: float, g_lo: float, g_hi: float,
                      rtol: float) -> float:
    """Shrink ``[lo, hi]`` (``hi`` certified by :func:`certificate_exists` with norm
    ``g_hi < 1``, ``lo`` not, norm ``g_lo``, ``inf`` if unknown) to ``hi - lo <= rtol hi``
    and return ``hi``.

    Every decision is the exact test, as in a bisection; only the points differ: the
    inverse quadratic interpolation of ``log gamma(eps) = 0`` over ``log eps`` (arithmetic
    for ``lo <= 0``) through the three latest points with finite norms (the secant through
    two when it leaves the bracket), regula falsi on the bracket's ends when that
    leaves the bracket, the midpoint while an end's norm is infinite; each point kept
    ``rtol hi / 3`` inside the bracket, and once a step moves the estimate by less than
    ``30 rtol`` the pair ``estimate +- rtol hi / 3`` closes it (5-8 norms where the
    bisection takes ~20)."""
    geo = lo > 0

    def x_of(e: float) -> float:
        return math.log(e) if geo else e

    def e_of(x: float) -> float:
        return math.exp(x) if geo else x

    def secant(a: tuple[float, float], b: tuple[float, float]) -> float:
        (xa, fa), (xb, fb) = a, b
        return xb - fb * (xb - xa) / (fb - fa) if fb != fa else math.nan

    def inverse_quadratic(a, b, c) -> float:
        (xa, fa), (xb, fb), (xc, fc) = a, b, c
        if len({fa, fb, fc}) < 3:
            return math.nan
        return (xa * fb * fc / ((fa - fb) * (fa - fc)) + xb * fa * fc / ((fb - fa) * (fb - fc))
                + xc * fa * fb / ((fc - fa) * (fc - fb)))

    f_lo, f_hi = _log_norm(g_lo), _log_norm(g_hi)
    pts = [(x_of(e), f) for e, f in ((lo, f_lo), (hi, f_hi)) if math.isfinite(f)]
    last = math.nan
    for _ in range(200):
        if hi - lo <= rtol * hi:
            break
        x_lo, x_hi = x_of(lo), x_of(hi)
        d = rtol * hi / 3.0
        x = inverse_quadratic(*pts[-3:]) if len(pts) >= 3 else math.nan
        if not x_of(lo + d) < x < x_of(hi - d):
            x = secant(pts[-2], pts[-1]) if len(pts) >= 2 else math.nan
        if not x_of(lo + d) < x < x_of(hi - d):
            x = (secant((x_lo, f_lo), (x_hi, f_hi))
                 if math.isfinite(f_lo) and math.isfinite(f_hi) else 0.5 * (x_lo + x_hi))
        e = min(max(e_of(x), lo + d), hi - d)
        close = abs(e - last) < 30.0 * rtol * hi
        last = e
        for t in ((e + d, e - d) if close else (e,)):
            if not lo < t < hi:
                continue
            ok, g = certificate_exists(pc, t)
            f = _log_norm(g)
            if math.isfinite(f):
                pts.append((x_of(t), f))
            if ok:
                hi, f_hi = t, f
            else:
                lo, f_lo = t, f
                break                   # every point below a refused one is refused
    return hi


def _riccati_ok(Ar: np.ndarray, Bg: np.ndarray, Qd: np.ndarray, W: np.ndarray) -> bool:
    """``W`` finite, positive definite, and solving ``W Ar + Ar^T W + W Bg Bg^T W + Qd = 0``
    to ``1e-6`` relative."""
    if not np.all(np.isfinite(W)) or np.min(np.linalg.eigvalsh(W)) <= 0:
        return False
    res = Ar.T @ W + W @ Ar + W @ Bg @ Bg.T @ W + Qd
    return bool(np.linalg.norm(res) <= 1e-6 * max(1.0, np.linalg.norm(Qd)))


def _riccati_newton(Ar: np.ndarray, Bg: np.ndarray, Qd: np.ndarray,
                    maxit: int = 60) -> np.ndarray | None:
    """Stabilising solution of ``W Ar + Ar^T W + W G W + Qd = 0`` (``G = Bg Bg^T``) by
    Newton's method from ``W = 0`` (``Ar`` Hurwitz): each step one Lyapunov equation
    ``(Ar + G W_k)^T W + W (Ar + G W_k) = W_k G W_k - Qd``. Needs no Hamiltonian
    eigenvectors, so clusters of (nearly defective) eigenvalues and uncontrollable modes of
    ``(Ar, Bg)`` - e.g. the filter roots of ``(s + 1)^(r-1)`` - do not spoil it. ``None`` if
    an iterate loses stability or it does not converge."""
    G = Bg @ Bg.T
    W = np.zeros_like(Ar)
    for _ in range(maxit):
        Ak = Ar + G @ W
        if np.max(np.linalg.eigvals(Ak).real) >= 0:
            return None
        Wn = sla.solve_continuous_lyapunov(Ak.T, W @ G @ W - Qd)
        Wn = 0.5 * (Wn + Wn.T)
        if not np.all(np.isfinite(Wn)):
            return None
        step = np.linalg.norm(Wn - W) / max(1.0, np.linalg.norm(Wn))
        W = Wn
        if step < 1e-13:
            return W
    return None


class _NoStabilisingSolution(Exception):
    """``care`` found no stabilising solution (eigenvalues of the Hamiltonian on the
    imaginary axis, ``LinAlgError``)."""


def _care_W_or_raise(Ar: np.ndarray, Bg: np.ndarray, Qd: np.ndarray) -> np.ndarray | None:
    """:func:`_care_W`, but raising :class:`_NoStabilisingSolution` where ``care`` raises
    ``LinAlgError``."""
    try:
        W = care(Ar, Bg, Qd, -np.eye(Bg.shape[1]))
    except np.linalg.LinAlgError as exc:
        raise _NoStabilisingSolution(str(exc)) from None
    except ValueError:
        return None
    W = 0.5 * (W + W.T)
    return W if _riccati_ok(Ar, Bg, Qd, W) else None


def _care_W(Ar: np.ndarray, Bg: np.ndarray, Qd: np.ndarray) -> np.ndarray | None:
    """The stabilising solution of the bounded-real Riccati equation by ``care`` (the
    Hamiltonian Schur method), checked by :func:`_riccati_ok`; ``None`` if it fails."""
    try:
        return _care_W_or_raise(Ar, Bg, Qd)
    except _NoStabilisingSolution:
        return None


def _first_solvable(solve_at: Callable[[int], np.ndarray | None], k: int) -> int:
    """Index from which the scan over ``delta_0 > delta_1 > ... > delta_(k-1)`` must look:
    every index below it has no stabilising solution. Found by bisection: a stabilising
    solution at ``delta_j`` exists iff the bounded-real norm of ``(A_r, B_g,
    [C_r; delta_j^(1/2) I])`` is below 1, which grows with ``delta``, so
    :class:`_NoStabilisingSolution` at ``j`` holds for every index below ``j`` too; any
    other outcome (a solution, or ``None``) bounds the search from above. Index 0 is tried
    first (where the scan starts when the largest ``delta`` is solvable). ``solve_at`` is
    memoised by the caller, so the scan reuses what the bisection solved.

    Examples
    --------
    >>> def solve_at(i):
    ...     if i < 5:
    ...         raise _NoStabilisingSolution("imaginary-axis eigenvalues")
    ...     return None
    >>> _first_solvable(solve_at, 16)
    5
    """
    lo, hi = 0, k
    while lo < hi:
        mid = lo if lo == 0 else (lo + hi) // 2
        try:
            solve_at(mid)
        except _NoStabilisingSolution:
            lo = mid + 1
        else:
            hi = mid
    return lo


def _newton_W(Ar: np.ndarray, Bg: np.ndarray, Qd: np.ndarray) -> np.ndarray | None:
    """The same by :func:`_riccati_newton`, checked by :func:`_riccati_ok`."""
    W = _riccati_newton(Ar, Bg, Qd)
    return W if W is not None and _riccati_ok(Ar, Bg, Qd, W) else None


def certificate_P(pc: KypPieces, eps: float, QI: Any = None, A: Any = None,
                  score: Callable[[np.ndarray], float | None] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, str]:
    """A certificate candidate ``P`` (and its ``W``) at ``eps``.

    ``QI`` given: the thesis closed form (4.34), ``W = P_I`` of (4.24) with
    :math:`\\bar A = A`. Otherwise ``W`` is the stabilising solution of
    :math:`W A_r + A_r^T W + \\gamma_0^{-2} W B_r B_r^T W + C_r^T C_r + \\delta I = 0`
    (Hamiltonian Schur, :func:`_care_W`; if no such candidate certifies, Newton's method,
    :func:`_newton_W`; then the Riccati inequality holds with margin
    :math:`(\\gamma_0^{-2} - 1) W B_r B_r^T W + \\delta I`) for
    :math:`\\gamma_0 \\in \\{\\sqrt{\\|G_r\\|_\\infty}, 1\\}` and ``delta`` from ``1e3`` to
    ``1e-12`` times ``||C_r^T C_r||``; among the candidates with ``W > 0`` the one with the
    largest ``score(P)`` (``None`` = rejected; default: all accepted, first wins) is
    returned (the scan over ``delta`` stops once the score decreases). The Schur scan
    starts where :func:`_first_solvable` puts it: the ``delta`` too large to have a
    stabilising solution are skipped by bisection, not solved one by one (the same
    candidates, in the same order, as the full scan).
    Returns ``(P, W, method)``; if every candidate is rejected, the last one.
    """
    if QI is not None:
        W = lyapunov_PI(np.asarray(A, dtype=float), pc.M, pc.N, QI)
        return kyp_P(pc.Bbar1, pc.Cbar, pc.N, W), W, "closed-form (4.34), Q_I given"
    data = _riccati_data(pc, eps)
    if data is None:
        raise DesignError(f"eps = {eps:g}: Gamma not positive definite, no certificate")
    Ar, Br_, Cr = data
    k = Ar.shape[0]
    method = "bounded-real Riccati (all P with P Bbar1 = Cbar^T)"
    if k == 0:
        W = np.zeros((0, 0))
        return kyp_P(pc.Bbar1, pc.Cbar, pc.N, W), W, method
    g = _hinf(Ar, Br_, Cr) if np.max(np.linalg.eigvals(Ar).real) < 0 else math.inf
    gammas = [math.sqrt(g), 1.0] if 0 < g < 1 else [1.0]
    base = max(np.linalg.norm(Cr.T @ Cr, 2), 1e-12)
    last = None
    exps = range(-3, 13)                   # delta = base 10^-e
    for solve in (_care_W_or_raise, _newton_W):  # Newton only when no Schur candidate certifies
        best, best_score = None, -math.inf
        for gam in gammas:
            Bg = Br_ / gam
            solved: dict[int, Any] = {}

            def solve_at(i: int, Bg=Bg, solve=solve, solved=solved) -> np.ndarray | None:
                if i not in solved:
                    Qd = Cr.T @ Cr + base * 10.0 ** (-exps[i]) * np.eye(k)
                    try:
                        solved[i] = solve(Ar, Bg, Qd)
                    except _NoStabilisingSolution as exc:
                        solved[i] = exc
                if isinstance(solved[i], _NoStabilisingSolution):
                    raise solved[i]
                return solved[i]

            start = _first_solvable(solve_at, len(exps)) if solve is _care_W_or_raise else 0
            for i in range(start, len(exps)):
                try:
                    Wc = solve_at(i)
                except _NoStabilisingSolution:
                    continue
                if Wc is None:
                    continue
                P = kyp_P(pc.Bbar1, pc.Cbar, pc.N, Wc)
                last = (P, Wc, method)
                sc = 0.0 if score is None else score(P)
                if sc is None:
                    continue
                if score is None:
                    return last
                if sc > best_score:
                    best, best_score = last, sc
                elif best is not None:
                    break                 # scores are unimodal in delta: past the best
            if best is not None:
                break                     # gamma_0 < 1 gave a certificate
        if best is not None:
            return best
    if last is None:
        raise DesignError(f"eps = {eps:g}: bounded-real Riccati equation has no solution")
    return last
