"""Adaptive design for uniform relative degree ``r`` (chapter 7; rd2 and rd3 are its cases).

The observer/CRM gain of chapters 5-7 is the relative-degree-one SPR design of chapter 4
applied to the *relative-degree-one input path* :math:`B_r^1`. :func:`design_rd` runs the
thesis steps, each in its own module:

- Step 5.1 / 6.1 / (7.x), the assumptions: :mod:`vfa.controller.design.rd_assumptions`;
- the filter :math:`\\pi_{r-1}^{r-1}` (6.49) and the input paths :math:`B_r^i` (7.2):
  :mod:`vfa.controller.design.rd_operators`;
- Step 5.3 / 6.3, LQR ``K`` on :math:`\\{A, B_r\\}` (``u_bl = -K x_m``):
  :func:`~vfa.controller.design.lqr.lqr_gain`;
- Step 5.4 / 6.4, squaring-up (Lemma 5.1 / 6.10), and Step 5.5 / 6.5, the SPR pair
  (5.13)-(5.15) / (6.53)-(6.55): :mod:`vfa.controller.design.rd_spr_pair`;
- its certificate ``P`` (exact bounded-real test, Lemma 3.5):
  :mod:`vfa.controller.design.rd_certificate`, and the choice of epsilon ((5.16)/(6.56) or
  the certificate search): :mod:`vfa.controller.design.rd_eps`;
- the frozen record: :class:`~vfa.controller.design.rd_record.RdDesign`.

:func:`true_error_model_spr` measures on a frequency grid whether the error model of a
*true* plant keeps the SPR property Lemma 6.6 needs.

Examples
--------
>>> from vfa.controller.plants.vfa_plant import corrected_6_89
>>> d = design_rd(corrected_6_89(), 3)
>>> d.spr.certified, d.eps_rule
(True, 'certificate-search')
>>> np.allclose(d.B_paths[0], d.plant.A @ d.plant.A @ d.plant.B + 2 * d.plant.A @ d.plant.B
...             + d.plant.B)
True
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from vfa.controller.analysis.loop_gain import observer_loop
from vfa.controller.analysis.margins import input_loop_margins
from vfa.controller.design.assumptions import AssumptionReport
from vfa.controller.design.certificates import SPRCertificate, check_spr
from vfa.controller.design.lqr import lqr_gain, weight_matrix
from vfa.controller.design.options import reject_unused
from vfa.controller.design.rd_assumptions import check_rd_assumptions
from vfa.controller.design.rd_certificate import KypPieces, certificate_P, kyp_pieces
from vfa.controller.design.rd_eps import choose_eps
from vfa.controller.design.rd_operators import filter_coefficients, input_paths
from vfa.controller.design.rd_record import RdDesign
from vfa.controller.design.rd_spr_pair import output_weights, spr_pair, square_up_rd
from vfa.controller.design.spr_blocks import lyapunov_PI
from vfa.controller.design.squaring_up import SquaringUp
from vfa.controller.design.system_invariants import transmission_zeros
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant import Plant

__all__ = ["design_rd", "RD_PARAMS", "true_error_model_spr"]


def _squared_up_path(plant: Plant, coeffs: np.ndarray, r: int, paths: tuple[np.ndarray, ...],
                     squaring_lqr: str | bool, Q22: Any, R22: Any):
    """Step 5.4 / 6.4 (non-square plants only): ``B_s1`` of Lemma 5.1 / 6.10
    (:func:`square_up_rd`), :math:`\\bar B^1 = [B_r^1, B_{s1}]` and the transmission zeros
    of :math:`\\{A, [B_r, B_{s1}], C\\}`. Square plants: no pseudo-inputs.

    Returns ``(squaring record or None, B_s1, Bbar1, zeros)``.
    """
    A, Br, C = plant.A, plant.B, plant.C
    if plant.p > plant.m:
        sq = square_up_rd(A, Br, C, coeffs, r, lqr=squaring_lqr, Q22=Q22, R22=R22)
        B_s1 = sq.B_s1
    else:
        sq, B_s1 = None, np.zeros((plant.n, 0))
    Bbar1 = np.hstack([paths[0], B_s1])
    zeros = transmission_zeros(A, np.hstack([Br, B_s1]), C)
    return sq, B_s1, Bbar1, zeros


@dataclass(frozen=True, eq=False)
class _RdObserver:
    """Result of Step 5.5 / 6.5: the SPR pair, its certificate and how eps was chosen."""

    dvec: np.ndarray
    pieces: KypPieces
    S: np.ndarray
    Rinv: np.ndarray
    L: np.ndarray
    P: np.ndarray
    W: np.ndarray
    method: str
    cert: SPRCertificate
    eps: float
    rule: str
    e_min: float
    bound: float
    bound_info: dict


def _spr_candidate(A: np.ndarray, C: np.ndarray, Bbar1: np.ndarray, pc: KypPieces,
                   dvec: np.ndarray, shift: float, QI: Any, e: float):
    """(5.13)-(5.15) / (6.53)-(6.55) at ``eps = e`` (:func:`spr_pair`) with the certificate
    candidate of :func:`certificate_P` that has the largest normalised Lyapunov margin,
    checked by :func:`~vfa.controller.design.certificates.check_spr`.

    Returns ``(S, R^-1, L, P, W, method, certificate)``.
    """
    S, Rinv, L = spr_pair(A, Bbar1, C, e, shift, d=dvec)
    Acl = A - L @ C
    nA = max(np.linalg.norm(Acl, 2), 1e-300)

    def score(P_: np.ndarray) -> float | None:
        c = check_spr(A, L, C, Bbar1, S, P_)
        return -c.lyap_max_eig / (np.linalg.norm(P_, 2) * nA) if c.certified else None

    P, W, method = certificate_P(pc, e, QI, A, score=score)
    return S, Rinv, L, P, W, method, check_spr(A, L, C, Bbar1, S, P)


def _observer_step(plant: Plant, coeffs: np.ndarray, Bbar1: np.ndarray, B_s1: np.ndarray, *,
                   eps: float | None, shift: float, QI: Any, eps_margin: float, eps_rule: str,
                   output_scaling: Any, eps_bound_fn: Callable[..., Any] | None
                   ) -> _RdObserver:
    """Step 5.5 / 6.5: epsilon by (5.16) / (6.56) (``eps_bound_fn``) or the certificate
    search (:func:`choose_eps`), then the SPR pair ``S`` (5.13)/(6.53), ``L``
    (5.15)/(6.55) and its certificate ``P``.

    A certificate that exists (bounded-real test) but cannot be built or verified
    numerically at the first candidate (rounding in ``(A - LC)^T P + P (A - LC)`` at large
    eps, an ill-conditioned Riccati equation) moves eps further into the feasible set
    (x1.5 ... x100, recorded in ``rule``); the eps used is always one whose certificate was
    built and verified (:func:`choose_eps`).
    """
    A, Br, C = plant.A, plant.B, plant.C
    dvec = output_weights(C, Bbar1, output_scaling)
    pc = kyp_pieces(A, Bbar1, C, shift, d=dvec)
    Wfix = None if QI is None else lyapunov_PI(A, pc.M, pc.N, QI)

    built: dict[float, Any] = {}

    def build(e: float):
        if e not in built:
            built[e] = _spr_candidate(A, C, Bbar1, pc, dvec, shift, QI, e)
        return built[e]

    bound = math.inf
    bound_info: dict[str, Any] = {}
    if eps_bound_fn is not None:
        bound_info = eps_bound_fn(A=A, Br=Br, C=C, coeffs=coeffs, Bbar1=Bbar1, B_s1=B_s1,
                                  pieces=pc)
        bound = float(bound_info.get("eps_bar", math.inf))
    eps_used, rule, e_min = choose_eps(pc, eps, bound, lambda e: build(e)[-1], eps_margin, Wfix,
                                       rule=eps_rule)
    S, Rinv, L, P, W, method, cert = build(eps_used)
    return _RdObserver(dvec=dvec, pieces=pc, S=S, Rinv=Rinv, L=L, P=P, W=W, method=method,
                       cert=cert, eps=eps_used, rule=rule, e_min=e_min, bound=bound,
                       bound_info=bound_info)


def design_rd(plant: Plant, r: int, *, a: Any = None, Q: Any = 1.0, R: Any = 1.0,
              eps: float | None = None, shift: float = 0.0, QI: Any = None,
              eps_margin: float = 1.1, eps_rule: str = "bound", output_scaling: Any = None,
              squaring_lqr: str | bool = "auto", Q22: Any = 1.0, R22: Any = 1.0,
              eps_bound_fn: Callable[..., float] | None = None, name: str | None = None,
              check_assumptions: bool = True, margins: bool = False,
              **unknown: Any) -> RdDesign:
    """Design for a plant of uniform relative degree ``r`` (module docstring): Steps
    5.1, 5.3-5.5 (``r = 2``), 6.1, 6.3-6.5 (``r = 3``) and their chapter-7 analogues.

    Parameters
    ----------
    plant : Plant
        ``plant.B`` is the relative-degree-``r`` control path ``B_r``.
    r : int
        Relative degree (``>= 2``; ``r = 1`` is chapter 4, D1's ``rd1``).
    a : None, scalar or sequence
        Filter coefficients (:func:`filter_coefficients`).
    Q, R : scalar, diagonal or matrix
        LQR weights for ``K`` (not stated in the thesis for chapters 5-6; default I).
    eps : float, optional
        Fix epsilon (default: :func:`choose_eps`).
    shift : float
        :math:`\\bar A = A + shift I` inside ``R^-1`` (default 0 = thesis).
    QI : scalar, optional
        Use the closed-form ``P`` (4.34) with this ``Q_I`` (default: bounded-real ``P``).
    eps_margin : float
        Safety factor over the bound / the smallest certifiable eps.
    eps_rule : {"bound", "min_certified"}
        ``"bound"`` (default, the thesis): the bound (5.16)/(6.56) when usable, else the
        certificate search; ``"min_certified"``: always ``eps_margin`` x the smallest
        certifiable eps (:func:`choose_eps`).
    output_scaling : None, "rows" or sequence
        Output weights ``d`` (:func:`output_weights`): ``S = (C Bbar^1)^T D^2``; default
        ``None`` = the thesis' ``S = (C Bbar^1)^T``. Recorded as ``extras["output_weights"]``.
    squaring_lqr, Q22, R22
        Options of the Case II squaring-up (C.20).
    eps_bound_fn, name
        Set by ``design_rd2`` / ``design_rd3``: the thesis bound (5.16) / (6.56)
        (``f(**pieces) -> {"eps_bar": ...}``) and the record name (default ``f"rd{r}"``).
    check_assumptions, margins : bool
        Run Step 5.1 / 6.1 first; add the baseline input-loop margins of (C.48) with ``K``,
        ``L`` to ``extras`` (off by default: it dominates the design time).

    Any other keyword raises :class:`DesignError` (parameters: :data:`RD_PARAMS`).

    Examples
    --------
    >>> from vfa.controller.plants.vfa_plant import corrected_5_31
    >>> d = design_rd(corrected_5_31(), 2, a=0.2)
    >>> d.name, d.spr.certified, d.L.shape
    ('rd2', True, (10, 3))
    """
    if unknown:
        reject_unused(name or f"design_rd (r={r})", unknown, RD_PARAMS)
    r = int(r)
    if r < 2:
        raise DesignError("design_rd needs r >= 2 (use the rd1 design for r = 1)")
    if not eps_margin >= 1.0:
        raise DesignError(f"eps_margin must be >= 1, got {eps_margin}")
    # Step 5.1 / 6.1 (Step 5.2 / 6.2, the integral errors, is in the plant record)
    report = check_rd_assumptions(plant, r) if check_assumptions else AssumptionReport(())
    coeffs = filter_coefficients(a, r)                                    # (6.49)
    paths = input_paths(plant.A, plant.B, coeffs)                         # (7.2)
    sq, B_s1, Bbar1, zeros = _squared_up_path(plant, coeffs, r, paths,    # Step 5.4 / 6.4
                                              squaring_lqr, Q22, R22)
    K, _ = lqr_gain(plant.A, plant.B, weight_matrix(Q, plant.n, "Q"),     # Step 5.3 / 6.3
                    weight_matrix(R, plant.m, "R"))
    obs = _observer_step(plant, coeffs, Bbar1, B_s1, eps=eps, shift=shift, QI=QI,  # 5.5 / 6.5
                         eps_margin=eps_margin, eps_rule=eps_rule,
                         output_scaling=output_scaling, eps_bound_fn=eps_bound_fn)
    return _rd_record(plant, r, name, coeffs, K, paths, sq, B_s1, Bbar1, zeros, report, obs,
                      options={"Q": Q, "R": R, "eps": eps, "shift": shift, "QI": QI,
                               "eps_margin": eps_margin, "squaring_lqr": squaring_lqr,
                               "margins": margins, "eps_rule": eps_rule,
                               "output_scaling": output_scaling})


def _rd_record(plant: Plant, r: int, name: str | None, coeffs: np.ndarray, K: np.ndarray,
               paths: tuple[np.ndarray, ...], sq: SquaringUp | None, B_s1: np.ndarray,
               Bbar1: np.ndarray, zeros: np.ndarray, report: AssumptionReport,
               obs: _RdObserver, options: dict[str, Any]) -> RdDesign:
    """The frozen :class:`RdDesign` of :func:`design_rd` (``options``: its parameters as
    given), with the baseline input-loop margins (C.48) in ``extras`` when
    ``options["margins"]``."""
    o = options
    params = {"a": coeffs, "Q": weight_matrix(o["Q"], plant.n, "Q").diagonal(),
              "R": weight_matrix(o["R"], plant.m, "R").diagonal(), "eps": o["eps"],
              "shift": o["shift"], "QI": o["QI"], "eps_margin": o["eps_margin"],
              "squaring_lqr": o["squaring_lqr"], "margins": bool(o["margins"]),
              "eps_rule": o["eps_rule"],
              "output_scaling": o["output_scaling"] if o["output_scaling"] is None
              or isinstance(o["output_scaling"], str)
              else np.asarray(o["output_scaling"], dtype=float)}
    extras: dict[str, Any] = {"eps_bound_detail": obs.bound_info} if obs.bound_info else {}
    if o["output_scaling"] is not None:
        extras["output_weights"] = obs.dvec
    if o["margins"]:
        extras.update(input_loop_margins(observer_loop(plant.A, plant.B, plant.C, K, obs.L))
                      .to_summary())
    QI = o["QI"]
    return RdDesign(
        name=name or f"rd{r}", r=r, plant=plant, coeffs=coeffs, K=K, B_paths=paths,
        squaring=sq, B_s1=B_s1, Bbar1=Bbar1, S=obs.S, Cbar=obs.S @ plant.C, Rinv=obs.Rinv,
        L=obs.L, P=obs.P, W=obs.W, M=obs.pieces.M, N=obs.pieces.N, eps=obs.eps,
        eps_rule=obs.rule, eps_bound=obs.bound, eps_min_certified=obs.e_min,
        eps_margin=o["eps_margin"], shift=o["shift"],
        QI=None if QI is None else float(np.mean(QI)), p_method=obs.method, spr=obs.cert,
        zeros=zeros, assumptions=report, params=params, extras=extras,
    )


#: The parameters :func:`design_rd` accepts from a user (any ``r``; ``rd2`` / ``rd3`` add
#: their own): every keyword of its signature except ``r`` and the hooks ``eps_bound_fn``,
#: ``name`` that the rd2 / rd3 wrappers set.
RD_PARAMS: tuple[str, ...] = tuple(
    k for k, v in inspect.signature(design_rd).parameters.items()
    if v.kind is inspect.Parameter.KEYWORD_ONLY and k not in ("eps_bound_fn", "name"))



def true_error_model_spr(design: RdDesign, A_star: Any,
                         omegas: Any = None) -> dict[str, float]:
    """Measure the SPR property Lemma 6.6 (and its chapter-7 analogue) needs for a *true*
    plant: :math:`\\bar W^{1*}(s) = SC(sI - A^* + L^*C)^{-1}\\bar B^{1*}` with
    :math:`L^* = \\bar B^{1*}R^{-1}(\\varepsilon)S` (6.55)/(6.87) and
    :math:`\\bar B^{1*} = [\\pi^{r-1}(A^*)B_r, B_{s1}]` (6.69)/(7.2), with ``S``, ``R^-1``,
    ``B_s1`` of the design.

    The design certifies this for the nominal plant only when no bound function is given
    (``design_rd`` for ``r >= 4``, or whenever (6.56) is unusable: the smallest certifiable
    eps times a margin); the thesis takes :math:`\\varepsilon > \\bar\\varepsilon` of (6.56)
    so that it holds for every plant of the uncertainty class. A measurement on a frequency
    grid, not a certificate.

    Parameters
    ----------
    design : RdDesign
        The design (``design.plant.B`` is :math:`B_r`).
    A_star : array_like
        True state matrix, e.g. :math:`A + B_1\\Theta^{*T}`. :math:`\\Lambda^*` does not
        enter :math:`\\bar W^{1*}` (it multiplies the parameter errors in (6.78)).
    omegas : array_like, optional
        Frequencies in rad/s (default ``logspace(-3, 3, 2000)``).

    Returns
    -------
    dict
        ``max_re_eig`` (largest real part of :math:`A^* - L^*C`), ``min_herm`` (smallest
        eigenvalue of :math:`\\bar W^{1*} + \\bar W^{1*H}` on the grid), ``omega_min``
        (where) and ``spr`` (``max_re_eig < 0`` and ``min_herm > 0``).

    Examples
    --------
    >>> from vfa.controller.plants.plant_families import actuated_family
    >>> d = design_rd(actuated_family(2, seed=2), 3)
    >>> true_error_model_spr(d, d.plant.A)["spr"]
    True
    """
    P = design.plant
    A_s = np.asarray(A_star, dtype=float)
    w = np.logspace(-3, 3, 2000) if omegas is None else np.asarray(omegas, dtype=float)
    B1s = input_paths(A_s, P.B, design.coeffs)[0]
    Bbar = np.hstack([B1s, design.B_s1]) if design.B_s1.size else B1s
    Acl = A_s - Bbar @ design.Rinv @ design.S @ P.C
    Cb = design.S @ P.C
    eye = np.eye(P.n)
    herm = np.array([np.linalg.eigvalsh(G + G.conj().T).min() for G in
                     (Cb @ np.linalg.solve(1j * om * eye - Acl, Bbar) for om in w)])
    k = int(np.argmin(herm))
    mx = float(np.max(np.linalg.eigvals(Acl).real))
    return {"max_re_eig": mx, "min_herm": float(herm[k]), "omega_min": float(w[k]),
            "spr": bool(mx < 0 and herm[k] > 0)}
