"""Input-loop gains of the designs, broken at the plant input (negative feedback, ``u = -w``).

- LQR: :math:`L_u^*(s) = K (sI - A)^{-1} B` (C.47) - :func:`lqr_loop`;
- observer-based: :math:`L_u(s) = K (sI - A + BK + LC)^{-1} L C (sI - A)^{-1} B` (C.48) -
  :func:`observer_loop`;

both as a :class:`LoopGain` ``C (sI - A)^-1 B + D`` whose frequency response is the Schur
solve of :class:`~vfa.controller.analysis.schur_response.SchurCascade`
(:func:`freqresp_dense`: the dense reference), and the frequency grid of the margin
searches (:func:`default_omega`).

Examples
--------
>>> lg = lqr_loop(np.array([[0.0]]), np.array([[1.0]]), np.array([[2.0]]))  # L = 2/s
>>> complex(lg.freqresp(np.array([2.0]))[0, 0, 0])
-1j
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vfa.controller.analysis.schur_response import ModalResponse, SchurCascade
from vfa.model.lazy import lazy_property

__all__ = ["LoopGain", "lqr_loop", "observer_loop", "default_omega", "freqresp_dense"]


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
    family"). Numerically zero poles (integrators, ``|p| < 1e-8 max|p|``) do not widen the range:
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
