"""Step 4.6 of the relative-degree-one SPR/LTR design: robustness to the uncertainty.

``Q~`` (4.30) with the ``Q_I`` that the certificate's ``P_I`` solves in (4.24),
:math:`\\Psi^*_{max}` by (4.27), :math:`\\rho^*` by (4.29) and ``rho`` (default
``rho_factor`` x rho*, or 0 without uncertainty bounds) (:func:`rho_step`); then
``L_rho = L + rho Bbar S`` (4.28), its certificates (nominal and, when the plant carries
``Theta*``, ``A + B Lambda* Theta*^T``, Corollary 4.1) and the baseline input-loop margins
with ``L_rho`` (C.48) (:func:`robust_step`).

Examples
--------
>>> from vfa.controller.design.spr import design_spr
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
>>> d = design_spr(thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10, eps=10,
...                shift=0.2, pshift=0.0, QI=80, rho=5, margins=False)
>>> bool(np.allclose(d.L_rho, d.L + 5 * d.Bbar @ d.S))
True
"""

from __future__ import annotations

from typing import Any

import numpy as np
from vfa.controller.analysis.loop_gain import observer_loop
from vfa.controller.analysis.margins import input_loop_margins
from vfa.controller.design.certificates import check_spr
from vfa.controller.design.lqr import LQRDesign
from vfa.controller.design.spr_blocks import psi_max, q_tilde, rho_star
from vfa.controller.design.spr_nominal import NominalDesign
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant import Plant

__all__ = ["rho_step", "robust_step"]


def _q_tilde_step(nom: NominalDesign) -> np.ndarray:
    """(4.30) ``Q~`` with the ``Q_I`` that the certificate's ``P_I`` solves in (4.24)
    (the given / bound-minimising ``Q_I`` for the closed form (4.34))."""
    pair = nom.pair
    if pair.general:   # Q_I of (4.24) that this P_I solves (for (4.30) only)
        Zp = pair.N @ (pair.A + pair.pshift * np.eye(pair.A.shape[0])) @ pair.M
        QI_used: Any = -(nom.PI @ Zp + Zp.T @ nom.PI)
    else:
        QI_used = pair.QI
    return q_tilde(pair.Bbar, pair.Cbar, pair.N, nom.H, nom.Rinv, nom.eps, QI_used)   # (4.30)


def rho_step(nom: NominalDesign, C, rho: float | None, rho_factor: float,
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


def robust_step(plant: Plant, lq: LQRDesign, nom: NominalDesign, rho: float, margins: bool):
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
        mg = input_loop_margins(observer_loop(A, B, C, lq.K, L_rho))
    return L_rho, cert, cert_unc, mg
