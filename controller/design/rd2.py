"""Relative degree two design (chapter 5): Lemma 5.1, (5.12)-(5.16) and the run-time data.

The design is :func:`~vfa.controller.design.rd_general.design_rd` with ``r = 2``:

- :math:`B_2^1 = A B_2 a_1^1 + B_2 a_1^0`, :math:`B_2^2 = B_2 a_1^1` (5.12), (5.21);
  defaults :math:`a_1^1 = 0.2`, :math:`a_1^0 = 1` (Section 5.4), settable (``a``);
- :math:`\\bar B_2^1 = [B_2^1, B_{s1}]` with ``B_s1`` from Lemma 5.1;
- :math:`S = (C\\bar B_2^1)^T`, :math:`R^{-1}` (5.14), :math:`L = \\bar B_2^1 R^{-1} S`
  (5.15); ``S_2`` = first ``m`` rows of ``S`` (partition before (5.25));
- epsilon: the bound (5.16) (:func:`bound_5_16`) if usable, else the smallest certified
  eps (``eps_rule``). On the corrected (5.31) the bound evaluates to ~1e26 (unusable).

Reading of (5.16) (the printed formula is ambiguous; all choices are recorded):
:math:`a = a_1^1/a_1^0`; :math:`P_I` solves :math:`P_I N^1 A M + (N^1 A M)^T P_I = -I`
with :math:`N^1` of :math:`\\bar B_2^1`; :math:`\\bar{\\mathfrak B} = [\\bar B_2, A\\bar B_2]`,
:math:`\\bar{\\mathfrak C} = [C; CA]` (square ``2p x 2p`` product, with the squared-up
:math:`\\bar B_2 = [B_2, B_{s1}]`), :math:`\\bar{\\mathfrak M} = null(\\bar{\\mathfrak C})`,
:math:`R_{max} = \\|(\\bar{\\mathfrak C}\\bar{\\mathfrak B})^{-1}\\bar{\\mathfrak C}A\\bar B_2\\|`;
``H_max`` uses ``Psi_bar_max`` =
:math:`\\Psi_{max}\\|[\\bar{\\mathfrak B}\\;\\bar{\\mathfrak M}]\\|` (defined in the text
next to (5.16) but the printed formula writes :math:`\\Psi_{max}`; that variant is
reported as ``eps_bar_printed_psi``; the default reading gives ~2e26 on (5.31)),
and :math:`\\|\\bar C A \\bar M\\|` is read with ``M = null(C)``.

Run-time law (5.5)-(5.11), (5.25): everything is in :meth:`Rd2Design.to_dict`:
``K`` (``u_bl = -K x_m``), ``L``, ``S``, ``S_m`` (= ``S_2``), ``Rinv`` (``e_sy = R^-1 S
e_y``), ``B_paths`` (``B_2^1, B_2^2``), ``coeffs`` (``a_1^1, a_1^0``), the filters of
(5.11) (``filters``), the plant ``A, B (=B_2), C, Bz, Cz, Dz``, and the dimensions of the
adaptive parameters (``Omega``: ``(m + 2n) x m``, ``psi_2^1``: ``p x m``; (5.8), (5.9)).
The CRM (5.9) prints ":math:`B_2 z_{cmd}`": it is :math:`B_z z_{cmd}` (typo).

Examples
--------
>>> from vfa.controller.plants.vfa_plant import corrected_5_31
>>> d = design_rd2(corrected_5_31())
>>> d.spr.certified, d.eps_rule, d.extras["eps_bound_detail"]["eps_bar"] > 1e20
(True, 'certificate-search', True)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from vfa.controller.design.filters import rd_filters
from vfa.controller.design.options import reject_unused
from vfa.controller.design.rd_eps import eps_bound_terms, spectral_norm
from vfa.controller.design.rd_general import RD_PARAMS, design_rd
from vfa.controller.design.rd_record import RdDesign
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant import Plant
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = ["bound_5_16", "design_rd2", "DEFAULTS_RD2"]

#: Section 5.4 values (eps = 100 printed there is *not* the default: see the module doc).
DEFAULTS_RD2 = {"a": 0.2, "Lambda_max": 2.0, "Psi_max": 30.0}




def bound_5_16(*, A: Any, Br: Any, C: Any, coeffs: Any, Bbar1: Any, B_s1: Any, pieces: Any,
               Psi_max: float = 30.0, **_: Any) -> dict[str, float]:
    """The lower bound :math:`\\bar\\varepsilon` of (5.16) (reading in the module doc).

    Returns a dict with ``eps1, eps2, H_max, R_max, P_I_norm, Psi_bar_max, eps_bar``
    (``eps_bar = max(eps1, eps2)``, ``H_max`` with ``Psi_bar_max``) and
    ``eps_bar_printed_psi`` (``H_max`` with ``Psi_max`` as printed); ``inf`` where a matrix
    is singular.
    """
    A = np.asarray(A, dtype=float)
    Br = np.asarray(Br, dtype=float)
    C = np.asarray(C, dtype=float)
    B1 = np.asarray(Bbar1, dtype=float)
    a11, a10 = float(coeffs[0]), float(coeffs[1])
    a = a11 / a10
    n = A.shape[0]
    Cbar, M, N = pieces.Cbar, pieces.M, pieces.N
    CB, CBi, Y, eps1, PI = eps_bound_terms(A, B1, pieces)
    nPI = spectral_norm(PI)
    Bb2 = np.hstack([Br, np.asarray(B_s1, dtype=float)])
    frakB = np.hstack([Bb2, A @ Bb2])
    frakC = np.vstack([C, C @ A])
    out: dict[str, float] = {"eps1": eps1, "P_I_norm": nPI}
    try:
        if frakC.shape[0] != frakB.shape[1] or frakC.shape[0] > n:
            raise np.linalg.LinAlgError("frak C frak B not square")
        CfBf = frakC @ frakB
        R_max = spectral_norm(np.linalg.solve(CfBf, frakC @ A @ Bb2))
        frakM = sla.null_space(frakC)
        Psibar = Psi_max * spectral_norm(np.hstack([frakB, frakM]))
    except np.linalg.LinAlgError:
        out.update(R_max=math.inf, Psi_bar_max=math.inf, H_max=math.inf, eps2=math.inf,
                   eps_bar=math.inf, eps_bar_printed_psi=math.inf)
        return out
    NAB = spectral_norm(N @ A @ B1)
    CAM = spectral_norm(Cbar @ A @ M)
    CAB = spectral_norm(Y)
    CBi2 = CBi @ CBi

    def eps2_for(psi_h: float) -> tuple[float, float]:
        H = (1.0 + 2.0 * psi_h * nPI) * nPI * (NAB + (1.0 + a + a * R_max) * psi_h) + CAM
        e2 = float(np.max(np.linalg.eigvalsh(CBi2 * (a**2 * CAB**2 * Psi_max**2 + H**2))))
        return H, e2

    H, e2 = eps2_for(Psibar)
    _, e2p = eps2_for(Psi_max)
    out.update(R_max=R_max, Psi_bar_max=Psibar, H_max=H, eps2=e2, eps_bar=max(eps1, e2),
               eps_bar_printed_psi=max(eps1, e2p))
    return out


def design_rd2(plant: Plant, *, a: Any = None, Lambda_max: float = 2.0, Psi_max: float = 30.0,
               **params: Any) -> RdDesign:
    """Relative-degree-two design (Steps 5.3-5.5) on ``plant`` (``plant.B`` = ``B_2``).

    Parameters
    ----------
    plant : Plant
        Uniform relative degree two (Assumption 5.3).
    a : None, scalar or pair
        ``a_1^1`` (with ``a_1^0 = 1``) or ``(a_1^1, a_1^0)``; default ``0.2``.
    Lambda_max, Psi_max : float
        Bounds of Assumptions 5.6-5.7 (default 2 and 30, Section 5.4); ``Psi_max``
        enters (5.16).
    **params
        ``Q, R, eps, shift, QI, eps_margin, eps_rule, output_scaling, squaring_lqr, Q22,
        R22, check_assumptions, margins`` of :func:`~vfa.controller.design.rd_general.design_rd`
        (:data:`~vfa.controller.design.rd_general.RD_PARAMS`); any other keyword raises
        :class:`DesignError` naming it.

    Returns
    -------
    RdDesign
        ``name = "rd2"``; ``extras`` holds the bound detail, ``S2``, the filters and the
        parameter dimensions.
    """
    unknown = [k for k in params if k not in RD_PARAMS]
    if unknown:
        reject_unused("rd2", unknown)
    if not (Psi_max > 0 and Lambda_max > 0):
        raise DesignError("Psi_max and Lambda_max must be positive")

    def bound(**kw: Any) -> dict[str, float]:
        return bound_5_16(Psi_max=Psi_max, **kw)

    d = design_rd(plant, 2, a=a, eps_bound_fn=bound, name="rd2", **params)
    n, m, p = plant.n, plant.m, plant.p
    filt = rd_filters(d.coeffs)
    return d.with_extras(
        S2=d.S_m,
        a11=float(d.coeffs[0]),
        a10=float(d.coeffs[1]),
        B21=d.B_paths[0],
        B22=d.B_paths[1],
        Lambda_max=Lambda_max,
        Psi_max=Psi_max,
        filters={"u_bl_bar (5.11)": filt["u_bl"].to_dict(),
                 "x_m_bar, e_sy_bar (5.11)": filt["w[1]"].to_dict()},
        dims={"x_m": n, "xi_bar": m + 2 * n, "Omega": [m + 2 * n, m], "psi_2^1": [p, m],
              "e_sy": p, "u_bl_bar": m, "x_m_bar": n, "e_sy_bar": p},
    )
