"""Relative degree three design (chapter 6): Lemma 6.10, (6.53)-(6.60), (6.80)-(6.87).

The design is :func:`~vfa.controller.design.rd_general.design_rd` with ``r = 3``:

- :math:`\\pi_2^2(s) = a_2^2 s^2 + a_2^1 s + a_2^0` (6.49), default :math:`(s+1)^2`
  (``a = 1``: :math:`a_2^2 = 1, a_2^1 = 2, a_2^0 = 1`, Section 6.4);
- :math:`B_3^1 = A^2 B_3 a_2^2 + A B_3 a_2^1 + B_3 a_2^0`, :math:`B_3^2 = A B_3 a_2^2 +
  B_3 a_2^1`, :math:`B_3^3 = B_3 a_2^2` (6.60); :math:`F_3^2 = B_3^2 s + B_3 a_2^0`,
  :math:`F_3^3 = B_3 \\pi_2^2(s)` (6.59);
- squaring-up (Lemma 6.10) and the **consistent** :math:`\\bar B_3^1 = [B_3^1, B_{s1}]`
  (pseudo-input of relative degree one, as Lemma 6.10 gives it). The printed (6.87)
  :math:`\\bar B_3^1 = \\pi_2^2(A)\\,[B_3, B_{s1}]` sends the pseudo-input through
  :math:`\\pi_2^2(A)` as well (then :math:`C\\bar B_3^1` mixes :math:`C A^2 B_{s1}` into the
  pseudo column and its zeros are not those of Lemma 6.10);
- :math:`S = (C\\bar B_3^1)^T` (6.53)/(6.87), ``R^-1`` (6.54), :math:`L = \\bar B_3^1 R^{-1}
  S` (6.55)/(6.87); ``S_3`` = first ``m`` rows of ``S`` (6.88);
- epsilon: (6.56) (:func:`bound_6_56`) if usable, else the smallest certified eps;
- high-order tuner (6.80)-(6.82) (:func:`~vfa.controller.design.filters.high_order_tuner`) and
  the gains (6.84) :math:`\\mu_\\xi, \\mu_\\nu` (:func:`tuner_gains`), with
  :math:`\\lambda_Q` the smallest eigenvalue of the certificate's
  :math:`Q = -[(A-LC)^T P + P(A-LC)]` ((6.85) is that ``Q`` for the thesis' closed-form
  ``P``), :math:`P_H A_H + A_H^T P_H = -I` and the adaptation gain ``gamma``.

Reading of (6.56) for the non-square plant: :math:`\\mathfrak B = [\\bar B_3, A\\bar B_3,
A^2\\bar B_3]`, :math:`\\mathfrak C = [C; CA; CA^2]` (square ``3p x 3p``),
:math:`R_{max} = \\|(\\mathfrak C\\mathfrak B)^{-1}\\mathfrak C A^2\\bar B_3\\|`,
:math:`\\bar\\Psi_{max} = \\Psi_{max}\\|[\\mathfrak B\\;\\mathfrak M]\\|`, ``P_I`` with ``Q_I = I``
and :math:`N^1` of :math:`\\bar B_3^1`.

Run-time law (6.50)-(6.66), (6.80)-(6.86), (6.92): :meth:`RdDesign.to_dict` of the
record holds ``K, L, S, S_m (= S_3), Rinv`` (``e_sy = R^-1 S e_y``), ``B_paths``
(``B_3^1, B_3^2, B_3^3``), ``F3`` (coefficients of ``F_3^2, F_3^3`` for ``B_3`` and for
the squared-up ``Bbar_3 = [B_3, B_s1]``, which F_L uses in the non-square case, Section
6.3.4), the filters (6.61)/(6.62)/(6.66), the tuner ``A_H, B_H, C_H, C_H1, C_H2, D_H2``,
``mu_xi, mu_nu, delta_xi, delta_nu``, and the dimensions (``xi_bar``: ``m + 3n``,
``v_bar``: ``3m``; (6.79)). ``sigma`` of (6.92) is a run-time parameter.

Examples
--------
>>> from vfa.controller.plants.vfa_plant import corrected_6_89
>>> d = design_rd3(corrected_6_89())
>>> d.spr.certified, d.extras["dims"]["v_bar"], d.eps_rule
(True, 6, 'certificate-search')
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from vfa.controller.design.filters import high_order_tuner, rd_filters
from vfa.controller.design.options import reject_unused
from vfa.controller.design.rd_eps import eps_bound_terms, spectral_norm
from vfa.controller.design.rd_general import RD_PARAMS, design_rd
from vfa.controller.design.rd_operators import f_operator
from vfa.controller.design.rd_record import RdDesign
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant import Plant, to_jsonable
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = ["bound_6_56", "tuner_gains", "tuner_step", "design_rd3", "DEFAULTS_RD3"]

#: Section 6.4 values (eps = 10 printed there is *not* the default: see the module doc).
DEFAULTS_RD3 = {"a": 1.0, "Lambda_max": 2.0, "Psi_max": 30.0, "gamma": 1.0}




def bound_6_56(*, A: Any, Br: Any, C: Any, coeffs: Any, Bbar1: Any, B_s1: Any, pieces: Any,
               Psi_max: float = 30.0, **_: Any) -> dict[str, float]:
    """The lower bound :math:`\\bar\\varepsilon` of (6.56) (reading in the module doc).

    Returns ``eps1, eps2, H_max, R_max, P_I_norm, Psi_bar_max, eps_bar``.
    """
    A = np.asarray(A, dtype=float)
    Br = np.asarray(Br, dtype=float)
    C = np.asarray(C, dtype=float)
    B1 = np.asarray(Bbar1, dtype=float)
    a22, a21 = float(coeffs[0]), float(coeffs[1])
    n = A.shape[0]
    Cbar, M, N = pieces.Cbar, pieces.M, pieces.N
    CB, CBi, Y, eps1, PI = eps_bound_terms(A, B1, pieces)
    nPI = spectral_norm(PI)
    Bb3 = np.hstack([Br, np.asarray(B_s1, dtype=float)])
    frakB = np.hstack([Bb3, A @ Bb3, A @ A @ Bb3])
    frakC = np.vstack([C, C @ A, C @ A @ A])
    out: dict[str, float] = {"eps1": eps1, "P_I_norm": nPI}
    try:
        if frakC.shape[0] != frakB.shape[1] or frakC.shape[0] > n:
            raise np.linalg.LinAlgError("frak C frak B not square")
        R_max = spectral_norm(np.linalg.solve(frakC @ frakB, frakC @ A @ A @ Bb3))
        Psibar = Psi_max * spectral_norm(np.hstack([frakB, sla.null_space(frakC)]))
    except np.linalg.LinAlgError:
        out.update(R_max=math.inf, Psi_bar_max=math.inf, H_max=math.inf, eps2=math.inf,
                   eps_bar=math.inf)
        return out
    nCB = spectral_norm(CB)
    H = ((1.0 + 2.0 * Psibar * nPI) * nPI
         * (spectral_norm(N @ A @ B1) + a22 * Psibar**2 * R_max + a21 * Psibar * R_max)
         + spectral_norm(Cbar @ A @ M) + nCB * Psibar)
    e2 = float(np.max(np.linalg.eigvalsh(CBi @ CBi * (2.0 * nCB**2 * (Psibar + R_max) + H**2))))
    out.update(R_max=R_max, Psi_bar_max=Psibar, H_max=H, eps2=e2, eps_bar=max(eps1, e2))
    return out


def tuner_gains(tuner: dict[str, np.ndarray], S: np.ndarray, C: np.ndarray, n: int, m: int,
                lambda_Q: float, Lambda_max: float, gamma: float, r: int = 3
                ) -> dict[str, float]:
    """(6.84): ``delta_xi, mu_xi, delta_nu, mu_nu`` (``inf`` when ``lambda_Q <= 0``).

    ``r = 3`` is (6.84) as printed: the factors ``m + 3n`` and ``3m`` are the dimensions of
    the regressors ``xi_bar`` and ``nu`` of (6.86). For ``r >= 4`` the thesis omits the
    stability analysis ("highly similar to Lemma 6.2", Section 7.1), so no (6.84) is
    printed; ours (a choice, not the thesis') is the same expression with the dimensions of
    the chapter-7 regressors, ``m + r n`` and ``r m``, and the order-``(r - 1)`` tuner's
    ``A_H, B_H, C_H`` - the only (6.84) that reduces to the printed one at ``r = 3``.

    Examples
    --------
    >>> from vfa.controller.design.filters import high_order_tuner
    >>> t = high_order_tuner([1.0, 2.0, 1.0], 1)
    >>> g = tuner_gains(t, np.eye(1), np.ones((1, 1)), 1, 1, 1.0, 1.0, 1.0)
    >>> round(g["delta_xi"], 4) == round(g["delta_nu"], 4)
    True
    """
    A_H, B_H, C_H = tuner["A_H"], tuner["B_H"], tuner["C_H"]
    P_H = sla.solve_continuous_lyapunov(A_H.T, -np.eye(A_H.shape[0]))
    k = spectral_norm(P_H @ np.linalg.solve(A_H, B_H))
    nC, nSC = spectral_norm(C_H), spectral_norm(S @ C)
    d_xi = nC * Lambda_max / (gamma * k)
    d_nu = nC / (gamma * k)
    if not lambda_Q > 0:
        mu_xi = mu_nu = math.inf
    else:
        mu_xi = 4.0 * (m + r * n) * nSC**2 * nC**2 / (n * lambda_Q * d_xi)
        mu_nu = 4.0 * r * m * nSC**2 * nC**2 / (n * lambda_Q * d_nu)
    return {"delta_xi": d_xi, "mu_xi": mu_xi, "delta_nu": d_nu, "mu_nu": mu_nu,
            "lambda_Q": lambda_Q, "P_H_norm": spectral_norm(P_H)}


def tuner_step(d: RdDesign, Lambda_max: float, gamma: float, mu_xi: float | None,
                mu_nu: float | None) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Step 6.6: the high-order tuner (6.80)-(6.82) and its gains (6.84), with
    ``lambda_Q`` the smallest eigenvalue of the certificate's
    ``Q = -[(A - LC)^T P + P (A - LC)]`` (6.85); ``mu_xi`` / ``mu_nu`` override (6.84)
    (``mu_rule = "given"``). Returns ``(tuner, gains)``."""
    plant = d.plant
    Acl = plant.A - d.L @ plant.C
    Qc = -(Acl.T @ d.P + d.P @ Acl)
    lam_Q = float(np.min(np.linalg.eigvalsh(0.5 * (Qc + Qc.T))))
    tuner = high_order_tuner(d.coeffs, plant.m)
    r = len(d.coeffs)
    gains: dict[str, Any] = tuner_gains(tuner, d.S, plant.C, plant.n, plant.m, lam_Q,
                                        Lambda_max, gamma, r=r)
    gains["mu_rule"] = "(6.84)" if r == 3 else f"(6.84) extended to r = {r} (tuner_gains)"
    if mu_xi is not None or mu_nu is not None:
        for k, v in (("mu_xi", mu_xi), ("mu_nu", mu_nu)):
            if v is not None:
                if not v >= 0:
                    raise DesignError(f"{k} must be >= 0, got {v}")
                gains[k] = float(v)
        gains["mu_rule"] = "given"
    return tuner, gains


def design_rd3(plant: Plant, *, a: Any = None, Lambda_max: float = 2.0, Psi_max: float = 30.0,
               gamma: float = 1.0, mu_xi: float | None = None, mu_nu: float | None = None,
               **params: Any) -> RdDesign:
    """Relative-degree-three design (Steps 6.3-6.6) on ``plant`` (``plant.B`` = ``B_3``).

    Parameters
    ----------
    plant : Plant
        Uniform relative degree three (Assumption 6.3).
    a : None, scalar or triple
        :math:`(a s + 1)^2` or ``(a_2^2, a_2^1, a_2^0)``; default ``(1, 2, 1)``.
    Lambda_max, Psi_max : float
        Bounds (Assumptions 6.6-6.7; default 2 and 30, Section 6.4).
    gamma : float
        Adaptation gain ``Gamma = gamma I`` of (6.86), enters (6.84).
    mu_xi, mu_nu : float, optional
        Override the varying-gain coefficients of (6.83) (default: (6.84); recorded as
        ``mu_rule``).
    **params
        ``Q, R, eps, shift, QI, eps_margin, eps_rule, output_scaling, squaring_lqr, Q22,
        R22, check_assumptions, margins`` of :func:`~vfa.controller.design.rd_general.design_rd`
        (:data:`~vfa.controller.design.rd_general.RD_PARAMS`); any other keyword raises
        :class:`DesignError` naming it.
    """
    unknown = [k for k in params if k not in RD_PARAMS]
    if unknown:
        reject_unused("rd3", unknown)
    if not (Psi_max > 0 and Lambda_max > 0 and gamma > 0):
        raise DesignError("Psi_max, Lambda_max and gamma must be positive")

    def bound(**kw: Any) -> dict[str, float]:
        return bound_6_56(Psi_max=Psi_max, **kw)

    d = design_rd(plant, 3, a=a, eps_bound_fn=bound, name="rd3", **params)  # Steps 6.1-6.5
    n, m, p = plant.n, plant.m, plant.p
    A, B3 = plant.A, plant.B
    tuner, gains = tuner_step(d, Lambda_max, gamma, mu_xi, mu_nu)             # Step 6.6
    Bb3 = np.hstack([B3, d.B_s1])
    F3 = {f"F_3^{i}": list(f_operator(A, B3, d.coeffs, i)) for i in (2, 3)}
    F3bar = {f"Fbar_3^{i}": list(f_operator(A, Bb3, d.coeffs, i)) for i in (2, 3)}
    filt = rd_filters(d.coeffs)
    tuner_out = {k: v for k, v in tuner.items() if k.isupper() or "_H" in k}
    return d.with_extras(
        S3=d.S_m,
        a22=float(d.coeffs[0]),
        a21=float(d.coeffs[1]),
        a20=float(d.coeffs[2]),
        B31=d.B_paths[0],
        B32=d.B_paths[1],
        B33=d.B_paths[2],
        Bbar3=Bb3,
        F3=to_jsonable(F3),
        F3bar=to_jsonable(F3bar),
        Lambda_max=Lambda_max,
        Psi_max=Psi_max,
        gamma=gamma,
        tuner=to_jsonable(tuner_out),
        **gains,
        filters={"u_bl_bar^[2] (6.66)": filt["u_bl"].to_dict(),
                 "[1] filter pi^1/pi^2 (6.61), (6.66)": filt["w[1]"].to_dict(),
                 "[2] filter pi^0/pi^2 (6.61), (6.66)": filt["w[2]"].to_dict()},
        dims={"x_m": n, "xi_bar": m + 3 * n, "v_bar": 3 * m, "Omega": [m + 3 * n, m],
              "Phi": [3 * m, m], "X_Omega": [2 * m, m + 3 * n], "X_Phi": [2 * m, 3 * m],
              "e_sy": p},
    )
