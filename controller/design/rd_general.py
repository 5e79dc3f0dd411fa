"""Adaptive design for uniform relative degree ``r`` (chapter 7; rd2 and rd3 are its cases).

The observer/CRM gain of chapters 5-7 is the relative-degree-one SPR design of chapter 4
applied to the *relative-degree-one input path* :math:`B_r^1`:

- filter coefficients ``a = (a_{r-1}^{r-1}, ..., a_{r-1}^0)`` (highest power first);
  default the expansion of :math:`(a s + 1)^{r-1}` (6.49), with ``a = 0.2`` for ``r = 2``
  ((5.32): :math:`a_1^1 = 0.2, a_1^0 = 1`) and ``a = 1`` otherwise ((6.90): ``(s+1)^2``);
- :math:`\\pi_{r-1}^i(s) = \\sum_{j=0}^{i} a_{r-1}^{r-1-j} s^{i-j}` (6.49) (degree ``i``;
  the printed (7.5) has an extra factor ``s^{r-1-i}``: a typo, it contradicts (6.49),
  (6.61), (7.2) and (7.9)), :math:`\\underline\\pi_{r-1}^i(s) = \\sum_{j=0}^i a_{r-1}^j s^j`
  (7.5);
- input paths :math:`B_r^i = \\pi_{r-1}^{r-i}(A) B_r`, ``i = 1..r`` (7.2) / (5.12) /
  (6.60), of relative degree ``i``; :math:`F_r^i(x) = B_r^i s^{i-1}[x] +
  B_r \\underline\\pi_{r-1}^{i-2}(s)[x]` (7.6) / (6.59);
- squaring-up (Lemma 5.1 / 6.10): Case II of Lemma 4.2 (D1's
  :func:`~vfa.controller.design.squaring_up.square_up_case2`) applied to :math:`\\{A, B_r^1, C\\}`.
  Since :math:`C(sI-A)^{-1}B_r^1 = \\pi_{r-1}^{r-1}(s)\\,C(sI-A)^{-1}B_r` (``C A^k B_r = 0``,
  ``k < r-1``), the zeros of :math:`\\{A, [B_r^1, B_{s1}], C\\}` are those of
  :math:`\\{A, [B_r, B_{s1}], C\\}` plus ``m`` copies of the roots of
  :math:`\\pi_{r-1}^{r-1}` (Proposition 3.1), so the result has exactly the properties of
  Lemma 5.1 / 6.10 (stable zeros, relative degrees ``(r, .., r, 1, .., 1)``) - verified;
- :math:`\\bar B^1 = [B_r^1, B_{s1}]` (the *consistent* construction: the pseudo-input has
  relative degree one; (6.87) sends it through :math:`\\pi(A)` as well, see NOTES.md),
  :math:`S = (C \\bar B^1)^T` (5.13)/(6.53), :math:`\\bar C = S C`,
  :math:`R^{-1} = (\\bar C\\bar B^1)^{-1}[\\bar C \\bar A \\bar B^1 + (\\cdot)^T]
  (\\bar C\\bar B^1)^{-1} + \\varepsilon I` (5.14)/(6.54), :math:`\\bar A = A + shift\\,I`
  (``shift = 0``: the thesis' :math:`\\bar A = A`), :math:`L = \\bar B^1 R^{-1} S`
  (5.15)/(6.55); LQR ``K`` on :math:`\\{A, B_r\\}` (``u_bl = -K x_m``).

**Certificate and the choice of epsilon.** Every ``P`` with :math:`P\\bar B^1 = \\bar C^T`
is :math:`P = \\bar C^T(\\bar C\\bar B^1)^{-1}\\bar C + N^T W N`, ``W > 0`` (Lemma 3.5).
In the coordinates :math:`[M, \\bar B^1]` the Lyapunov matrix of :math:`A - LC` is

.. math::

    \\begin{bmatrix} Z^T W + W Z & H_0 + W H_1 \\\\ (\\cdot)^T & -\\Gamma(\\varepsilon)
    \\end{bmatrix},\\; Z = N A M,\\; H_0 = M^T A^T \\bar C^T,\\; H_1 = N A \\bar B^1,\\;
    \\Gamma = 2 Y_{\\bar A} - Y_A + 2\\varepsilon (\\bar C \\bar B^1)^2

(:math:`Y_X = \\bar C X \\bar B^1 + (\\cdot)^T`), so a certificate exists iff the Riccati
inequality :math:`W A_r + A_r^T W + W B_r B_r^T W + C_r^T C_r < 0` has a solution
``W > 0`` with :math:`A_r = Z + H_1\\Gamma^{-1}H_0^T`, :math:`B_r = H_1 \\Gamma^{-1/2}`,
:math:`C_r = \\Gamma^{-1/2} H_0^T`, i.e. (bounded-real lemma) iff ``Gamma > 0``, ``A_r``
is Hurwitz and :math:`\\|C_r(sI-A_r)^{-1}B_r\\|_\\infty < 1`. Feasibility is monotone in
``eps``. The default rule (:func:`choose_eps`): the thesis bound (5.16)/(6.56) when it is
usable (finite, ``<= EPS_USABLE_MAX`` and certified); otherwise the smallest ``eps`` for
which a certificate exists, found to relative ``1e-6`` by a bracketing search on this
exact test (points chosen by interpolating the H-infinity norms of the tests;
:func:`min_certifiable_eps`) (``eps_rule = "certificate-search"``), times ``eps_margin``
(default 1.1) so the certificate is strict (for ``e_min < 1``: ``max(e_min, 0) + 0.1``).
``P`` is then built from the stabilising solution of the Riccati *equation* (plus
``delta I``) and checked with D1's :func:`~vfa.controller.design.certificates.check_spr` on
:math:`\\{A - LC, \\bar B^1, SC\\}`. With ``QI`` given, the thesis' closed form
(4.34) with :math:`P_I` from (4.24) is used instead (and the search uses that fixed ``P``).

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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
from vfa.controller.design.assumptions import (
    AssumptionCheck,
    AssumptionReport,
    check_controllable,
    check_dimensions,
    check_minimum_phase,
    check_observable,
    check_uniform_relative_degree,
    numerical_rank,
    transmission_zeros,
)
from vfa.controller.design.certificates import SPRCertificate, check_spr
from vfa.controller.design.lqr import lqr_gain, weight_matrix
from vfa.controller.design.options import reject_unused
from vfa.controller.design.riccati import care
from vfa.controller.design.spr_blocks import (
    kyp_P,
    lyapunov_PI,
    mixing_matrix,
    null_pair,
    rinv_4_21,
)
from vfa.controller.design.squaring_up import SquaringUp, square_up_case2
from vfa.controller.errors import AssumptionError, DesignError
from vfa.controller.plants.plant import Plant, to_jsonable

__all__ = [
    "EPS_USABLE_MAX",
    "ASSUMPTION_LABELS",
    "filter_coefficients",
    "pi_poly",
    "pi_under",
    "input_paths",
    "f_operator",
    "check_rd_assumptions",
    "square_up_rd",
    "output_weights",
    "mixing_weighted",
    "spr_pair",
    "KypPieces",
    "kyp_pieces",
    "certificate_exists",
    "min_certifiable_eps",
    "certificate_P",
    "choose_eps",
    "first_verified_eps",
    "VERIFY_FACTORS",
    "RdDesign",
    "design_rd",
    "RD_PARAMS",
    "true_error_model_spr",
]

#: A bound above this is "unusable" (L would be ~1e6 times B S: numerically meaningless).
EPS_USABLE_MAX = 1e6

#: Thesis assumption labels per relative degree: (minimal, zeros, relative degree, dims).
ASSUMPTION_LABELS: dict[int, tuple[str, str, str, str]] = {
    2: ("5.1", "5.2", "5.3", "5.2"),
    3: ("6.1", "6.2", "6.3", "6.8"),
}


def _labels(r: int) -> tuple[str, str, str, str]:
    return ASSUMPTION_LABELS.get(r, ("7.1", "7.2", "7.3", "7.3 (n - n_z - r m >= p - m)"))


# --------------------------------------------------------------------------------------
# polynomials and input paths
# --------------------------------------------------------------------------------------
def filter_coefficients(a: Any, r: int) -> np.ndarray:
    """Coefficients ``(a_{r-1}^{r-1}, ..., a_{r-1}^0)`` of :math:`\\pi_{r-1}^{r-1}(s)`.

    Parameters
    ----------
    a : None, scalar or sequence
        ``None``: thesis default (``0.2`` for ``r = 2``, else ``1``); a scalar ``a > 0``:
        the expansion of :math:`(a s + 1)^{r-1}` (6.49); a sequence of ``r`` numbers:
        the coefficients themselves (highest power first; must be a Hurwitz polynomial).
    r : int
        Relative degree (``>= 1``).

    Examples
    --------
    >>> filter_coefficients(None, 3).tolist(), filter_coefficients(None, 2).tolist()
    ([1.0, 2.0, 1.0], [0.2, 1.0])
    >>> filter_coefficients([1, 3, 3, 1], 4).tolist()
    [1.0, 3.0, 3.0, 1.0]
    """
    if r < 1:
        raise DesignError(f"relative degree r must be >= 1, got {r}")
    if a is None:
        a = 0.2 if r == 2 else 1.0
    arr = np.atleast_1d(np.asarray(a, dtype=float)).ravel()
    if arr.size == 1 and r != 2:
        if not arr[0] > 0:
            raise DesignError(f"filter parameter a must be > 0, got {arr[0]}")
        c = np.array([1.0])
        for _ in range(r - 1):
            c = np.convolve(c, [arr[0], 1.0])
        return c
    if arr.size == 1 and r == 2:
        if not arr[0] > 0:
            raise DesignError(f"filter parameter a must be > 0, got {arr[0]}")
        return np.array([arr[0], 1.0])
    if arr.size != r:
        raise DesignError(f"filter coefficients a: need 1 or r = {r} numbers, got {arr.size}")
    if not np.all(np.isfinite(arr)) or arr[0] <= 0:
        raise DesignError("filter coefficients a: leading coefficient must be > 0")
    roots = np.roots(arr) if r > 1 else np.zeros(0)
    if roots.size and not np.all(roots.real < 0):
        raise DesignError(f"filter polynomial with coefficients {arr.tolist()} is not Hurwitz")
    return arr.copy()


def pi_poly(coeffs: Sequence[float], i: int) -> np.ndarray:
    """:math:`\\pi_{r-1}^i(s) = \\sum_{j=0}^{i} a_{r-1}^{r-1-j} s^{i-j}` (6.49), highest first.

    Examples
    --------
    >>> pi_poly([1.0, 2.0, 1.0], 1).tolist()   # pi_2^1 = s + 2
    [1.0, 2.0]
    """
    c = np.asarray(coeffs, dtype=float)
    if not 0 <= i < c.size:
        raise DesignError(f"pi_{{r-1}}^i needs 0 <= i <= r-1, got i = {i}")
    return c[: i + 1].copy()


def pi_under(coeffs: Sequence[float], i: int) -> np.ndarray:
    """:math:`\\underline\\pi_{r-1}^i(s) = \\sum_{j=0}^{i} a_{r-1}^j s^j` (7.5), highest first
    (empty for ``i < 0``).

    Examples
    --------
    >>> pi_under([1.0, 2.0, 1.0], 1).tolist()   # a^1 s + a^0 = 2 s + 1
    [2.0, 1.0]
    """
    c = np.asarray(coeffs, dtype=float)
    if i < 0:
        return np.zeros(0)
    return c[c.size - 1 - i:].copy()


def input_paths(A: Any, Br: Any, coeffs: Sequence[float]) -> tuple[np.ndarray, ...]:
    """:math:`(B_r^1, ..., B_r^r)`, :math:`B_r^i = \\pi_{r-1}^{r-i}(A) B_r` (7.2).

    Examples
    --------
    >>> A = np.array([[0.0, 1.0], [0.0, -1.0]]); B = np.array([[0.0], [1.0]])
    >>> [p.ravel().tolist() for p in input_paths(A, B, [0.2, 1.0])]  # B^1 = .2AB + B, B^2 = .2B
    [[0.2, 0.8], [0.0, 0.2]]
    """
    A = np.asarray(A, dtype=float)
    Br = np.asarray(Br, dtype=float)
    c = np.asarray(coeffs, dtype=float)
    r = c.size
    out = []
    for i in range(1, r + 1):
        poly = pi_poly(c, r - i)
        acc = np.zeros_like(Br)
        for coef in poly:                      # Horner: (((c0 A + c1) A + c2) ...) B
            acc = A @ acc + coef * Br
        out.append(acc)
    return tuple(out)


def f_operator(A: Any, Br: Any, coeffs: Sequence[float], i: int) -> tuple[np.ndarray, ...]:
    """Coefficient matrices ``(G_0, ..., G_{i-1})`` of
    :math:`F_r^i(x) = \\sum_k G_k s^k[x] = B_r^i s^{i-1}[x] + B_r\\underline\\pi_{r-1}^{i-2}(s)[x]`
    (7.6); e.g. ``r = 3``: :math:`F_3^2 = B_3^2 s + B_3 a_2^0`,
    :math:`F_3^3 = B_3 \\pi_2^2(s)` (6.59).

    Examples
    --------
    >>> A = np.zeros((3, 3)); B = np.array([[0.0], [0.0], [1.0]])
    >>> [g.ravel().tolist() for g in f_operator(A, B, [1.0, 2.0, 1.0], 3)]
    [[0.0, 0.0, 1.0], [0.0, 0.0, 2.0], [0.0, 0.0, 1.0]]
    """
    c = np.asarray(coeffs, dtype=float)
    r = c.size
    if not 2 <= i <= r:
        raise DesignError(f"F_r^i is defined for 2 <= i <= r = {r}, got {i}")
    Br = np.asarray(Br, dtype=float)
    paths = input_paths(A, Br, c)
    G = [np.zeros_like(Br) for _ in range(i)]
    G[i - 1] = G[i - 1] + paths[i - 1]
    low = pi_under(c, i - 2)[::-1]               # ascending powers a^0, a^1, ...
    for k, coef in enumerate(low):
        G[k] = G[k] + coef * Br
    return tuple(G)


# --------------------------------------------------------------------------------------
# assumptions and squaring-up
# --------------------------------------------------------------------------------------
def check_rd_assumptions(plant: Plant, r: int) -> AssumptionReport:
    """Step 5.1 / 6.1 / (7.x): uniform relative degree ``r`` of {A, B_r, C} (incl.
    ``rank(C A^(r-1) B_r) = m``), minimality, stable transmission zeros, the dimension
    condition ``n - n_z - r m >= p - m`` (Assumption 5.2 / 6.8) and, when ``plant.B1`` is
    given, that ``B1`` lies in ``span{B_r, ..., A^(r-1) B_r}`` (Assumption 5.4 / 6.4 / 7.4).
    Raises :class:`AssumptionError` naming the first violated assumption.

    Examples
    --------
    >>> from vfa.controller.plants.vfa_plant import corrected_5_31
    >>> check_rd_assumptions(corrected_5_31(), 2).ok
    True
    """
    lab_min, lab_z, lab_rd, lab_dim = _labels(r)
    A, B, C = plant.A, plant.B, plant.C
    n, m, p = plant.n, plant.m, plant.p
    checks = [check_dimensions(n, m, p, assumption=lab_dim)]
    checks.append(check_uniform_relative_degree(A, B, C, r, assumption=lab_rd,
                                                what="{A, B_r, C}"))
    checks.append(check_controllable(A, B, assumption=lab_min, what="(A, B_r)"))
    checks.append(check_observable(A, C, assumption=lab_min, what="(A, C)"))
    checks.append(check_minimum_phase(A, B, C, assumption=lab_z, what="{A, B_r, C}"))
    nz = transmission_zeros(A, B, C).size
    if n - nz - r * m < p - m:
        raise AssumptionError(lab_dim, f"n - n_z - r m = {n} - {nz} - {r * m} < p - m = {p - m}"
                              " (no room for the pseudo-inputs)")
    checks.append(AssumptionCheck(lab_dim, True, f"n - n_z - r m = {n - nz - r * m} >= p - m"))
    if plant.B1 is not None and r > 1:
        lab4 = {2: "5.4", 3: "6.4"}.get(r, "7.4")
        K = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(r)])
        rk, rk1 = numerical_rank(K), numerical_rank(np.hstack([K, plant.B1]))
        if rk1 > rk:
            raise AssumptionError(lab4, f"B1 is not spanned by B_r, ..., A^{r - 1} B_r "
                                  f"(rank {rk} -> {rk1})")
        checks.append(AssumptionCheck(lab4, True, "B1 in span{B_r, ..., A^(r-1) B_r}"))
    return AssumptionReport(tuple(checks))


def square_up_rd(A: Any, Br: Any, C: Any, coeffs: Sequence[float], r: int,
                 **options: Any) -> SquaringUp:
    """Lemma 5.1 / 6.10: ``B_s1`` such that {A, [B_r, B_s1], C} has stable transmission
    zeros and input relative degrees ``(r, ..., r, 1, ..., 1)``.

    Built by Case II of Lemma 4.2 on {A, B_r^1, C} (module docstring); the returned
    record's ``Bbar`` is :math:`\\bar B^1 = [B_r^1, B_{s1}]` and ``zeros`` its zeros.
    The properties of the lemma are verified on {A, [B_r, B_s1], C}.

    Examples
    --------
    >>> from vfa.controller.plants.vfa_plant import corrected_5_31
    >>> P = corrected_5_31(); c = filter_coefficients(None, 2)
    >>> sq = square_up_rd(P.A, P.B, P.C, c, 2)
    >>> sq.Bbar.shape
    (10, 3)
    """
    A = np.asarray(A, dtype=float)
    Br = np.asarray(Br, dtype=float)
    C = np.asarray(C, dtype=float)
    lab_z = _labels(r)[1]
    B1 = input_paths(A, Br, coeffs)[0]
    try:
        sq = square_up_case2(A, B1, C, **options)
    except AssumptionError as exc:
        raise AssumptionError(lab_z, exc.detail, exc.value) from None
    from vfa.controller.design.assumptions import input_relative_degree

    rd = input_relative_degree(A, np.hstack([Br, sq.B_s1]), C)
    m = Br.shape[1]
    if any(x != r for x in rd[:m]) or any(x != 1 for x in rd[m:]):
        raise DesignError(f"squaring-up gave input relative degrees {rd}, "
                          f"expected ({r},..,{r},1,..,1)")
    z = transmission_zeros(A, np.hstack([Br, sq.B_s1]), C)
    if z.size and not np.all(z.real < 0):
        raise DesignError("squaring-up: {A, [B_r, B_s1], C} has unstable transmission zeros")
    return sq


# --------------------------------------------------------------------------------------
# SPR pair and certificate
# --------------------------------------------------------------------------------------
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

@dataclass(frozen=True, eq=False)
class KypPieces:
    """eps-independent pieces of the Lyapunov matrix in ``[M, Bbar1]`` coordinates."""

    Bbar1: np.ndarray
    S: np.ndarray
    Cbar: np.ndarray
    M: np.ndarray
    N: np.ndarray
    Z: np.ndarray
    H0: np.ndarray
    H1: np.ndarray
    Y0: np.ndarray      # 2 Y_Abar - Y_A
    G2: np.ndarray      # (Cbar Bbar1)^2

    def gamma(self, eps: float) -> np.ndarray:
        """:math:`\\Gamma(\\varepsilon) = Y_0 + 2 \\varepsilon (\\bar C\\bar B^1)^2`."""
        G = self.Y0 + 2.0 * eps * self.G2
        return 0.5 * (G + G.T)

    def eps_gamma_min(self) -> float:
        """Smallest ``eps`` with ``Gamma(eps) > 0``."""
        ev = sla.eigvalsh(-self.Y0, 2.0 * self.G2)
        return float(max(ev))


def kyp_pieces(A: Any, Bbar1: Any, C: Any, shift: float = 0.0, d: Any = None,
               variant: str = "transpose", S: Any = None) -> KypPieces:
    """Compute :class:`KypPieces` (module docstring) for ``S`` = :func:`mixing_weighted`
    (``d``, ``variant``) or the given ``S``."""
    A = np.asarray(A, dtype=float)
    Bbar1 = np.asarray(Bbar1, dtype=float)
    S = mixing_weighted(Bbar1, C, d, variant) if S is None else np.asarray(S, dtype=float)
    Cbar = S @ np.asarray(C, dtype=float)
    M, N = null_pair(Bbar1, Cbar)
    CB = Cbar @ Bbar1
    YA = Cbar @ A @ Bbar1
    YA = YA + YA.T
    Yb = YA + 2.0 * shift * (CB + CB.T) / 2.0
    return KypPieces(Bbar1=Bbar1, S=S, Cbar=Cbar, M=M, N=N, Z=N @ A @ M, H0=M.T @ A.T @ Cbar.T,
                     H1=N @ A @ Bbar1, Y0=2.0 * Yb - YA, G2=CB @ CB)


def _hinf(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> float:
    from slycot import ab13dd

    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if n == 0:
        return 0.0
    g, _ = ab13dd("C", "I", "N", "Z", n, m, p, A, np.eye(n), B, C, np.zeros((p, m)))
    return float(g)


def _riccati_data(pc: KypPieces, eps: float):
    Gam = pc.gamma(eps)
    w, V = np.linalg.eigh(Gam)
    if w.min() <= 0:
        return None
    Gi = (V / w) @ V.T
    Gih = (V / np.sqrt(w)) @ V.T
    Ar = pc.Z + pc.H1 @ Gi @ pc.H0.T
    return Ar, pc.H1 @ Gih, Gih @ pc.H0.T


def certificate_exists(pc: KypPieces, eps: float) -> tuple[bool, float]:
    """Whether some ``P`` certifies ``eps`` (bounded-real test); returns ``(ok, gamma)``
    with ``gamma`` the H-infinity norm (``inf`` if ``Gamma`` is not positive definite or
    ``A_r`` not Hurwitz)."""
    data = _riccati_data(pc, eps)
    if data is None:
        return False, math.inf
    Ar, Br_, Cr = data
    if Ar.size and np.max(np.linalg.eigvals(Ar).real) >= 0:
        return False, math.inf
    g = _hinf(Ar, Br_, Cr) if Ar.size else 0.0
    return g < 1.0, g


def _fixed_P_min_eps(pc: KypPieces, W: np.ndarray) -> float:
    """Smallest eps certified by the fixed ``P = Cbar^T (CB)^-1 Cbar + N^T W N``."""
    QW = -(pc.Z.T @ W + W @ pc.Z)
    if QW.size and np.min(np.linalg.eigvalsh(0.5 * (QW + QW.T))) <= 0:
        return math.inf
    H = pc.H0 + W @ pc.H1
    X = H.T @ np.linalg.solve(QW, H) if QW.size else np.zeros_like(pc.G2)
    ev = sla.eigvalsh(0.5 * (X + X.T) - pc.Y0, 2.0 * pc.G2)
    return float(max(ev))


def min_certifiable_eps(pc: KypPieces, W: np.ndarray | None = None, rtol: float = 1e-6,
                        eps_max: float = 1e12) -> float:
    """The smallest ``eps`` for which a certificate exists (bracketing search on
    :func:`certificate_exists`, :func:`_threshold_search`: the returned eps certified, one
    ``rtol`` below it refused), or - with ``W`` given - for which the fixed
    ``P = Cbar^T (CB)^-1 Cbar + N^T W N`` certifies (closed form).

    Raises :class:`DesignError` if none up to ``eps_max``.
    """
    if W is not None:
        e = _fixed_P_min_eps(pc, W)
        if not e < eps_max:
            raise DesignError("no eps certifies the closed-form P (4.34) with this Q_I")
        return e
    lo = pc.eps_gamma_min()
    hi = max(abs(lo), 1.0) * 2.0 if lo > 0 else 1.0
    g_lo = math.inf
    ok, g_hi = certificate_exists(pc, hi)
    while not ok:
        lo, hi, g_lo = hi, hi * 4.0, g_hi
        if hi > eps_max:
            raise DesignError(f"no eps <= {eps_max:g} admits an SPR certificate")
        ok, g_hi = certificate_exists(pc, hi)
    return _threshold_search(pc, lo, hi, g_lo, g_hi, rtol)


def _log_norm(g: float) -> float:
    return math.log(g) if 0 < g < math.inf else (math.inf if g > 0 else -math.inf)


def _threshold_search(pc: KypPieces, lo: float, hi: float, g_lo: float, g_hi: float,
                      rtol: float) -> float:
    """Shrink ``[lo, hi]`` (``hi`` certified by :func:`certificate_exists` with norm
    ``g_hi < 1``, ``lo`` not, norm ``g_lo``, ``inf`` if unknown) to ``hi - lo <= rtol hi``
    and return ``hi``.

    Every decision is the exact test, as in a bisection; only the points differ: the
    inverse quadratic interpolation of ``log gamma(eps) = 0`` over ``log eps`` (arithmetic
    for ``lo <= 0``) through the three latest points with finite norms (the secant through
    two when it leaves the bracket), regula falsi on the bracket's ends when that
    leaves the bracket, the midpoint while an end's norm is infinite; each point kept
    ``rtol hi / 3`` inside the bracket, and once a step moves the estimate by less than
    ``30 rtol`` the pair ``estimate +- rtol hi / 3`` closes it (5-8 norms where the
    bisection takes ~20)."""
    geo = lo > 0

    def x_of(e: float) -> float:
        return math.log(e) if geo else e

    def e_of(x: float) -> float:
        return math.exp(x) if geo else x

    def secant(a: tuple[float, float], b: tuple[float, float]) -> float:
        (xa, fa), (xb, fb) = a, b
        return xb - fb * (xb - xa) / (fb - fa) if fb != fa else math.nan

    def inverse_quadratic(a, b, c) -> float:
        (xa, fa), (xb, fb), (xc, fc) = a, b, c
        if len({fa, fb, fc}) < 3:
            return math.nan
        return (xa * fb * fc / ((fa - fb) * (fa - fc)) + xb * fa * fc / ((fb - fa) * (fb - fc))
                + xc * fa * fb / ((fc - fa) * (fc - fb)))

    f_lo, f_hi = _log_norm(g_lo), _log_norm(g_hi)
    pts = [(x_of(e), f) for e, f in ((lo, f_lo), (hi, f_hi)) if math.isfinite(f)]
    last = math.nan
    for _ in range(200):
        if hi - lo <= rtol * hi:
            break
        x_lo, x_hi = x_of(lo), x_of(hi)
        d = rtol * hi / 3.0
        x = inverse_quadratic(*pts[-3:]) if len(pts) >= 3 else math.nan
        if not x_of(lo + d) < x < x_of(hi - d):
            x = secant(pts[-2], pts[-1]) if len(pts) >= 2 else math.nan
        if not x_of(lo + d) < x < x_of(hi - d):
            x = (secant((x_lo, f_lo), (x_hi, f_hi))
                 if math.isfinite(f_lo) and math.isfinite(f_hi) else 0.5 * (x_lo + x_hi))
        e = min(max(e_of(x), lo + d), hi - d)
        close = abs(e - last) < 30.0 * rtol * hi
        last = e
        for t in ((e + d, e - d) if close else (e,)):
            if not lo < t < hi:
                continue
            ok, g = certificate_exists(pc, t)
            f = _log_norm(g)
            if math.isfinite(f):
                pts.append((x_of(t), f))
            if ok:
                hi, f_hi = t, f
            else:
                lo, f_lo = t, f
                break                   # every point below a refused one is refused
    return hi


def _riccati_ok(Ar: np.ndarray, Bg: np.ndarray, Qd: np.ndarray, W: np.ndarray) -> bool:
    """``W`` finite, positive definite, and solving ``W Ar + Ar^T W + W Bg Bg^T W + Qd = 0``
    to ``1e-6`` relative."""
    if not np.all(np.isfinite(W)) or np.min(np.linalg.eigvalsh(W)) <= 0:
        return False
    res = Ar.T @ W + W @ Ar + W @ Bg @ Bg.T @ W + Qd
    return bool(np.linalg.norm(res) <= 1e-6 * max(1.0, np.linalg.norm(Qd)))


def _riccati_newton(Ar: np.ndarray, Bg: np.ndarray, Qd: np.ndarray,
                    maxit: int = 60) -> np.ndarray | None:
    """Stabilising solution of ``W Ar + Ar^T W + W G W + Qd = 0`` (``G = Bg Bg^T``) by
    Newton's method from ``W = 0`` (``Ar`` Hurwitz): each step one Lyapunov equation
    ``(Ar + G W_k)^T W + W (Ar + G W_k) = W_k G W_k - Qd``. Needs no Hamiltonian
    eigenvectors, so clusters of (nearly defective) eigenvalues and uncontrollable modes of
    ``(Ar, Bg)`` - e.g. the filter roots of ``(s + 1)^(r-1)`` - do not spoil it. ``None`` if
    an iterate loses stability or it does not converge."""
    G = Bg @ Bg.T
    W = np.zeros_like(Ar)
    for _ in range(maxit):
        Ak = Ar + G @ W
        if np.max(np.linalg.eigvals(Ak).real) >= 0:
            return None
        Wn = sla.solve_continuous_lyapunov(Ak.T, W @ G @ W - Qd)
        Wn = 0.5 * (Wn + Wn.T)
        if not np.all(np.isfinite(Wn)):
            return None
        step = np.linalg.norm(Wn - W) / max(1.0, np.linalg.norm(Wn))
        W = Wn
        if step < 1e-13:
            return W
    return None


def _care_W(Ar: np.ndarray, Bg: np.ndarray, Qd: np.ndarray) -> np.ndarray | None:
    """The stabilising solution of the bounded-real Riccati equation by ``care`` (the
    Hamiltonian Schur method), checked by :func:`_riccati_ok`; ``None`` if it fails."""
    try:
        W = care(Ar, Bg, Qd, -np.eye(Bg.shape[1]))
    except (np.linalg.LinAlgError, ValueError):
        return None
    W = 0.5 * (W + W.T)
    return W if _riccati_ok(Ar, Bg, Qd, W) else None


def _newton_W(Ar: np.ndarray, Bg: np.ndarray, Qd: np.ndarray) -> np.ndarray | None:
    """The same by :func:`_riccati_newton`, checked by :func:`_riccati_ok`."""
    W = _riccati_newton(Ar, Bg, Qd)
    return W if W is not None and _riccati_ok(Ar, Bg, Qd, W) else None


def certificate_P(pc: KypPieces, eps: float, QI: Any = None, A: Any = None,
                  score: Callable[[np.ndarray], float | None] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, str]:
    """A certificate candidate ``P`` (and its ``W``) at ``eps``.

    ``QI`` given: the thesis closed form (4.34), ``W = P_I`` of (4.24) with
    :math:`\\bar A = A`. Otherwise ``W`` is the stabilising solution of
    :math:`W A_r + A_r^T W + \\gamma_0^{-2} W B_r B_r^T W + C_r^T C_r + \\delta I = 0`
    (Hamiltonian Schur, :func:`_care_W`; if no such candidate certifies, Newton's method,
    :func:`_newton_W`; then the Riccati inequality holds with margin
    :math:`(\\gamma_0^{-2} - 1) W B_r B_r^T W + \\delta I`) for
    :math:`\\gamma_0 \\in \\{\\sqrt{\\|G_r\\|_\\infty}, 1\\}` and ``delta`` from ``1e3`` to
    ``1e-12`` times ``||C_r^T C_r||``; among the candidates with ``W > 0`` the one with the
    largest ``score(P)`` (``None`` = rejected; default: all accepted, first wins) is
    returned (the scan over ``delta`` stops once the score decreases).
    Returns ``(P, W, method)``; if every candidate is rejected, the last one.
    """
    if QI is not None:
        W = lyapunov_PI(np.asarray(A, dtype=float), pc.M, pc.N, QI)
        return kyp_P(pc.Bbar1, pc.Cbar, pc.N, W), W, "closed-form (4.34), Q_I given"
    data = _riccati_data(pc, eps)
    if data is None:
        raise DesignError(f"eps = {eps:g}: Gamma not positive definite, no certificate")
    Ar, Br_, Cr = data
    k = Ar.shape[0]
    method = "bounded-real Riccati (all P with P Bbar1 = Cbar^T)"
    if k == 0:
        W = np.zeros((0, 0))
        return kyp_P(pc.Bbar1, pc.Cbar, pc.N, W), W, method
    g = _hinf(Ar, Br_, Cr) if np.max(np.linalg.eigvals(Ar).real) < 0 else math.inf
    gammas = [math.sqrt(g), 1.0] if 0 < g < 1 else [1.0]
    base = max(np.linalg.norm(Cr.T @ Cr, 2), 1e-12)
    last = None
    for solve in (_care_W, _newton_W):     # Newton only when no Schur candidate certifies
        best, best_score = None, -math.inf
        for gam in gammas:
            Bg = Br_ / gam
            for e in range(-3, 13):
                Qd = Cr.T @ Cr + base * 10.0 ** (-e) * np.eye(k)
                Wc = solve(Ar, Bg, Qd)
                if Wc is None:
                    continue
                P = kyp_P(pc.Bbar1, pc.Cbar, pc.N, Wc)
                last = (P, Wc, method)
                sc = 0.0 if score is None else score(P)
                if sc is None:
                    continue
                if score is None:
                    return last
                if sc > best_score:
                    best, best_score = last, sc
                elif best is not None:
                    break                 # scores are unimodal in delta: past the best
            if best is not None:
                break                     # gamma_0 < 1 gave a certificate
        if best is not None:
            return best
    if last is None:
        raise DesignError(f"eps = {eps:g}: bounded-real Riccati equation has no solution")
    return last


#: Factors over the first candidate eps of the certificate search: a certificate that
#: exists (bounded-real test) but cannot be built or verified numerically at one eps is
#: tried further inside the feasible set, up to 100 x.
VERIFY_FACTORS: tuple[float, ...] = (1.0, 1.5, 2.0, 4.0, 10.0, 30.0, 100.0)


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


# --------------------------------------------------------------------------------------
# the record and the design
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class RdDesign:
    """Relative-degree-``r`` design (Steps 5.3-5.5 / 6.3-6.5 / chapter 7).

    Attributes (thesis notation)
    ----------------------------
    r, coeffs : int, ndarray
        Relative degree and filter coefficients ``a_{r-1}^{r-1..0}``.
    K : ndarray (m, n)
        LQR gain, ``u_bl = -K x_m`` (5.6)/(6.51) (the thesis writes ``K^T``).
    B_paths : tuple of ndarray
        :math:`(B_r^1, ..., B_r^r)` (7.2).
    B_s1, Bbar1 : ndarray
        Pseudo-inputs and :math:`\\bar B^1 = [B_r^1, B_{s1}]`.
    S, S_m, Cbar, Rinv, L, P : ndarray
        (5.13)-(5.15); ``S_m`` = first ``m`` rows of ``S`` (``S_2`` of (5.25), ``S_3`` of
        (6.88)); ``P`` the certificate.
    eps, eps_rule, eps_bound, eps_min_certified, eps_margin : float/str
        The epsilon used, the rule (``given``, ``bound``, ``certificate-search``), the
        thesis bound (``inf`` if unusable/none), the smallest certifiable eps.
    spr : SPRCertificate
        D1's check of {A - LC, Bbar1, SC} with ``P``.
    zeros : ndarray
        Transmission zeros of {A, [B_r, B_s1], C}.
    extras : dict
        rd-specific items (bounds, filters, tuner); see rd2 / rd3.
    """

    name: str
    r: int
    plant: Plant
    coeffs: np.ndarray
    K: np.ndarray
    B_paths: tuple[np.ndarray, ...]
    squaring: SquaringUp | None
    B_s1: np.ndarray
    Bbar1: np.ndarray
    S: np.ndarray
    Cbar: np.ndarray
    Rinv: np.ndarray
    L: np.ndarray
    P: np.ndarray
    W: np.ndarray
    M: np.ndarray
    N: np.ndarray
    eps: float
    eps_rule: str
    eps_bound: float
    eps_min_certified: float
    eps_margin: float
    shift: float
    QI: float | None
    p_method: str
    spr: SPRCertificate
    zeros: np.ndarray
    assumptions: AssumptionReport
    params: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)

    @property
    def S_m(self) -> np.ndarray:
        """First ``m`` rows of ``S`` (the adaptation's output mixing)."""
        return self.S[: self.plant.m]

    @property
    def n(self) -> int:
        """Number of plant states."""
        return self.plant.n

    def with_extras(self, **extras: Any) -> RdDesign:
        """Copy with ``extras`` updated."""
        from dataclasses import replace

        return replace(self, extras={**self.extras, **extras})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready OUT.json dict: ``K, S, S_m, Rinv, L, P, Bbar1, B_s1, plant, spr,
        B_paths, coeffs, eps, ...`` plus ``extras``."""
        out = {
            "kind": self.name,
            "r": self.r,
            "plant": self.plant.to_dict(),
            "coeffs": self.coeffs,
            "K": self.K,
            "B_paths": list(self.B_paths),
            "B_s1": self.B_s1,
            "Bbar1": self.Bbar1,
            "S": self.S,
            "S_m": self.S_m,
            "Cbar": self.Cbar,
            "Rinv": self.Rinv,
            "L": self.L,
            "P": self.P,
            "W": self.W,
            "M": self.M,
            "N": self.N,
            "eps": self.eps,
            "eps_rule": self.eps_rule,
            "eps_bound": self.eps_bound,
            "eps_min_certified": self.eps_min_certified,
            "eps_margin": self.eps_margin,
            "shift": self.shift,
            "QI": self.QI,
            "p_method": self.p_method,
            "spr": self.spr.to_dict(),
            "zeros": [[z.real, z.imag] for z in self.zeros],
            "squaring": None if self.squaring is None else self.squaring.to_dict(),
            "assumptions": self.assumptions.to_dict(),
            "params": self.params,
            "observer_eigs": [[z.real, z.imag] for z in
                              np.linalg.eigvals(self.plant.A - self.L @ self.plant.C)],
        }
        out.update(self.extras)
        out["extras_keys"] = sorted(self.extras)
        return to_jsonable(out)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RdDesign:
        """Inverse of :meth:`to_dict` (``extras`` come back as JSON values)."""
        from vfa.controller.design.squaring_up import squaring_up_from_dict

        plant = Plant.from_dict(d["plant"])
        arr = {k: np.array(d[k], dtype=float) for k in
               ("coeffs", "K", "B_s1", "Bbar1", "S", "Cbar", "Rinv", "L", "P", "W", "M", "N")}
        n = plant.n
        arr["B_s1"] = arr["B_s1"].reshape(n, -1)
        paths = tuple(np.array(b, dtype=float) for b in d["B_paths"])
        sq = None if d.get("squaring") is None else squaring_up_from_dict(d["squaring"], paths[0])
        rep = AssumptionReport(tuple(AssumptionCheck(**c) for c in d["assumptions"]["checks"]))

        def f(x: Any) -> float:
            return math.inf if x is None else float(x)

        return cls(
            name=d["kind"], r=int(d["r"]), plant=plant, B_paths=paths, squaring=sq,
            eps=float(d["eps"]), eps_rule=str(d["eps_rule"]), eps_bound=f(d["eps_bound"]),
            eps_min_certified=f(d["eps_min_certified"]), eps_margin=float(d["eps_margin"]),
            shift=float(d["shift"]), QI=None if d.get("QI") is None else float(d["QI"]),
            p_method=str(d["p_method"]), spr=SPRCertificate.from_dict(d["spr"]),
            zeros=np.array([complex(a, b) for a, b in d["zeros"]], dtype=complex),
            assumptions=rep, params=dict(d.get("params", {})),
            extras={k: d[k] for k in d.get("extras_keys", [])}, **arr,
        )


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
        from vfa.controller.analysis.margins import input_loop_margins, observer_loop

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
