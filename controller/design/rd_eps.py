"""The choice of epsilon of the relative-degree-``r`` design ((5.14)/(6.54), bounds (5.16)/(6.56)).

The default rule (:func:`choose_eps`): the thesis bound (5.16)/(6.56) when it is usable
(finite, ``<= EPS_USABLE_MAX`` and certified); otherwise the smallest ``eps`` for which a
certificate exists (:func:`~vfa.controller.design.rd_certificate.min_certifiable_eps`)
(``eps_rule = "certificate-search"``), times ``eps_margin`` (default 1.1) so the certificate
is strict (for ``e_min < 1``: ``max(e_min, 0) + 0.1``). The eps a search returns is always
one whose certificate was built and verified (:func:`first_verified_eps`, trying
:data:`VERIFY_FACTORS`). :func:`eps_bound_terms` holds the terms the bounds (5.16) and
(6.56) share.

Examples
--------
>>> from types import SimpleNamespace as NS
>>> first_verified_eps([1.0, 2.0], lambda e: NS(certified=e > 1.5, reason="no"), "t")
(2.0, 1)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from vfa.controller.design.certificates import SPRCertificate
from vfa.controller.design.rd_certificate import KypPieces, min_certifiable_eps
from vfa.controller.errors import DesignError
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = ["EPS_USABLE_MAX", "VERIFY_FACTORS", "spectral_norm", "eps_bound_terms",
           "first_verified_eps", "choose_eps"]

#: A bound above this is "unusable" (L would be ~1e6 times B S: numerically meaningless).
EPS_USABLE_MAX = 1e6

#: Factors over the first candidate eps of the certificate search: a certificate that
#: exists (bounded-real test) but cannot be built or verified numerically at one eps is
#: tried further inside the feasible set, up to 100 x.
VERIFY_FACTORS: tuple[float, ...] = (1.0, 1.5, 2.0, 4.0, 10.0, 30.0, 100.0)


def spectral_norm(X: np.ndarray) -> float:
    """``||X||_2`` (0 for an empty matrix)."""
    return float(np.linalg.norm(X, 2)) if X.size else 0.0


def eps_bound_terms(A: np.ndarray, Bbar1: np.ndarray, pieces: Any):
    """Terms shared by the epsilon bounds (5.16) and (6.56).

    Returns ``(CB, CB^-1, Y, eps1, P_I)`` with ``CB = Cbar Bbar^1``, ``Y = Cbar A Bbar^1``,
    ``eps1 = lambda_max(-CB^-1 (Y + Y^T) CB^-1)`` and ``P_I`` solving
    ``P_I (N A M) + (N A M)^T P_I = -I`` (``pieces`` carries ``Cbar, M, N``).
    """
    CB = pieces.Cbar @ Bbar1
    CBi = np.linalg.inv(CB)
    Y = pieces.Cbar @ A @ Bbar1
    eps1 = float(np.max(np.linalg.eigvalsh(-CBi @ (Y + Y.T) @ CBi)))
    Z = pieces.N @ A @ pieces.M
    PI = sla.solve_continuous_lyapunov(Z.T, -np.eye(Z.shape[0])) if Z.size else np.zeros((0, 0))
    return CB, CBi, Y, eps1, PI


def _verifies(certify: Callable[[float], SPRCertificate], e: float) -> tuple[bool, str]:
    """``(certified, why not)`` of ``certify(e)``; a :class:`DesignError` raised while
    building the certificate counts as not certified (its message is the reason)."""
    try:
        cert = certify(e)
    except DesignError as exc:
        return False, str(exc)
    return bool(cert.certified), cert.reason


def first_verified_eps(candidates: Sequence[float],
                       certify: Callable[[float], SPRCertificate],
                       what: str) -> tuple[float, int]:
    """The first of ``candidates`` whose certificate is built and verifies
    (``certify(e).certified``), and its index: the search reports only a value it checked.

    Raises :class:`DesignError` naming ``what`` (the eps threshold found) and every eps tried
    with why it failed when none verifies.

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> first_verified_eps([1.0, 2.0], lambda e: NS(certified=e > 1.5, reason="no"), "t")
    (2.0, 1)
    """
    tried: list[tuple[list[str], str]] = []     # runs of eps with the same reason
    for i, e in enumerate(candidates):
        ok, why = _verifies(certify, e)
        if ok:
            return float(e), i
        why = why.removeprefix(f"eps = {e:g}: ")
        if tried and tried[-1][1] == why:
            tried[-1][0].append(f"{e:.4g}")
        else:
            tried.append(([f"{e:.4g}"], why))
    shown = "; ".join(f"{', '.join(es)} ({why})" for es, why in tried)
    raise DesignError(f"eps search: {what}, but no certificate could be built and verified "
                      f"at eps = {shown}; change the design (e.g. the filter a, "
                      "output_scaling) or give eps")


def choose_eps(
    pc: KypPieces,
    eps: float | None,
    bound: float | None,
    certify: Callable[[float], SPRCertificate],
    eps_margin: float = 1.1,
    W: np.ndarray | None = None,
    rule: str = "bound",
) -> tuple[float, str, float]:
    """The thesis' rule for ``eps``; returns ``(eps, eps_rule, eps_min_certified)``.

    ``eps`` given: used as is (``"given"``). Else (``rule="bound"``, the thesis' rule) the
    bound (``"bound"``, ``eps = eps_margin * bound``) when finite, ``<= EPS_USABLE_MAX``
    and certified by ``certify``; else (or with ``rule="min_certified"``), with ``e_min``
    the threshold of the bounded-real test (a certificate exists for ``eps > e_min``),
    ``e0 = max(e_min, 0) + (eps_margin - 1) max(|e_min|, 1)`` (``= eps_margin * e_min``
    for ``e_min >= 1``; positive as (5.14) requires), or the first of
    ``e0 x`` :data:`VERIFY_FACTORS` whose certificate ``certify`` builds and verifies
    (``"certificate-search"``, with ``" (xF for numerical verification)"`` when ``F > 1``).
    The eps returned by a search is always one ``certify`` verified
    (:func:`first_verified_eps`; :class:`DesignError` if none).
    """
    if rule not in ("bound", "min_certified"):
        raise DesignError(f"eps_rule must be 'bound' or 'min_certified', got {rule!r}")
    e_min = min_certifiable_eps(pc, W)
    if eps is not None:
        return float(eps), "given", e_min
    usable = bound is not None and math.isfinite(bound) and 0 < bound <= EPS_USABLE_MAX
    if rule == "bound" and usable:
        e = eps_margin * bound
        if _verifies(certify, e)[0]:
            return e, "bound", e_min
    # eps > 0 (5.14)/(6.54); strictly inside the feasible set eps > e_min
    e0 = max(e_min, 0.0) + (eps_margin - 1.0) * max(abs(e_min), 1.0)
    e, i = first_verified_eps([e0 * f for f in VERIFY_FACTORS], certify,
                              f"a certificate exists for eps > {e_min:.4g} (bounded-real test)")
    f = VERIFY_FACTORS[i]
    return e, "certificate-search" + (f" (x{f:g} for numerical verification)" if i else ""), \
        e_min
