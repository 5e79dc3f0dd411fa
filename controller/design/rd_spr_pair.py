"""Squaring-up and the SPR pair of the relative-degree-``r`` design (Steps 5.4-5.5 / 6.4-6.5).

- squaring-up (Lemma 5.1 / 6.10, :func:`square_up_rd`): Case II of Lemma 4.2
  (:func:`~vfa.controller.design.squaring_up.square_up_case2`) applied to
  :math:`\\{A, B_r^1, C\\}`. Since :math:`C(sI-A)^{-1}B_r^1 = \\pi_{r-1}^{r-1}(s)\\,
  C(sI-A)^{-1}B_r` (``C A^k B_r = 0``, ``k < r-1``), the zeros of :math:`\\{A, [B_r^1,
  B_{s1}], C\\}` are those of :math:`\\{A, [B_r, B_{s1}], C\\}` plus ``m`` copies of the
  roots of :math:`\\pi_{r-1}^{r-1}` (Proposition 3.1), so the result has exactly the
  properties of Lemma 5.1 / 6.10 (stable zeros, relative degrees ``(r, .., r, 1, .., 1)``) -
  verified;
- :math:`\\bar B^1 = [B_r^1, B_{s1}]` (the *consistent* construction: the pseudo-input has
  relative degree one; (6.87) sends it through :math:`\\pi(A)` as well, see NOTES.md),
  :math:`S = (C \\bar B^1)^T` (5.13)/(6.53) (with output weights ``d``:
  :math:`(C\\bar B^1)^T D^2`, :func:`output_weights`, :func:`mixing_weighted`),
  :math:`\\bar C = S C`, :math:`R^{-1} = (\\bar C\\bar B^1)^{-1}[\\bar C \\bar A \\bar B^1 +
  (\\cdot)^T](\\bar C\\bar B^1)^{-1} + \\varepsilon I` (5.14)/(6.54), :math:`\\bar A = A +
  shift\\,I` (``shift = 0``: the thesis' :math:`\\bar A = A`), :math:`L = \\bar B^1 R^{-1} S`
  (5.15)/(6.55) (:func:`spr_pair`).

Examples
--------
>>> S, Rinv, L = spr_pair(-np.eye(2), np.eye(2), np.eye(2), 1.0)
>>> L.tolist()
[[-1.0, 0.0], [0.0, -1.0]]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from vfa.controller.design.rd_assumptions import assumption_labels
from vfa.controller.design.rd_operators import input_paths
from vfa.controller.design.spr_blocks import mixing_matrix, rinv_4_21
from vfa.controller.design.squaring_up import SquaringUp, square_up_case2
from vfa.controller.design.system_invariants import input_relative_degree, transmission_zeros
from vfa.controller.errors import AssumptionError, DesignError

__all__ = ["square_up_rd", "output_weights", "mixing_weighted", "spr_pair"]


def square_up_rd(A: Any, Br: Any, C: Any, coeffs: Sequence[float], r: int,
                 **options: Any) -> SquaringUp:
    """Lemma 5.1 / 6.10: ``B_s1`` such that {A, [B_r, B_s1], C} has stable transmission
    zeros and input relative degrees ``(r, ..., r, 1, ..., 1)``.

    Built by Case II of Lemma 4.2 on {A, B_r^1, C} (module docstring); the returned
    record's ``Bbar`` is :math:`\\bar B^1 = [B_r^1, B_{s1}]` and ``zeros`` its zeros.
    The properties of the lemma are verified on {A, [B_r, B_s1], C}.

    Examples
    --------
    >>> from vfa.controller.design.rd_operators import filter_coefficients
    >>> from vfa.controller.plants.vfa_plant import corrected_5_31
    >>> P = corrected_5_31(); c = filter_coefficients(None, 2)
    >>> sq = square_up_rd(P.A, P.B, P.C, c, 2)
    >>> sq.Bbar.shape
    (10, 3)
    """
    A = np.asarray(A, dtype=float)
    Br = np.asarray(Br, dtype=float)
    C = np.asarray(C, dtype=float)
    lab_z = assumption_labels(r)[1]
    B1 = input_paths(A, Br, coeffs)[0]
    try:
        sq = square_up_case2(A, B1, C, **options)
    except AssumptionError as exc:
        raise AssumptionError(lab_z, exc.detail, exc.value) from None
    rd = input_relative_degree(A, np.hstack([Br, sq.B_s1]), C)
    m = Br.shape[1]
    if any(x != r for x in rd[:m]) or any(x != 1 for x in rd[m:]):
        raise DesignError(f"squaring-up gave input relative degrees {rd}, "
                          f"expected ({r},..,{r},1,..,1)")
    z = transmission_zeros(A, np.hstack([Br, sq.B_s1]), C)
    if z.size and not np.all(z.real < 0):
        raise DesignError("squaring-up: {A, [B_r, B_s1], C} has unstable transmission zeros")
    return sq


def output_weights(C: Any, Bbar1: Any, rule: Any = None) -> np.ndarray:
    """Output normalisation ``d`` (``p`` positive numbers) of the SPR design.

    The design is carried out for the scaled output :math:`y_s = D y`, ``D = diag(d)``
    (a choice of output units; the thesis' units are ft/s^2 for ``A_z``, which makes
    :math:`C\\bar B^1` badly scaled). In the original units this gives
    :math:`S = (D C \\bar B^1)^T D = (C\\bar B^1)^T D^2` (so :math:`S C \\bar B^1 =
    (D C\\bar B^1)^T (D C \\bar B^1)` is symmetric positive definite, as (5.13) requires),
    while :math:`\\bar C = S C`, ``R^-1``, ``L`` and the certificate keep their form.

    Parameters
    ----------
    rule : None, "none", "rows" or sequence of p positive numbers
        ``None``/``"none"``: ``d = 1`` (the thesis' S); ``"rows"``: row equilibration
        ``d_i = 1 / ||row_i(C Bbar^1)||`` (each output has unit gain from the
        relative-degree-one input path); a sequence: ``d`` itself.

    Examples
    --------
    >>> output_weights(np.eye(2), np.diag([2.0, 0.5]), "rows").tolist()
    [0.5, 2.0]
    """
    C = np.asarray(C, dtype=float)
    p = C.shape[0]
    if rule is None or (isinstance(rule, str) and rule.lower() in ("none", "")):
        return np.ones(p)
    if isinstance(rule, str):
        if rule.lower() != "rows":
            raise DesignError(f"output_scaling must be 'none', 'rows' or {p} positive numbers, "
                              f"got {rule!r}")
        nr = np.linalg.norm(C @ np.asarray(Bbar1, dtype=float), axis=1)
        if not np.all(nr > 0):
            raise DesignError("output_scaling='rows': a row of C Bbar^1 is zero")
        return 1.0 / nr
    d = np.atleast_1d(np.asarray(rule, dtype=float)).ravel()
    if d.size != p or not np.all(np.isfinite(d)) or not np.all(d > 0):
        raise DesignError(f"output_scaling: need {p} positive numbers, got {d.tolist()}")
    return d


def mixing_weighted(Bbar1: Any, C: Any, d: Any = None, variant: str = "transpose"
                    ) -> np.ndarray:
    """``S`` for output weights ``d`` (:func:`output_weights`): ``S_s D`` with ``S_s`` the
    mixing matrix (``"transpose"`` (5.13)/(4.16) or ``"svd"`` (4.38)) of ``{Bbar1, D C}``.

    Examples
    --------
    >>> mixing_weighted(np.eye(2), np.eye(2), [1.0, 2.0]).tolist()   # (C B)^T D^2
    [[1.0, 0.0], [0.0, 4.0]]
    """
    C = np.asarray(C, dtype=float)
    dv = np.ones(C.shape[0]) if d is None else np.asarray(d, dtype=float).ravel()
    return mixing_matrix(np.asarray(Bbar1, dtype=float), dv[:, None] * C, variant) * dv[None, :]


def spr_pair(A: Any, Bbar1: Any, C: Any, eps: float, shift: float = 0.0, d: Any = None,
             variant: str = "transpose") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(S, R^-1, L)`` of (5.13)-(5.15) / (6.53)-(6.55) for the input path ``Bbar1``
    (``d``: output weights, :func:`mixing_weighted`; default the thesis' ``S``).

    Examples
    --------
    >>> A = -np.eye(2); B = np.eye(2); C = np.eye(2)
    >>> S, Rinv, L = spr_pair(A, B, C, 1.0)
    >>> Rinv.tolist()   # (CB)^-1 (-2 I) (CB)^-1 + 1 I
    [[-1.0, 0.0], [0.0, -1.0]]
    """
    A = np.asarray(A, dtype=float)
    Bbar1 = np.asarray(Bbar1, dtype=float)
    C = np.asarray(C, dtype=float)
    S = mixing_weighted(Bbar1, C, d, variant)
    Cbar = S @ C
    Rinv = rinv_4_21(A + shift * np.eye(A.shape[0]), Bbar1, Cbar, eps)
    return S, Rinv, Bbar1 @ Rinv @ S
