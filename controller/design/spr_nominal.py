"""Step 4.5 of the relative-degree-one SPR/LTR design: the nominal SPR pair and its certificate.

- ``S`` by (4.16) ``(C Bbar)^T`` or the svd rule (4.38)/(4.39), ``S_1`` its first ``m``
  rows, ``Cbar = S C`` (4.17) (outputs weighted by ``d`` when asked);
- :math:`\\mu^*` by (4.18) (default ``|mu_max| / 2``) and the shifts of :math:`\\bar A`
  inside ``R^-1`` (4.21) (default :math:`\\mu^*`, (4.19)) and inside ``H``, ``P_I``
  (4.23)-(4.24) (default ``shift`` when it satisfies (4.18), else 0);
- the bound (4.22) on eps with ``P_I`` of (4.24) (``Q_I`` given or the scalar that
  minimises the bound);
- eps: given, ``eps_factor`` x the bound (4.22), or (``eps_rule="min_certified"``)
  ``eps_factor`` x the smallest certifiable eps of the exact bounded-real test
  (:func:`~vfa.controller.design.rd_eps.choose_eps`);
- ``R^-1`` (4.21), ``L = Bbar R^-1 S`` (4.20) and its verified certificate ``P``: the
  closed form (4.34) (bisection for the smallest eps whose ``P`` verifies when the bound
  does not; :class:`ClosedFormNeverVerifies` when none does) or the bounded-real
  certificate (:func:`~vfa.controller.design.rd_certificate.certificate_P`).

:func:`nominal_step` runs it and returns a :class:`NominalDesign`.

Examples
--------
>>> d, S, S1, Cbar = _mixing_step(np.eye(2), np.eye(2), 1, "transpose", None)
>>> S1.tolist()
[[1.0, 0.0]]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from vfa.controller.design.certificates import SPRCertificate, check_spr
from vfa.controller.design.rd_certificate import certificate_P, kyp_pieces
from vfa.controller.design.rd_eps import choose_eps
from vfa.controller.design.rd_spr_pair import output_weights
from vfa.controller.design.spr_blocks import (
    EpsBound,
    eps_bound,
    h_4_23,
    kyp_P,
    lyapunov_PI,
    mixing_matrix,
    null_pair,
    qi_minimising_eps_bound,
    rinv_4_21,
)
from vfa.controller.design.squaring_up import SquaringUp
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant import Plant

__all__ = ["NominalPair", "NominalDesign", "ClosedFormNeverVerifies", "nominal_step"]


def _scalar(x: Any, name: str) -> float:
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        return float(a)
    if a.ndim == 2 and np.allclose(a, a[0, 0] * np.eye(a.shape[0])):
        return float(a[0, 0])
    raise DesignError(f"{name} must be a scalar (times identity), got shape {a.shape}")


def _nominal_L(A, Bbar, Cbar, S, M, N, n, eps, shift, pshift, QI):
    AbarR = A + shift * np.eye(n)
    AbarP = A + pshift * np.eye(n)
    Rinv = rinv_4_21(AbarR, Bbar, Cbar, eps)
    L = Bbar @ Rinv @ S                                            # (4.20)
    PI = lyapunov_PI(AbarP, M, N, QI)                              # (4.24)
    H = h_4_23(AbarP, Bbar, Cbar, M, N, PI)                        # (4.23)
    P = kyp_P(Bbar, Cbar, N, PI)                                   # (4.34)
    return Rinv, L, PI, H, P


def _mixing_step(C, Bbar, m: int, S_variant: str, output_scaling: Any):
    """Step 4.5, ``S`` and ``S_1``: (4.16) ``S = (C Bbar)^T`` or the svd rule (4.38)/(4.39),
    for the outputs weighted by ``d`` (``output_scaling``), then ``Cbar = S C`` (4.17).

    Returns ``(d, S, S_1, Cbar)``.

    Examples
    --------
    >>> d, S, S1, Cbar = _mixing_step(np.eye(2), np.eye(2), 1, "transpose", None)
    >>> S.tolist(), S1.tolist()
    ([[1.0, 0.0], [0.0, 1.0]], [[1.0, 0.0]])
    """
    dvec = output_weights(C, Bbar, output_scaling)
    S = mixing_matrix(Bbar, dvec[:, None] * C, S_variant) * dvec[None, :]   # (4.16)/(4.38)
    return dvec, S, S[:m], S @ C                                           # (4.17)


def _shift_step(mu_max: float, mu: float | None, shift: float | None, pshift: float | None,
                notes: list[str]) -> tuple[float, float, float]:
    """Step 4.5, :math:`\\mu^*` by (4.18) (default ``|mu_max| / 2``) and the shifts of
    :math:`\\bar A` inside ``R^-1`` (4.21) (default :math:`\\mu^*`, (4.19)) and inside ``H``,
    ``P_I`` (4.23)-(4.24) (default ``shift`` when it satisfies (4.18), else 0).

    A ``shift`` violating (4.18) is used as given and noted in ``notes``.

    Examples
    --------
    >>> notes = []
    >>> _shift_step(-0.0506, None, 0.2, None, notes), len(notes)
    ((0.0253, 0.2, 0.0), 1)
    """
    if mu is None:
        mu = 0.5 * abs(mu_max) if np.isfinite(mu_max) else 1.0
    mu = float(mu)
    if np.isfinite(mu_max) and not (0 < mu < abs(mu_max)):
        raise DesignError(f"(4.18) violated: need 0 < mu* < |mu_max| = {abs(mu_max):.4g}, "
                          f"got mu* = {mu:.4g}")
    shift = mu if shift is None else float(shift)
    if np.isfinite(mu_max) and not (0 <= shift < abs(mu_max)):
        notes.append(f"shift = {shift:g} of Abar in (4.21) violates (4.18) "
                     f"(|mu_max| = {abs(mu_max):.4g}); used as given")
    if pshift is None:
        pshift = shift if (not np.isfinite(mu_max) or 0 <= shift < abs(mu_max)) else 0.0
    return mu, shift, float(pshift)


def _bound_step(AbarR, AbarP, Bbar, Cbar, M, N, QI) -> tuple[EpsBound, float, str]:
    """Step 4.5, the bound (4.22) on eps with ``P_I`` of (4.24) for ``Q_I = QI I``, or -
    ``QI`` not given - for the scalar ``Q_I`` that minimises it.

    Returns ``(bound, Q_I, qi_rule)``.
    """
    if QI is None:
        eb = qi_minimising_eps_bound(AbarR, AbarP, Bbar, Cbar, M, N)
        return eb, eb.QI, "min-eps-bound"
    QI = _scalar(QI, "QI")
    return eps_bound(AbarR, AbarP, Bbar, Cbar, M, N, QI), QI, "given"


@dataclass(frozen=True, eq=False)
class NominalPair:
    """The eps-independent data of the nominal SPR pair of Step 4.5; :meth:`attempt`
    builds ``L`` (4.20) at one eps with its certificate ``P``: the closed form (4.34) with
    ``P_I`` (4.24), or - with ``pieces`` (``eps_rule="min_certified"``) - the
    bounded-real certificate of :func:`vfa.controller.design.rd_certificate.certificate_P`."""

    A: np.ndarray
    C: np.ndarray
    Bbar: np.ndarray
    S: np.ndarray
    Cbar: np.ndarray
    M: np.ndarray
    N: np.ndarray
    shift: float
    pshift: float
    QI: float
    pieces: Any = None

    @property
    def general(self) -> bool:
        """Whether the bounded-real certificate is used (else the closed form (4.34))."""
        return self.pieces is not None

    def attempt(self, e: float):
        """``(R^-1, L, P_I, H, P, certificate of L)`` at ``eps = e`` ((4.20)-(4.24), (4.34))."""
        A, C, Bbar, S, Cbar, M, N = self.A, self.C, self.Bbar, self.S, self.Cbar, self.M, self.N
        n = A.shape[0]
        if not self.general:
            Rinv, L, PI, H, P = _nominal_L(A, Bbar, Cbar, S, M, N, n, e, self.shift,
                                           self.pshift, self.QI)
            return Rinv, L, PI, H, P, check_spr(A, L, C, Bbar, S, P)
        Rinv = rinv_4_21(A + self.shift * np.eye(n), Bbar, Cbar, e)
        L = Bbar @ Rinv @ S                                        # (4.20)
        nA = max(np.linalg.norm(A - L @ C, 2), 1e-300)

        def score(P_: np.ndarray) -> float | None:
            c = check_spr(A, L, C, Bbar, S, P_)
            return -c.lyap_max_eig / (np.linalg.norm(P_, 2) * nA) if c.certified else None

        P, PI, _ = certificate_P(self.pieces, e, score=score)
        H = h_4_23(A + self.pshift * np.eye(n), Bbar, Cbar, M, N, PI)   # (4.23), this P_I
        return Rinv, L, PI, H, P, check_spr(A, L, C, Bbar, S, P)


def _eps_step(pair: NominalPair, eps: float | None, eb: EpsBound, eps_factor: float,
              qi_rule: str) -> tuple[float, str, float | None, str]:
    """Step 4.5, eps: given; ``eps_factor`` x the bound (4.22); or (bounded-real pair)
    ``eps_factor`` x the smallest certifiable eps.

    Returns ``(eps, eps_rule, eps_min_certified, p_rule)``.
    """
    eps_how = "given"
    e_min = None
    p_rule = f"closed form (4.34), Q_I = {pair.QI:g} I ({qi_rule})"
    if pair.general:
        # the eps returned is one whose certificate was built and verified
        eps, how, e_min = choose_eps(pair.pieces, None, None, lambda e: pair.attempt(e)[-1],
                                     eps_factor, rule="min_certified")
        eps_how = (f"min_certified: {eps_factor:g} x smallest certifiable eps "
                   f"({e_min:.6g}, bounded-real test)"
                   + how.removeprefix("certificate-search"))
        p_rule = "bounded-real certificate (all P with P Bbar = Cbar^T)"
    elif eps is None:
        eps = eps_factor * eb.eps_bar if eb.eps_bar > 0 else 1.0
        eps_how = f"{eps_factor:g} x bound (4.22)"
    return float(eps), eps_how, e_min, p_rule


class ClosedFormNeverVerifies(Exception):
    """The closed-form ``P`` (4.34) verifies for no eps up to 2^60 x the bound (``reason``:
    the last failure; ``conventions``: the resolved ``mu, shift, pshift, QI``)."""

    def __init__(self, reason: str, conventions: dict[str, float] | None = None):
        super().__init__(reason)
        self.reason = reason
        self.conventions = dict(conventions or {})


def _certify_step(pair: NominalPair, eps: float, eps_how: str, eps_rule: str):
    """Step 4.5, the nominal pair ``L`` (4.20) at ``eps`` and its verified certificate.

    If it does not verify (the bounded-real pair's eps is already one that verifies,
    :func:`~vfa.controller.design.rd_eps.choose_eps`): the closed form bisects for the
    smallest eps whose certificate verifies (eps not given), raising
    :class:`ClosedFormNeverVerifies` if none up to 2^60 x eps does.

    Returns ``(eps, eps_rule, (R^-1, L, P_I, H, P, certificate))``.
    """
    trial = pair.attempt(eps)   # the bounded-real pair: eps verified by choose_eps
    cert_L = trial[-1]
    if not cert_L.certified and eps_how != "given" and not pair.general:
        lo, hi = eps, eps
        for _ in range(60):
            hi *= 2.0
            if pair.attempt(hi)[-1].certified:
                break
        else:
            if eps_rule != "bound":
                raise DesignError("no eps up to 2^60 x bound certifies the SPR design: "
                                  + cert_L.reason)
            raise ClosedFormNeverVerifies(cert_L.reason)
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if pair.attempt(mid)[-1].certified:
                hi = mid
            else:
                lo = mid
            if hi - lo <= 1e-6 * hi:
                break
        eps = hi
        eps_how = "smallest eps whose certificate verifies (bound (4.22) did not certify)"
        trial = pair.attempt(eps)
    return eps, eps_how, trial


@dataclass(frozen=True, eq=False)
class NominalDesign:
    """Result of Step 4.5 (the nominal SPR pair and how its numbers were chosen)."""

    pair: NominalPair
    dvec: np.ndarray
    S1: np.ndarray
    mu: float
    qi_rule: str
    eb: EpsBound
    eps: float
    eps_how: str
    e_min: float | None
    p_rule: str
    Rinv: np.ndarray
    L: np.ndarray
    PI: np.ndarray
    H: np.ndarray
    P: np.ndarray
    cert_L: SPRCertificate


def nominal_step(plant: Plant, sq: SquaringUp, *, eps: float | None, mu: float | None,
                  shift: float | None, pshift: float | None, QI: Any, S_variant: str,
                  eps_rule: str, eps_factor: float, output_scaling: Any,
                  notes: list[str]) -> NominalDesign:
    """Step 4.5: :math:`\\mu^*` (4.18), ``S_1`` / ``S`` (4.16)/(4.38), ``Cbar`` (4.17),
    eps by (4.22) (or the certificate search), the nominal ``L`` (4.20)-(4.21) and its
    verified certificate ``P`` ((4.34) or bounded-real).

    Raises :class:`ClosedFormNeverVerifies` when ``eps_rule="bound"`` and the closed form
    verifies for no eps (the caller falls back to ``"min_certified"``).
    """
    A, C, n = plant.A, plant.C, plant.n
    Bbar = sq.Bbar
    dvec, S, S1, Cbar = _mixing_step(C, Bbar, plant.m, S_variant, output_scaling)
    mu, shift, pshift = _shift_step(sq.mu_max, mu, shift, pshift, notes)
    M, N = null_pair(Bbar, Cbar)
    eb, QI, qi_rule = _bound_step(A + shift * np.eye(n), A + pshift * np.eye(n), Bbar, Cbar,
                                  M, N, QI)
    general = eps is None and eps_rule == "min_certified"
    pair = NominalPair(A, C, Bbar, S, Cbar, M, N, shift, pshift, QI, pieces=(
        _kyp_pieces(A, Bbar, C, shift, S) if general else None))
    eps, eps_how, e_min, p_rule = _eps_step(pair, eps, eb, eps_factor, qi_rule)
    try:
        eps, eps_how, (Rinv, L, PI, H, P, cert_L) = _certify_step(pair, eps, eps_how, eps_rule)
    except ClosedFormNeverVerifies as exc:
        raise ClosedFormNeverVerifies(exc.reason, {"mu": mu, "shift": shift, "pshift": pshift,
                                                    "QI": QI}) from None
    if eps <= eb.eps_bar:
        notes.append(f"eps = {eps:g} does not satisfy the bound (4.22) eps > {eb.eps_bar:.4g}; "
                     f"certificate {'verifies' if cert_L.certified else 'FAILS'}")
    if np.min(np.linalg.eigvalsh(Rinv)) <= 0:
        notes.append("R^-1 (4.21) is not positive definite")
    return NominalDesign(pair=pair, dvec=dvec, S1=S1, mu=mu, qi_rule=qi_rule, eb=eb, eps=eps,
                          eps_how=eps_how, e_min=e_min, p_rule=p_rule, Rinv=Rinv, L=L, PI=PI,
                          H=H, P=P, cert_L=cert_L)


def _kyp_pieces(A, Bbar, C, shift: float, S):
    return kyp_pieces(A, Bbar, C, shift, S=S)
