"""SPR / KYP certificates (Lemma 3.4; (4.13)-(4.14); Lemma 4.5).

A design is *certified* when a matrix ``P`` satisfies, with the numbers,

- ``P = P^T > 0``,
- ``(A_e - L C)^T P + P (A_e - L C) < 0``   (4.13) - ``A_e`` = nominal ``A``, or an
  uncertain ``A + B Lambda* Theta*^T`` (Corollary 4.1),
- ``P Bbar^1 = C^T S^T``   (4.14) for the whole squared-up input path
  (``Bbar^1 = Bbar = [B, B_s1]`` for relative degree one; D2 passes e.g.
  ``[B_2^1, B_s1]``), which contains ``P B = C^T S_1^T``.

:func:`check_spr` is generic (matrices only) so every design (rd1, rd2, rd3, OBLTR)
uses it; it returns a frozen :class:`SPRCertificate` and never raises unless asked
(``require=True`` raises :class:`~vfa.controller.errors.CertificateError`).

Examples
--------
>>> import numpy as np
>>> A = -np.eye(2); B = np.eye(2)[:, :1]; C = np.eye(2)[:1]
>>> cert = check_spr(A, np.zeros((2, 1)), C, B, np.eye(1), np.eye(2))
>>> cert.certified, cert.lyap_max_eig
(True, -2.0)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from vfa.controller.errors import CertificateError
from vfa.controller.plants.plant import from_jsonable_float, to_jsonable

__all__ = ["SPRCertificate", "check_spr", "KYP_RTOL", "LYAP_RTOL"]

#: Relative tolerance on ``||P Bbar^1 - C^T S^T||_F / max(||C^T S^T||_F, ||P Bbar^1||_F)``.
KYP_RTOL = 1e-8
#: Required negativity: ``lambda_max(Lyap) < -LYAP_RTOL * ||Lyap||_2``.
LYAP_RTOL = 1e-12


@dataclass(frozen=True)
class SPRCertificate:
    """Numbers of a KYP/SPR certificate check.

    Attributes
    ----------
    certified : bool
        All conditions hold with the numbers.
    lyap_max_eig : float
        Largest eigenvalue of ``(A_e - LC)^T P + P (A_e - LC)`` (must be < 0).
    kyp_residual : float
        Relative residual of ``P Bbar^1 = C^T S^T`` (must be <= ``KYP_RTOL``).
    p_min_eig : float
        Smallest eigenvalue of ``P`` (must be > 0).
    p_sym_residual : float
        ``||P - P^T|| / ||P||``.
    observer_max_re : float
        Largest real part of the eigenvalues of ``A_e - L C``.
    uncertain : bool
        Whether ``A_e`` includes ``B Lambda* Theta*^T``.
    reason : str
        Empty when certified; otherwise which condition failed.
    """

    certified: bool
    lyap_max_eig: float
    kyp_residual: float
    p_min_eig: float
    p_sym_residual: float
    observer_max_re: float
    uncertain: bool = False
    reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (contains ``certified``, ``lyap_max_eig``, ``kyp_residual``)."""
        return to_jsonable(self.__dict__)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SPRCertificate:
        """Inverse of :meth:`to_dict`."""
        return cls(
            certified=bool(d["certified"]),
            lyap_max_eig=from_jsonable_float(d["lyap_max_eig"]),
            kyp_residual=from_jsonable_float(d["kyp_residual"]),
            p_min_eig=from_jsonable_float(d.get("p_min_eig"), float("nan")),
            p_sym_residual=from_jsonable_float(d.get("p_sym_residual"), float("nan")),
            observer_max_re=from_jsonable_float(d.get("observer_max_re"), float("nan")),
            uncertain=bool(d.get("uncertain", False)),
            reason=str(d.get("reason", "")),
        )


def check_spr(
    A,
    L,
    C,
    Bbar1,
    S,
    P,
    *,
    B=None,
    Theta=None,
    Lambda=None,
    shift: float = 0.0,
    require: bool = False,
    kyp_rtol: float = KYP_RTOL,
) -> SPRCertificate:
    """Check the KYP certificate of ``{A_e - L C, Bbar^1, S C}`` with the given ``P``.

    Parameters
    ----------
    A, L, C : array_like
        Nominal plant ``A`` (n x n), observer gain ``L`` (n x p), outputs ``C`` (p x n).
    Bbar1 : array_like
        Squared-up input path (n x p) or any input path whose columns must satisfy
        ``P Bbar1 = C^T S^T`` (e.g. ``B`` alone with ``S = S_1`` for (4.14)).
    S : array_like
        Output mixing (``Bbar1.shape[1] x p``).
    P : array_like
        Candidate ``P`` (n x n).
    B, Theta, Lambda : array_like, optional
        When ``Theta`` is given, ``A_e = A + B Lambda Theta^T`` (``Lambda`` default ``I``);
        with only ``Lambda``, ``A_e = A`` (Lambda* does not enter (4.13)).
    shift : float
        Check ``A_e + shift I`` instead (Lemma 4.3 with ``mu = shift``).
    require : bool
        Raise :class:`CertificateError` when not certified.
    kyp_rtol : float
        Relative tolerance of the equality (4.14).
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    L = np.asarray(L, dtype=float)
    C = np.asarray(C, dtype=float)
    Bbar1 = np.asarray(Bbar1, dtype=float).reshape(n, -1)
    S = np.atleast_2d(np.asarray(S, dtype=float))
    P = np.asarray(P, dtype=float)
    uncertain = Theta is not None
    Acl = _effective_A(A, B, Theta, Lambda) - L @ C + shift * np.eye(n)
    pn = max(np.linalg.norm(P, 2), 1e-300)
    sym = float(np.linalg.norm(P - P.T, 2) / pn)
    Ps = 0.5 * (P + P.T)
    pmin = float(np.min(np.linalg.eigvalsh(Ps)))
    Ly = Acl.T @ Ps + Ps @ Acl                                     # (4.13)
    Ly = 0.5 * (Ly + Ly.T)
    lmax = float(np.max(np.linalg.eigvalsh(Ly)))
    lhs, rhs = Ps @ Bbar1, C.T @ S.T                               # (4.14)
    den = max(np.linalg.norm(rhs), np.linalg.norm(lhs), 1e-300)
    kyp = float(np.linalg.norm(lhs - rhs) / den)
    omax = float(np.max(np.linalg.eigvals(Acl).real))
    reasons = _failures(sym, pmin, lmax, float(np.linalg.norm(Ly, 2)), kyp, kyp_rtol)
    cert = SPRCertificate(
        certified=not reasons, lyap_max_eig=lmax, kyp_residual=kyp, p_min_eig=pmin,
        p_sym_residual=sym, observer_max_re=omax, uncertain=uncertain, reason="; ".join(reasons),
    )
    if require and not cert.certified:
        raise CertificateError("SPR certificate failed: " + cert.reason)
    return cert


def _effective_A(A: np.ndarray, B: Any, Theta: Any, Lambda: Any) -> np.ndarray:
    """``A_e`` of (4.13): ``A`` itself, or ``A + B Lambda* Theta*^T`` (Corollary 4.1) when
    ``Theta`` is given (``Lambda`` default ``I``).

    Examples
    --------
    >>> _effective_A(np.zeros((2, 2)), np.eye(2)[:, :1], np.ones((2, 1)), None).tolist()
    [[1.0, 1.0], [0.0, 0.0]]
    """
    n = A.shape[0]
    Ae = A.copy()
    if Theta is not None:
        if B is None:
            raise CertificateError("check_spr: the uncertain check needs the input path B")
        Bm = np.asarray(B, dtype=float).reshape(n, -1)
        lam = np.eye(Bm.shape[1]) if Lambda is None else np.atleast_2d(np.asarray(Lambda, float))
        Ae = Ae + Bm @ lam @ np.asarray(Theta, dtype=float).reshape(n, -1).T
    return Ae


def _failures(sym: float, pmin: float, lmax: float, ly_norm: float, kyp: float,
              kyp_rtol: float) -> list[str]:
    """The certificate conditions that fail: ``P = P^T`` (rel. 1e-9), ``P > 0``, (4.13)
    ``lambda_max(Lyap) < -LYAP_RTOL ||Lyap||``, (4.14) residual ``<= kyp_rtol``."""
    reasons = []
    if not sym <= 1e-9:
        reasons.append(f"P not symmetric (rel. asym. {sym:.2e})")
    if not pmin > 0:
        reasons.append(f"P not positive definite (lambda_min(P) = {pmin:.4g})")
    if not lmax < -LYAP_RTOL * max(ly_norm, 1e-300):
        reasons.append(f"(A - LC)^T P + P (A - LC) not negative definite (lambda_max = {lmax:.4g})")
    if not kyp <= kyp_rtol:
        reasons.append(f"P Bbar^1 != C^T S^T (rel. residual {kyp:.2e})")
    return reasons
