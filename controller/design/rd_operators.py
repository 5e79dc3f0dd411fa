"""Filters and operators of the relative-degree-``r`` design ((6.49), (7.2), (7.5), (7.6)).

- filter coefficients ``a = (a_{r-1}^{r-1}, ..., a_{r-1}^0)`` (highest power first);
  default the expansion of :math:`(a s + 1)^{r-1}` (6.49), with ``a = 0.2`` for ``r = 2``
  ((5.32): :math:`a_1^1 = 0.2, a_1^0 = 1`) and ``a = 1`` otherwise ((6.90): ``(s+1)^2``)
  (:func:`filter_coefficients`);
- :math:`\\pi_{r-1}^i(s) = \\sum_{j=0}^{i} a_{r-1}^{r-1-j} s^{i-j}` (6.49) (degree ``i``;
  the printed (7.5) has an extra factor ``s^{r-1-i}``: a typo, it contradicts (6.49),
  (6.61), (7.2) and (7.9)) (:func:`pi_poly`), :math:`\\underline\\pi_{r-1}^i(s) =
  \\sum_{j=0}^i a_{r-1}^j s^j` (7.5) (:func:`pi_under`);
- input paths :math:`B_r^i = \\pi_{r-1}^{r-i}(A) B_r`, ``i = 1..r`` (7.2) / (5.12) /
  (6.60), of relative degree ``i`` (:func:`input_paths`); :math:`F_r^i(x) = B_r^i
  s^{i-1}[x] + B_r \\underline\\pi_{r-1}^{i-2}(s)[x]` (7.6) / (6.59) (:func:`f_operator`).

Examples
--------
>>> filter_coefficients(None, 3).tolist()      # (s + 1)^2, (6.90)
[1.0, 2.0, 1.0]
>>> pi_poly([1.0, 2.0, 1.0], 1).tolist(), pi_under([1.0, 2.0, 1.0], 1).tolist()
([1.0, 2.0], [2.0, 1.0])
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from vfa.controller.errors import DesignError

__all__ = ["filter_coefficients", "pi_poly", "pi_under", "input_paths", "f_operator"]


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
