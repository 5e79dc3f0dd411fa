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
and returns a frozen :class:`~vfa.controller.design.rd1_record.RD1Design`: Step 4.1
(:func:`~vfa.controller.design.assumptions.check_rd1_assumptions`), Step 4.3 (LQR,
:func:`~vfa.controller.design.lqr.design_lqr`), Step 4.4 (squaring-up, Lemma 4.2), Step 4.5
(the nominal pair, :mod:`vfa.controller.design.spr_nominal`) and Step 4.6 (``rho``,
``L_rho``, :mod:`vfa.controller.design.spr_robust`).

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

from dataclasses import replace
from typing import Any

import numpy as np
from vfa.controller.design.assumptions import check_rd1_assumptions
from vfa.controller.design.lqr import LQRDesign, design_lqr
from vfa.controller.design.options import reject_unused
from vfa.controller.design.rd1_record import RD1Design
from vfa.controller.design.spr_blocks import (
    EpsBound,
    ZeroDynamicsLyapunov,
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
from vfa.controller.design.spr_nominal import ClosedFormNeverVerifies, NominalDesign, nominal_step
from vfa.controller.design.spr_robust import rho_step, robust_step
from vfa.controller.design.squaring_up import SquaringUp, square_up
from vfa.controller.design.system_invariants import transmission_zeros
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant import Plant, from_jsonable_float

#: The building blocks of :mod:`vfa.controller.design.spr_blocks` (this module gathers them)
#: and the design.
__all__ = [
    "EpsBound",
    "ZeroDynamicsLyapunov",
    "eps_bound",
    "h_4_23",
    "kyp_P",
    "lyapunov_PI",
    "mixing_matrix",
    "null_pair",
    "psi_max",
    "q_tilde",
    "qi_minimising_eps_bound",
    "rho_star",
    "rinv_4_21",
    "design_spr",
]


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
        z = transmission_zeros(A, B, C)
        sq = SquaringUp("none", B, np.zeros((n, 0)), B.copy(), np.zeros((p, 0)), z, z, False,
                        np.zeros(0))
    if sq.case == "I":
        raise DesignError("rd1 SPR design needs Case II squaring-up (pseudo-inputs of relative "
                          "degree one, Lemma 4.2); Case I adds feedthrough")
    return sq


def _rd1_record(plant: Plant, lq: LQRDesign, sq: SquaringUp, nom: NominalDesign,
                rho_out: tuple, robust: tuple, notes: list[str],
                opts: dict[str, Any]) -> RD1Design:
    """The frozen :class:`~vfa.controller.design.rd1_record.RD1Design` of :func:`design_spr`
    (``rho_out``: :func:`~vfa.controller.design.spr_robust.rho_step`, ``robust``:
    :func:`~vfa.controller.design.spr_robust.robust_step`, ``opts``: the options as given)."""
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


def _fallback_min_certified(plant: Plant, exc: ClosedFormNeverVerifies,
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
        nom = nominal_step(plant, sq, eps=eps, mu=mu, shift=shift, pshift=pshift, QI=QI,
                            S_variant=S_variant, eps_rule=eps_rule, eps_factor=eps_factor,
                            output_scaling=output_scaling, notes=notes)
    except ClosedFormNeverVerifies as exc:
        return _fallback_min_certified(plant, exc, opts)
    rho_out = rho_step(nom, plant.C, rho, rho_factor, Psi_max, Lambda_max, Theta_max,  # 4.6
                        l_phi, notes)
    robust = robust_step(plant, lq, nom, rho_out[0], margins)
    return _rd1_record(plant, lq, sq, nom, rho_out, robust, notes,
                       {**opts, "eps_rule": eps_rule})
