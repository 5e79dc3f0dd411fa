"""SPR/LTR observer design for relative degree one (Section 4.2.2, Steps 4.4-4.6).

Building blocks (generic, matrices only, in :mod:`vfa.controller.design.spr_blocks` and re-exported
here; :mod:`vfa.controller.design.rd_spr_pair` reuses them for the equivalent relative-degree-one
input paths of chapters 5-7):

- :func:`mixing_matrix` - ``S`` by (4.16) ``(C Bbar)^T`` or by the svd rule of (4.38)/(4.39)
  ``S = U V^T`` with ``U Sigma V^T = svd(Bbar^T C^T)`` (what the thesis used; default),
- :func:`null_pair` - ``M, N`` of Corollary 3.2 (``Cbar M = 0``, ``N Bbar = 0``, ``N M = I``),
- :func:`rinv_4_21` - ``R^-1`` (4.21), :func:`eps_bound` - (4.22)-(4.24),
- :func:`kyp_P` - the closed form ``P = Cbar^T (Cbar Bbar)^-1 Cbar + N^T P_I N`` (4.34)/(C.24),
- :func:`q_tilde` - (4.30), :func:`rho_star` - (4.29), :func:`psi_max` - (4.27).

:func:`design_spr` runs the whole rd1 procedure on a :class:`~vfa.controller.plants.plant.Plant`
and returns a frozen :class:`RD1Design`.

Conventions / free parameters (all settable; names match the CLI):

- ``mu`` = :math:`\\mu^*` of (4.18) (default ``|mu_max| / 2``; must satisfy (4.18)),
  used in (4.29);
- ``shift`` = the shift of :math:`\\bar A = A + shift\\,I` used inside ``R^-1`` (4.21)
  (default ``mu``, the thesis' (4.19)); the printed (4.48) needs ``shift = 0.2``,
  although the text says :math:`\\bar A = A` and 0.2 violates (4.18);
- ``pshift`` = the shift of :math:`\\bar A` inside ``H`` (4.23) and ``P_I`` (4.24)
  (default ``shift`` when it satisfies (4.18), else 0: ``N Abar M`` must be Hurwitz);
  the printed (4.50) uses 0;
- ``QI`` = :math:`Q_I` (scalar times I; default: the scalar minimising the bound
  (4.22), reported as ``qi_rule = "min-eps-bound"``);
- ``eps`` (default ``1.1 * eps_bar`` of (4.22); if that does not certify, the smallest
  ``eps`` (bisection) whose certificate verifies, reported as ``eps_rule``);
- ``rho`` (default ``1.02 * rho*`` of (4.29) when uncertainty bounds are given, else 0).

Examples
--------
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
>>> d = design_spr(thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10, eps=10,
...                shift=0.2, pshift=0.0, QI=80, rho=5)
>>> d.spr.certified
True
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from vfa.controller.design import spr_blocks
from vfa.controller.design.assumptions import check_rd1_assumptions
from vfa.controller.design.certificates import SPRCertificate, check_spr
from vfa.controller.design.lqr import LQRDesign, design_lqr
from vfa.controller.design.options import reject_unused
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
    psi_max,
    q_tilde,
    qi_minimising_eps_bound,
    rho_star,
    rinv_4_21,
)
from vfa.controller.design.squaring_up import (
    SquaredInputs,
    SquaringUp,
    square_up,
    squaring_up_from_dict,
)
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant import Plant, from_jsonable_float, to_jsonable

__all__ = [*spr_blocks.__all__, "RD1Design", "design_spr"]


# --------------------------------------------------------------------------------------
# the record
# --------------------------------------------------------------------------------------
_ARRAYS = ("K", "S", "S1", "Cbar", "Rinv", "L", "L_rho", "P", "P_I", "H", "M", "N",
           "Q_tilde")


@dataclass(frozen=True, eq=False)
class RD1Design(SquaredInputs):
    """Relative-degree-one SPR/LTR design (Steps 4.3-4.6) with its certificates.

    Array attributes (thesis notation): ``K`` (4.45), ``S`` (4.47), ``S1`` (4.49),
    ``Cbar`` (4.17), ``Rinv`` (4.21), ``L`` (4.20)/(4.48), ``L_rho`` (4.28)/(4.51),
    ``P`` (4.34)/(4.50), ``P_I`` (4.24), ``H`` (4.23), ``M``, ``N`` (Cor. 3.2),
    ``Q_tilde`` (4.30); ``squaring`` holds ``B_s1`` / ``Bbar`` (4.15)/(4.46).

    Certificates: ``spr`` (nominal, with ``L_rho``), ``spr_L`` (nominal, with ``L``),
    ``spr_uncertain`` (``A + B Lambda* Theta*^T`` with ``L_rho`` when the plant carries
    the true uncertainty, else None).
    """

    plant: Plant
    lqr: LQRDesign
    squaring: SquaringUp
    K: np.ndarray
    S: np.ndarray
    S1: np.ndarray
    Cbar: np.ndarray
    Rinv: np.ndarray
    L: np.ndarray
    L_rho: np.ndarray
    P: np.ndarray
    P_I: np.ndarray
    H: np.ndarray
    M: np.ndarray
    N: np.ndarray
    Q_tilde: np.ndarray
    params: dict = field(default_factory=dict)
    bounds: dict = field(default_factory=dict)
    spr: SPRCertificate | None = None
    spr_L: SPRCertificate | None = None
    spr_uncertain: SPRCertificate | None = None
    margins: Any = None
    notes: tuple[str, ...] = ()
    kind: str = "rd1"

    @property
    def Bbar(self) -> np.ndarray:
        """``[B, B_s1]`` (4.15)."""
        return self.squaring.Bbar

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict with keys ``kind, plant, K, S, S1, Rinv, L, L_rho, P, Bbar1,
        B_s1, spr, spr_L, spr_uncertain, margins, classical_margins, params, bounds,
        squaring, lqr, notes`` (+ ``Cbar, P_I, H, M, N, Q_tilde``)."""
        out: dict[str, Any] = {"kind": self.kind, "plant": self.plant.to_dict()}
        for k in _ARRAYS:
            out[k] = getattr(self, k)
        out["Bbar1"] = self.Bbar1
        out["B_s1"] = self.B_s1
        out["squaring"] = self.squaring.to_dict()
        out["lqr"] = self.lqr.to_dict()
        out["lqr"].pop("plant", None)
        out["params"] = dict(self.params)
        out["bounds"] = dict(self.bounds)
        for k in ("spr", "spr_L", "spr_uncertain"):
            c = getattr(self, k)
            out[k] = None if c is None else c.to_dict()
        if self.margins is not None:
            out.update(self.margins.to_summary())
        out["notes"] = list(self.notes)
        return to_jsonable(out)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RD1Design:
        """Inverse of :meth:`to_dict`."""
        from vfa.controller.analysis.margins import LoopMargins

        plant = Plant.from_dict(d["plant"])
        lq = dict(d["lqr"])
        lq["plant"] = d["plant"]
        arrays = {k: np.array(d[k], dtype=float) for k in _ARRAYS}
        certs = {k: (None if d.get(k) is None else SPRCertificate.from_dict(d[k]))
                 for k in ("spr", "spr_L", "spr_uncertain")}
        return cls(
            plant=plant, lqr=LQRDesign.from_dict(lq),
            squaring=squaring_up_from_dict(d["squaring"], plant.B), **arrays,
            params=dict(d.get("params", {})), bounds=dict(d.get("bounds", {})), **certs,
            margins=LoopMargins.from_summary(d) if "margins" in d else None,
            notes=tuple(d.get("notes", ())), kind=d.get("kind", "rd1"),
        )


# --------------------------------------------------------------------------------------
# the procedure
# --------------------------------------------------------------------------------------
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


def _squaring_step(plant: Plant, squaring: str, squaring_lqr: str | bool) -> SquaringUp:
    """Step 4.4: ``B_s1`` by Lemma 4.2 and ``Bbar = [B, B_s1]`` (4.15); a square plant
    (``p = m``) needs no pseudo-inputs (``Bbar = B``).

    Raises :class:`DesignError` for Case I (its pseudo-inputs add feedthrough, not
    relative degree one).
    """
    A, B, C = plant.A, plant.B, plant.C
    n, m, p = plant.n, plant.m, plant.p
    if p > m:
        sq = square_up(A, B, C, case=squaring, lqr=squaring_lqr)
    else:
        from vfa.controller.design.assumptions import transmission_zeros

        z = transmission_zeros(A, B, C)
        sq = SquaringUp("none", B, np.zeros((n, 0)), B.copy(), np.zeros((p, 0)), z, z, False,
                        np.zeros(0))
    if sq.case == "I":
        raise DesignError("rd1 SPR design needs Case II squaring-up (pseudo-inputs of relative "
                          "degree one, Lemma 4.2); Case I adds feedthrough")
    return sq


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
class _NominalPair:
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


def _eps_step(pair: _NominalPair, eps: float | None, eb: EpsBound, eps_factor: float,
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


class _ClosedFormNeverVerifies(Exception):
    """The closed-form ``P`` (4.34) verifies for no eps up to 2^60 x the bound (``reason``:
    the last failure; ``conventions``: the resolved ``mu, shift, pshift, QI``)."""

    def __init__(self, reason: str, conventions: dict[str, float] | None = None):
        super().__init__(reason)
        self.reason = reason
        self.conventions = dict(conventions or {})


def _certify_step(pair: _NominalPair, eps: float, eps_how: str, eps_rule: str):
    """Step 4.5, the nominal pair ``L`` (4.20) at ``eps`` and its verified certificate.

    If it does not verify (the bounded-real pair's eps is already one that verifies,
    :func:`~vfa.controller.design.rd_eps.choose_eps`): the closed form bisects for the
    smallest eps whose certificate verifies (eps not given), raising
    :class:`_ClosedFormNeverVerifies` if none up to 2^60 x eps does.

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
            raise _ClosedFormNeverVerifies(cert_L.reason)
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
class _NominalDesign:
    """Result of Step 4.5 (the nominal SPR pair and how its numbers were chosen)."""

    pair: _NominalPair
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


def _nominal_step(plant: Plant, sq: SquaringUp, *, eps: float | None, mu: float | None,
                  shift: float | None, pshift: float | None, QI: Any, S_variant: str,
                  eps_rule: str, eps_factor: float, output_scaling: Any,
                  notes: list[str]) -> _NominalDesign:
    """Step 4.5: :math:`\\mu^*` (4.18), ``S_1`` / ``S`` (4.16)/(4.38), ``Cbar`` (4.17),
    eps by (4.22) (or the certificate search), the nominal ``L`` (4.20)-(4.21) and its
    verified certificate ``P`` ((4.34) or bounded-real).

    Raises :class:`_ClosedFormNeverVerifies` when ``eps_rule="bound"`` and the closed form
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
    pair = _NominalPair(A, C, Bbar, S, Cbar, M, N, shift, pshift, QI, pieces=(
        _kyp_pieces(A, Bbar, C, shift, S) if general else None))
    eps, eps_how, e_min, p_rule = _eps_step(pair, eps, eb, eps_factor, qi_rule)
    try:
        eps, eps_how, (Rinv, L, PI, H, P, cert_L) = _certify_step(pair, eps, eps_how, eps_rule)
    except _ClosedFormNeverVerifies as exc:
        raise _ClosedFormNeverVerifies(exc.reason, {"mu": mu, "shift": shift, "pshift": pshift,
                                                    "QI": QI}) from None
    if eps <= eb.eps_bar:
        notes.append(f"eps = {eps:g} does not satisfy the bound (4.22) eps > {eb.eps_bar:.4g}; "
                     f"certificate {'verifies' if cert_L.certified else 'FAILS'}")
    if np.min(np.linalg.eigvalsh(Rinv)) <= 0:
        notes.append("R^-1 (4.21) is not positive definite")
    return _NominalDesign(pair=pair, dvec=dvec, S1=S1, mu=mu, qi_rule=qi_rule, eb=eb, eps=eps,
                          eps_how=eps_how, e_min=e_min, p_rule=p_rule, Rinv=Rinv, L=L, PI=PI,
                          H=H, P=P, cert_L=cert_L)


def _q_tilde_step(nom: _NominalDesign) -> np.ndarray:
    """(4.30) ``Q~`` with the ``Q_I`` that the certificate's ``P_I`` solves in (4.24)
    (the given / bound-minimising ``Q_I`` for the closed form (4.34))."""
    pair = nom.pair
    if pair.general:   # Q_I of (4.24) that this P_I solves (for (4.30) only)
        Zp = pair.N @ (pair.A + pair.pshift * np.eye(pair.A.shape[0])) @ pair.M
        QI_used: Any = -(nom.PI @ Zp + Zp.T @ nom.PI)
    else:
        QI_used = pair.QI
    return q_tilde(pair.Bbar, pair.Cbar, pair.N, nom.H, nom.Rinv, nom.eps, QI_used)   # (4.30)


def _rho_step(nom: _NominalDesign, C, rho: float | None, rho_factor: float,
              Psi_max: float | None, Lambda_max: float | None, Theta_max: float | None,
              l_phi: float, notes: list[str]):
    """Step 4.6, ``rho``: ``Q~`` (4.30), :math:`\\Psi^*_{max}` by (4.27) (unless given),
    :math:`\\rho^*` by (4.29) and ``rho`` (default ``rho_factor`` x rho*, or 0 without
    uncertainty bounds); a given ``rho <= rho*`` is noted.

    Returns ``(rho, rho_rule, rho*, Psi_max, Q~)``.
    """
    Qt = _q_tilde_step(nom)
    S1, S = nom.S1, nom.pair.S
    if Psi_max is None and Lambda_max is not None and Theta_max is not None:
        Psi_max = psi_max(S1 @ C, Lambda_max, Theta_max, l_phi)
    rs = rho_star(Psi_max, S1, S, nom.mu, Qt) if Psi_max is not None else None
    if rho is None:
        rho = 0.0 if rs is None else rho_factor * rs
        rho_rule = "no uncertainty bound given: rho = 0" if rs is None else \
            f"{rho_factor:g} x rho* (4.29)"
        if rs is not None and not np.isfinite(rs):
            raise DesignError("(4.29): rho* is infinite (lambda_min(Q~) <= 0); give rho")
    else:
        rho_rule = "given"
    rho = float(rho)
    if rs is not None and rho <= rs:
        notes.append(f"rho = {rho:g} does not satisfy (4.29) rho > rho* = {rs:.4g}")
    return rho, rho_rule, rs, Psi_max, Qt


def _robust_step(plant: Plant, lq: LQRDesign, nom: _NominalDesign, rho: float, margins: bool):
    """Step 4.6, ``L_rho = L + rho Bbar S`` (4.28), its certificates (nominal and, when the
    plant carries ``Theta*``, ``A + B Lambda* Theta*^T``, Corollary 4.1) and the baseline
    input-loop margins with ``L_rho`` (C.48).

    Returns ``(L_rho, certificate, uncertain certificate or None, margins or None)``.
    """
    A, B, C = plant.A, plant.B, plant.C
    Bbar, S, P = nom.pair.Bbar, nom.pair.S, nom.P
    L_rho = nom.L + rho * Bbar @ S                                    # (4.28)
    cert = check_spr(A, L_rho, C, Bbar, S, P)
    cert_unc = None
    if plant.Theta is not None:
        cert_unc = check_spr(A, L_rho, C, Bbar, S, P, B=B, Theta=plant.Theta,
                             Lambda=plant.lambda_star())
    mg = None
    if margins:
        from vfa.controller.analysis.margins import input_loop_margins, observer_loop

        mg = input_loop_margins(observer_loop(A, B, C, lq.K, L_rho))
    return L_rho, cert, cert_unc, mg


def _rd1_record(plant: Plant, lq: LQRDesign, sq: SquaringUp, nom: _NominalDesign,
                rho_out: tuple, robust: tuple, notes: list[str],
                opts: dict[str, Any]) -> RD1Design:
    """The frozen :class:`RD1Design` of :func:`design_spr` (``rho_out``: :func:`_rho_step`,
    ``robust``: :func:`_robust_step`, ``opts``: the options as given)."""
    pair = nom.pair
    rho, rho_rule, rs, Psi_max, Qt = rho_out
    L_rho, cert, cert_unc, mg = robust
    osc = opts["output_scaling"]
    params = {"Q": lq.Q, "R": lq.R, "eps": nom.eps, "eps_rule": nom.eps_how, "rho": rho,
              "rho_rule": rho_rule, "mu": nom.mu, "shift": pair.shift, "pshift": pair.pshift,
              "QI": pair.QI, "qi_rule": nom.qi_rule, "S_variant": opts["S_variant"],
              "squaring": sq.case, "Lambda_max": opts["Lambda_max"],
              "Theta_max": opts["Theta_max"], "l_phi": opts["l_phi"],
              "eps_rule_option": opts["eps_rule"], "eps_min_certified": nom.e_min,
              "p_rule": nom.p_rule,
              "output_scaling": osc if osc is None or isinstance(osc, str)
              else np.asarray(osc, dtype=float),
              "output_weights": nom.dvec}
    eb, Cbar, Bbar = nom.eb, pair.Cbar, pair.Bbar
    bounds = {"eps1": eb.eps1, "eps2": eb.eps2, "eps_bar": eb.eps_bar, "mu_max": sq.mu_max,
              "Psi_max": Psi_max, "rho_star": rs,
              "lambda_min_Q_tilde": float(np.min(np.linalg.eigvalsh(Qt))),
              "lambda_min_P": float(np.min(np.linalg.eigvalsh(nom.P))),
              "CbarBbar_eigs": np.linalg.eigvalsh(0.5 * (Cbar @ Bbar + (Cbar @ Bbar).T))}
    return RD1Design(
        plant=plant, lqr=lq, squaring=sq, K=lq.K, S=pair.S, S1=nom.S1, Cbar=Cbar,
        Rinv=nom.Rinv, L=nom.L, L_rho=L_rho, P=nom.P, P_I=nom.PI, H=nom.H, M=pair.M, N=pair.N,
        Q_tilde=Qt, params=params,
        bounds={k: (from_jsonable_float(v) if isinstance(v, float) else v)
                for k, v in bounds.items()},
        spr=cert, spr_L=nom.cert_L, spr_uncertain=cert_unc, margins=mg, notes=tuple(notes),
    )


def _fallback_min_certified(plant: Plant, exc: _ClosedFormNeverVerifies,
                            opts: dict[str, Any]) -> RD1Design:
    """``eps_rule="bound"`` whose closed-form ``P`` (4.34) never verifies (lambda_max of its
    Lyapunov expression stays O(1e-6) while the expression's norm grows with eps): the same
    design with the exact bounded-real certificate (``eps_rule="min_certified"``), noted."""
    d = design_spr(plant, **opts, **exc.conventions, eps=None, eps_rule="min_certified",
                   check_assumptions=False)
    why = ("eps_rule 'bound': the closed-form P (4.34) verifies for no eps up to "
           f"2^60 x the bound ({exc.reason}); fell back to 'min_certified'")
    return replace(d, notes=(why, *d.notes))


def design_spr(plant: Plant, Q: Any = 1.0, R: Any = 1.0, eps: float | None = None,
               rho: float | None = None, mu: float | None = None, shift: float | None = None,
               pshift: float | None = None, QI: Any = None, S_variant: str = "svd",
               squaring: str = "II", squaring_lqr: str | bool = "auto",
               Lambda_max: float | None = None, Theta_max: float | None = None,
               l_phi: float = 1.0, Psi_max: float | None = None, rho_factor: float = 1.02,
               eps_factor: float = 1.1, eps_rule: str = "bound", output_scaling: Any = None,
               check_assumptions: bool = True, margins: bool = True,
               **unknown: Any) -> RD1Design:
    """Relative-degree-one SPR/LTR design (Steps 4.1, 4.3-4.6) for any plant of (4.5).

    Parameters
    ----------
    plant : Plant
        Augmented plant (4.5) (Step 4.2) with ``p >= m`` and ``rank(CB) = m``.
    Q, R : scalar or array
        LQR weights of Step 4.3.
    eps, rho, mu, shift, pshift, QI
        :math:`\\epsilon` of (4.21) (default from the bound (4.22)), :math:`\\rho` of (4.28)
        (default ``rho_factor * rho*`` (4.29) with uncertainty bounds, else 0), and the
        conventions of the module docstring.
    S_variant : {"svd", "transpose"}
        (4.38)-svd rule (thesis, default) or (4.16).
    squaring, squaring_lqr
        Squaring-up case (``"II"``, Lemma 4.2) and the (C.20) option of
        :func:`~vfa.controller.design.squaring_up.square_up_case2`.
    Lambda_max, Theta_max, l_phi, Psi_max
        Uncertainty bounds of Assumptions 4.5-4.6 for (4.27); ``Psi_max`` overrides.
    rho_factor, eps_factor : float
        Factors over rho* (4.29) and over the bound (4.22) / the smallest certified eps.
    eps_rule : {"bound", "min_certified"}
        Only when ``eps`` is not given. ``"bound"`` (the thesis' Step 4.5): the bound
        (4.22) with the closed-form ``P`` (4.34) (bisection on that ``P`` if it does not
        verify; the bounded-real certificate if it never does, noted). ``"min_certified"``:
        the smallest ``eps`` for which *some* certificate exists (exact bounded-real test,
        :func:`vfa.controller.design.rd_certificate.min_certifiable_eps`), ``P`` that certificate.
    output_scaling : None, "rows" or sequence
        Output weights ``d`` (:func:`vfa.controller.design.rd_spr_pair.output_weights`): ``S`` is
        the ``S_variant`` rule applied to ``{Bbar, D C}``, times ``D`` (default: none).
    check_assumptions, margins : bool
        Run Step 4.1 first; compute the baseline input-loop margins (with ``L_rho``).

    Any other keyword raises :class:`DesignError` naming it (no option is ignored).

    Examples
    --------
    >>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
    >>> d = design_spr(thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10, eps=10,
    ...                shift=0.2, pshift=0.0, QI=80, rho=5)
    >>> d.L_rho.shape, d.spr.certified
    ((5, 2), True)
    """
    if unknown:
        reject_unused("rd1", unknown)
    notes: list[str] = []
    if check_assumptions:
        check_rd1_assumptions(plant)                                  # Step 4.1
    lq = design_lqr(plant, Q=Q, R=R, margins=margins)                 # Step 4.3
    sq = _squaring_step(plant, squaring, squaring_lqr)                # Step 4.4
    if eps_rule not in ("bound", "min_certified"):
        raise DesignError(f"eps_rule must be 'bound' or 'min_certified', got {eps_rule!r}")
    opts = {"Q": Q, "R": R, "rho": rho, "S_variant": S_variant, "squaring": squaring,
            "squaring_lqr": squaring_lqr, "Lambda_max": Lambda_max, "Theta_max": Theta_max,
            "l_phi": l_phi, "Psi_max": Psi_max, "rho_factor": rho_factor,
            "eps_factor": eps_factor, "output_scaling": output_scaling, "margins": margins}
    try:                                                              # Step 4.5
        nom = _nominal_step(plant, sq, eps=eps, mu=mu, shift=shift, pshift=pshift, QI=QI,
                            S_variant=S_variant, eps_rule=eps_rule, eps_factor=eps_factor,
                            output_scaling=output_scaling, notes=notes)
    except _ClosedFormNeverVerifies as exc:
        return _fallback_min_certified(plant, exc, opts)
    rho_out = _rho_step(nom, plant.C, rho, rho_factor, Psi_max, Lambda_max, Theta_max,  # 4.6
                        l_phi, notes)
    robust = _robust_step(plant, lq, nom, rho_out[0], margins)
    return _rd1_record(plant, lq, sq, nom, rho_out, robust, notes,
                       {**opts, "eps_rule": eps_rule})


def _kyp_pieces(A, Bbar, C, shift: float, S):
    return kyp_pieces(A, Bbar, C, shift, S=S)
