"""Squaring-up of a non-square plant (Lemma 4.2, Appendix C Case I / Case II; Qu 2014).

Given {A, B, C} with ``p > m`` and ``rank(CB) = m``, find pseudo-inputs ``B_s1``
(``n x (p-m)``) such that the square system {A, Bbar, C}, ``Bbar = [B, B_s1]``, has
stable transmission zeros.

Both cases work in the coordinates ``x~ = T x`` with ``T^-1 = [C^-R, C^perp]``
(``C C^-R = I_p``, ``C C^perp = 0``), where ``C~ = [I_p, 0]`` (C.6).

**Case II** (relative-degree-one pseudo-inputs, ``D_s1 = 0``; proves Lemma 4.2):

- (C.17) ``B^_12 = null(B11^T)`` - *read as the null space of B11 transposed*: as printed,
  ``(null(B11))^T`` has the wrong dimension; ``null(B11^T)`` makes ``B1 = [B11, B^_12]``
  invertible;
- (C.18) ``A~22* = A22 - [B21, 0] B1^-1 A12``; (C.19) ``[x; E*] = B1^-1 A12``;
- (C.20) ``B^_22^T = lqr(A~22*^T, E*^T)`` (weights ``Q22``, ``R22``; identity default),
  **skipped (B^_22 = 0) when A~22* is already Hurwitz** (the default rule ``lqr="auto"``;
  this is what reproduces (4.46));
- zeros of {A, Bbar, C} = eig(A~22* - B^_22 E*).

**Case I** (relative-degree-zero pseudo-inputs, ``D_s1 != 0``; for higher relative
degree designs): (C.10)-(C.15), with ``B^_12 = 0`` by default, ``D^_22 = I``, and
(C.15) read as ``B^_22 = B~22 + B21 B11^-1 B^_12`` (the printed (C.15) drops ``B^_12``).
Zeros = eig(A~22 - W C22) with ``W^T = lqr(A~22^T, C22^T)`` (again skipped when A~22 is
already Hurwitz).

The result is verified independently with SLICOT AB08ND on the squared-up system;
a :class:`~vfa.controller.errors.DesignError` is raised if the zeros are not stable.
An unstable *pre-existing* transmission zero (an unobservable mode of (A~22*, E*))
cannot be moved and raises :class:`~vfa.controller.errors.AssumptionError` ("4.2").

Examples
--------
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
>>> P = thesis_plant_4_43()
>>> sq = square_up(P.A, P.B, P.C)
>>> sq.B_s1.ravel().round(4).tolist()  # (4.46)
[0.0, 0.9698, 0.0, 0.0, 0.2437]
>>> sorted(sq.zeros.real.round(4).tolist())
[-6.515, -0.6619, -0.0506]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from vfa.controller.design.lqr import lqr_gain
from vfa.controller.design.pbh import uncontrollable_modes
from vfa.controller.design.system_invariants import numerical_rank, transmission_zeros
from vfa.controller.errors import AssumptionError, DesignError
from vfa.controller.plants.plant import to_jsonable
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = ["SquaringUp", "SquaredInputs", "square_up", "square_up_case1", "square_up_case2",
           "output_coordinates",
           "sign_normalize"]


def sign_normalize(N: np.ndarray) -> np.ndarray:
    """Flip the sign of each column so that its largest-magnitude entry is positive
    (makes null-space bases deterministic).

    Examples
    --------
    >>> sign_normalize(np.array([[-0.9], [0.1]])).ravel().tolist()
    [0.9, -0.1]
    """
    N = np.array(N, dtype=float)
    for j in range(N.shape[1]):
        i = int(np.argmax(np.abs(N[:, j])))
        if N[i, j] < 0:
            N[:, j] = -N[:, j]
    return N


def output_coordinates(C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``T`` and ``T^-1 = [C^-R, C^perp]`` of (C.6), with ``C^-R = C^T (C C^T)^-1`` and
    ``C^perp`` an orthonormal basis of null(C); then ``C T^-1 = [I_p, 0]`` and
    ``T = [C; C^perp^T]``."""
    C = np.asarray(C, dtype=float)
    p, n = C.shape
    if numerical_rank(C) < p:
        raise AssumptionError("4.1", f"C has rank {numerical_rank(C)} < p = {p} "
                              "(dependent outputs)")
    CR = C.T @ np.linalg.inv(C @ C.T)
    Cperp = sign_normalize(sla.null_space(C)) if n > p else np.zeros((n, 0))
    Tinv = np.hstack([CR, Cperp])
    T = np.vstack([C, Cperp.T])
    return T, Tinv


class SquaredInputs:
    """``Bbar1``, ``B_s1`` of a design record that holds its :class:`SquaringUp` as
    ``squaring`` (the rd1 and OBLTR records)."""

    squaring: SquaringUp

    @property
    def Bbar1(self) -> np.ndarray:
        """``[B, B_s1]`` (4.15)/(4.46): the squared-up input path of the KYP equality."""
        return self.squaring.Bbar

    @property
    def B_s1(self) -> np.ndarray:
        """Pseudo-input path (4.46)."""
        return self.squaring.B_s1


@dataclass(frozen=True, eq=False)
class SquaringUp:
    """Result of squaring-up {A, B, C} -> {A, Bbar, C, [0, D_s1]}.

    Attributes
    ----------
    case : str
        ``"I"`` or ``"II"``.
    B_s1 : ndarray
        ``(n, p-m)`` pseudo-input path (original coordinates).
    Bbar : ndarray
        ``[B, B_s1]`` (4.15).
    D_s1 : ndarray
        ``(p, p-m)`` pseudo-input feedthrough (zero in Case II).
    zeros : ndarray
        Transmission zeros of the squared-up system (AB08ND), sorted by real part.
    zeros_construction : ndarray
        The same zeros from the construction (eigenvalues of A~22* - B^_22 E*).
    lqr_used : bool
        Whether the LQR step (C.20)/(C.13) was applied.
    A22_star_eigs : ndarray
        Eigenvalues of A~22* (C.18) (Case I: of A~22 (C.12)).
    """

    case: str
    B: np.ndarray
    B_s1: np.ndarray
    Bbar: np.ndarray
    D_s1: np.ndarray
    zeros: np.ndarray
    zeros_construction: np.ndarray
    lqr_used: bool
    A22_star_eigs: np.ndarray

    @property
    def mu_max(self) -> float:
        """Largest real part of the squared-up transmission zeros (``-inf`` if none)."""
        return float(np.max(self.zeros.real)) if self.zeros.size else -np.inf

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (zeros as ``[re, im]`` pairs)."""
        return to_jsonable({
            "case": self.case,
            "B_s1": self.B_s1,
            "Bbar": self.Bbar,
            "D_s1": self.D_s1,
            "zeros": [[z.real, z.imag] for z in self.zeros],
            "zeros_construction": [[z.real, z.imag] for z in self.zeros_construction],
            "lqr_used": self.lqr_used,
            "A22_star_eigs": [[z.real, z.imag] for z in self.A22_star_eigs],
        })


def _pairs(x) -> np.ndarray:
    return np.array([complex(a, b) for a, b in x], dtype=complex)


def squaring_up_from_dict(d: dict[str, Any], B: np.ndarray) -> SquaringUp:
    """Inverse of :meth:`SquaringUp.to_dict` (``B`` = the plant's input path)."""
    return SquaringUp(
        case=d["case"], B=np.asarray(B, dtype=float), B_s1=np.array(d["B_s1"], dtype=float),
        Bbar=np.array(d["Bbar"], dtype=float), D_s1=np.array(d["D_s1"], dtype=float),
        zeros=_pairs(d["zeros"]), zeros_construction=_pairs(d["zeros_construction"]),
        lqr_used=bool(d["lqr_used"]), A22_star_eigs=_pairs(d["A22_star_eigs"]),
    )


def _decide_lqr(lqr: str | bool, A22: np.ndarray) -> bool:
    if lqr in ("auto", None):
        return not bool(np.all(np.linalg.eigvals(A22).real < 0)) if A22.size else False
    if lqr in (True, "always", "on"):
        return True
    if lqr in (False, "never", "off"):
        return False
    raise DesignError(f"squaring-up option lqr must be 'auto', True or False, got {lqr!r}")


def _verify(A, Bbar, C, D, zeros_c, case: str, margin: float) -> np.ndarray:
    p = C.shape[0]
    if case == "II" and numerical_rank(C @ Bbar) < p:
        raise DesignError(f"squaring-up Case II: C Bbar has rank {numerical_rank(C @ Bbar)} "
                          f"< p = {p}")
    z = transmission_zeros(A, Bbar, C, D)
    scale = max(1.0, np.linalg.norm(A, 2))
    bad = [zi for zi in z if zi.real >= -margin - 1e-9 * scale]
    if bad:
        raise DesignError(
            f"squaring-up Case {case} produced unstable transmission zero(s) "
            f"{', '.join(f'{zz.real:.4g}{zz.imag:+.4g}j' for zz in bad)} (Lemma 4.2 not met)"
        )
    return z


def _check_detectable(Ac: np.ndarray, Ec: np.ndarray, case: str) -> None:
    bad = uncontrollable_modes(Ac.T, Ec.T, unstable_only=True)
    if bad:
        raise AssumptionError(
            "4.2",
            f"unstable pre-existing transmission zero(s) "
            f"{', '.join(f'{z.real:.4g}{z.imag:+.4g}j' for z in bad)} cannot be moved by "
            f"squaring-up (Case {case}: undetectable mode of the zero dynamics)",
        )


def _squarable(A, B, C) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Float arrays ``A, B, C, CB`` of a plant that can be squared up (p > m, Assumption
    4.4: rank(CB) = m); raises otherwise."""
    A, B, C = (np.asarray(X, dtype=float) for X in (A, B, C))
    m, p = B.shape[1], C.shape[0]
    if p <= m:
        raise DesignError(f"squaring-up needs p > m (got p = {p}, m = {m}); plant already square")
    CB = C @ B
    rk = numerical_rank(CB)
    if rk < m:
        raise AssumptionError("4.4", f"rank(CB) = {rk} < m = {m}", rk)
    return A, B, C, CB


def square_up_case2(A, B, C, *, lqr: str | bool = "auto", Q22: Any = 1.0, R22: Any = 1.0,
                    margin: float = 0.0) -> SquaringUp:
    """Case II squaring-up, (C.16)-(C.20): pseudo-inputs of relative degree one.

    Parameters
    ----------
    A, B, C : array_like
        ``(n, n)``, ``(n, m)``, ``(p, n)`` with ``p > m``, ``rank(CB) = m``.
        (For Lemma 5.1/6.10 pass the relative-degree-one input path as ``B``.)
    lqr : {"auto", True, False}
        Apply (C.20). ``"auto"`` (default) skips it when A~22* is already Hurwitz.
    Q22, R22 : scalar or array
        Weights of the LQR step (C.20) (state weight on the ``n-p`` zero-dynamics
        coordinates, input weight on the ``p-m`` pseudo-inputs).
    margin : float
        Require all zeros to have real part ``< -margin``.

    Returns
    -------
    SquaringUp
    """
    A, B, C, CB = _squarable(A, B, C)
    n, m = B.shape
    p = C.shape[0]
    if n <= p:
        raise DesignError(f"squaring-up Case II needs n > p (got n = {n}, p = {p})")
    T, Tinv = output_coordinates(C)
    At = T @ A @ Tinv
    Bt = T @ B
    A12, A22 = At[:p, p:], At[p:, p:]
    B11, B21 = Bt[:p], Bt[p:]
    B12h = sign_normalize(sla.null_space(B11.T))                     # (C.17), read as null(B11^T)
    B1 = np.hstack([B11, B12h])
    X = np.linalg.solve(B1, A12)                                     # B1^-1 A12
    A22s = A22 - B21 @ X[:m]                                         # (C.18)
    Es = X[m:]                                                       # (C.19)
    use = _decide_lqr(lqr, A22s)
    if use:
        _check_detectable(A22s, Es, "II")
        Kt, _ = lqr_gain(A22s.T, Es.T, Q22, R22)                     # (C.20)
        B22h = Kt.T
    else:
        B22h = np.zeros((n - p, p - m))
    zc = np.linalg.eigvals(A22s - B22h @ Es)
    if not use and np.any(zc.real >= 0):
        _check_detectable(A22s, Es, "II")
    B_s1 = Tinv @ np.vstack([B12h, B22h])
    Bbar = np.hstack([B, B_s1])
    z = _verify(A, Bbar, C, None, zc, "II", margin)
    return SquaringUp("II", B, B_s1, Bbar, np.zeros((p, p - m)), z,
                      zc[np.lexsort((zc.imag, zc.real))], use, np.linalg.eigvals(A22s))


def square_up_case1(A, B, C, *, D22: Any = None, B12: Any = None, lqr: str | bool = "auto",
                    Q22: Any = 1.0, R22: Any = 1.0, margin: float = 0.0) -> SquaringUp:
    """Case I squaring-up, (C.8)-(C.15): pseudo-inputs of relative degree zero
    (``D_s1 != 0``).

    Parameters
    ----------
    A, B, C : array_like
        ``p > m``, ``rank(CB) = m``.
    D22 : array_like, optional
        Invertible ``(p-m, p-m)`` feedthrough of the pseudo-inputs (C.11); default ``I``.
    B12 : array_like, optional
        ``(m, p-m)`` free block (C.10); default 0.
    lqr, Q22, R22, margin
        As in :func:`square_up_case2`, for (C.13).
    """
    A, B, C, CB = _squarable(A, B, C)
    n, m = B.shape
    p = C.shape[0]
    # put m independent rows of CB first (pivoted QR on (CB)^T)
    _, _, piv = sla.qr(CB.T, pivoting=True)
    perm = np.concatenate([np.sort(piv[:m]), np.sort(piv[m:])])
    Cp = C[perm]
    T, Tinv = output_coordinates(Cp)
    At = T @ A @ Tinv
    Bt = T @ B
    A12, A22 = At[:m, m:], At[m:, m:]
    B11, B21 = Bt[:m], Bt[m:]
    B12h = np.zeros((m, p - m)) if B12 is None else np.asarray(B12, dtype=float).reshape(m, p - m)
    D22m = np.eye(p - m) if D22 is None else np.asarray(D22, dtype=float).reshape(p - m, p - m)
    if numerical_rank(D22m) < p - m:
        raise DesignError("squaring-up Case I: D22 must be invertible (C.11)")
    G = np.linalg.solve(B11, A12)
    A22t = A22 - B21 @ G                                             # (C.12)
    C22 = np.hstack([np.eye(p - m), np.zeros((p - m, n - p))])
    use = _decide_lqr(lqr, A22t)
    if use:
        _check_detectable(A22t, C22, "I")
        Kt, _ = lqr_gain(A22t.T, C22.T, Q22, R22)                    # (C.13)
        W = Kt.T
    else:
        W = np.zeros((n - m, p - m))
    B22t = W @ D22m                                                  # (C.14)
    B22h = B22t + B21 @ np.linalg.solve(B11, B12h)                  # (C.15), with B^_12
    zc = np.linalg.eigvals(A22t - W @ C22)
    if not use and np.any(zc.real >= 0):
        _check_detectable(A22t, C22, "I")
    B_s1 = Tinv @ np.vstack([B12h, B22h])
    Dp = np.vstack([np.zeros((m, p - m)), D22m])
    D_s1 = np.zeros_like(Dp)
    D_s1[perm] = Dp
    Bbar = np.hstack([B, B_s1])
    Dbar = np.hstack([np.zeros((p, m)), D_s1])
    z = _verify(A, Bbar, C, Dbar, zc, "I", margin)
    return SquaringUp("I", B, B_s1, Bbar, D_s1, z, zc[np.lexsort((zc.imag, zc.real))], use,
                      np.linalg.eigvals(A22t))


def square_up(A, B, C, case: Literal["I", "II"] = "II", **options: Any) -> SquaringUp:
    """Lemma 4.2: square up {A, B, C} (dispatch to :func:`square_up_case2` / ``case1``).

    Examples
    --------
    >>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
    >>> P = thesis_plant_4_43()
    >>> square_up(P.A, P.B, P.C).lqr_used  # A~22* already Hurwitz: (C.20) skipped
    False
    """
    if str(case).upper() in ("II", "2"):
        return square_up_case2(A, B, C, **options)
    if str(case).upper() in ("I", "1"):
        return square_up_case1(A, B, C, **options)
    raise DesignError(f"squaring-up case must be 'I' or 'II', got {case!r}")
