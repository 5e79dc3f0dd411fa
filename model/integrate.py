"""Fixed-step classical Runge-Kutta (RK4) and its exponential variant (ETDRK4): the symbolic
steps both backends evaluate, and the RK4 stability limit.

Fixed steps keep runs bit-reproducible and make the per-step noise samples well defined; the
step size is the scenario's ``dt``. RK4 is stable where ``|R(lambda dt)| <= 1``,
``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` (``|lambda dt| < 2.78`` on the negative real axis);
``vfa sim`` refuses a ``dt`` beyond the limit of the loop's fastest mode at ``t = 0``.

:func:`etdrk4` (Cox & Matthews 2002, exponential time differencing RK4) integrates the linear
part ``L x`` of declared groups of entries exactly and the rest like RK4; on entries outside
the groups it *is* classical RK4 (the same floating-point expressions as :func:`rk4`).

Examples
--------
>>> import casadi as ca
>>> import numpy as np
>>> x, h = ca.SX.sym("x"), ca.SX.sym("h")
>>> step = ca.Function("s", [x, h], [rk4(lambda s: -s, x, h)])
>>> s = 1.0
>>> for _ in range(100): s = float(step(s, 0.01))
>>> round(s, 8) == round(float(np.exp(-1.0)), 8)
True
>>> round(rk4_stability_limit(np.array([-100.0])), 4)
0.0279
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from .phi_functions import MatrixPhi

__all__ = ["rk4", "rk4_stability_limit", "LinearGroup", "etdrk4"]


def rk4(f, x, h, *stage_args, with_k1: bool = False):
    """Symbolic classical RK4 step ``x + h/6 (k1 + 2 k2 + 2 k3 + k4)``.

    ``stage_args`` are triples ``(a0, ah, a1)`` of the time-varying arguments at ``t``,
    ``t + h/2`` and ``t + h``, or single values held over the step; ``f(x, *args)`` returns
    the state derivative. With ``with_k1`` the first stage derivative is returned as well.
    """
    def at(j):
        return [a[j] if isinstance(a, tuple) else a for a in stage_args]

    h2 = 0.5 * h
    k1 = f(x, *at(0))
    k2 = f(k1 * h2 + x, *at(1))
    k3 = f(k2 * h2 + x, *at(1))
    k4 = f(k3 * h + x, *at(2))
    xn = x + (((k2 + k3) * 2.0 + k1) + k4) * (h / 6.0)
    return (xn, k1) if with_k1 else xn


def rk4_stability_limit(eigenvalues: np.ndarray) -> float:
    """Largest ``dt`` for which ``|R(lambda dt)| <= 1`` for all given eigenvalues (RK4),
    found by bisection per eigenvalue (unstable modes are skipped: no step makes them
    contractive).

    Examples
    --------
    >>> round(rk4_stability_limit(np.array([-1.0])), 3)
    2.785
    """
    ev = np.asarray(eigenvalues, dtype=complex).ravel()
    ev = ev[np.abs(ev) > 0]
    best = float("inf")
    for lam in ev:
        if lam.real > 0:
            continue
        lo, hi = 0.0, 10.0 / abs(lam)
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            z = lam * mid
            r = abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)
            lo, hi = (mid, hi) if r <= 1.0 + 1e-12 else (lo, mid)
        best = min(best, float(lo))
    return best


@dataclass(frozen=True)
class LinearGroup:
    """Entries of ``x`` whose rate has the linear part ``rate * A`` acting across ``k`` rows.

    Parameters
    ----------
    index : (k, q) int array
        ``index[r, e]``: position in ``x`` of row ``r`` of entry ``e``.
    A : (k, k) array
        Constant matrix (:class:`~vfa.model.phi_functions.MatrixPhi` structures).
    rate : SX scalar
        The time scale, constant over the step (a held state of ``x``).
    """

    index: Any
    A: Any
    rate: Any


def _mix(M, v, idx: np.ndarray) -> dict[int, Any]:
    """``{position: (M @ v[idx])[r, e]}`` for a ``(k, k)`` SX ``M`` and the group ``idx``."""
    k = idx.shape[0]
    return {int(idx[r, e]): sum(M[r, c] * v[int(idx[c, e])] for c in range(k))
            for r in range(k) for e in range(idx.shape[1])}


def _with(v, n: int, entries: dict[int, Any]):
    """``v`` (length ``n``) with the given entries replaced."""
    return ca.vertcat(*[entries[i] if i in entries else v[i] for i in range(n)])


def etdrk4(f, x, h, groups, *stage_args, with_k1: bool = False):
    """ETDRK4 step of ``x' = L x + N(x)``, ``L`` = ``rate * A`` on each group, 0 elsewhere.

    .. math::

        a &= e^{Lh/2}x + \\tfrac h2\\varphi_1(\\tfrac{Lh}2) N(x),\\quad
        b = e^{Lh/2}x + \\tfrac h2\\varphi_1(\\tfrac{Lh}2) N(a),\\quad
        c = e^{Lh/2}a + \\tfrac h2\\varphi_1(\\tfrac{Lh}2)(2N(b) - N(x))\\\\
        x_{+} &= e^{Lh}x + h\\big[f_1 N(x) + 2 f_2 (N(a) + N(b)) + f_3 N(c)\\big],\\;
        f_1 = \\varphi_1 - 3\\varphi_2 + 4\\varphi_3,\\; f_2 = \\varphi_2 - 2\\varphi_3,\\;
        f_3 = 4\\varphi_3 - \\varphi_2 \\;(\\text{at } Lh)

    (Cox & Matthews 2002, (26)-(29)); ``N = f - L x``. Exact when ``N`` is constant over the
    step; for ``L = 0`` it is classical RK4. Arguments as :func:`rk4`; ``groups`` is a
    sequence of :class:`LinearGroup`. ``with_k1`` also returns ``f`` at ``x``.

    Examples
    --------
    >>> x, h = ca.SX.sym("x", 2), ca.SX.sym("h")
    >>> A = np.array([[0.0, 1.0], [-1.0, -2.0]])
    >>> grp = LinearGroup(np.array([[0], [1]]), A, 1e6)         # stiff: 1e6 * A
    >>> step = ca.Function("s", [x, h], [etdrk4(lambda v: 1e6 * ca.mtimes(ca.DM(A), v),
    ...                                          x, h, [grp])])
    >>> import scipy.linalg as sla
    >>> want = sla.expm(1e6 * A * 0.005) @ [1.0, 0.0]
    >>> bool(np.allclose(np.array(step([1.0, 0.0], 0.005)).ravel(), want, atol=1e-300))
    True
    """
    groups = list(groups)
    if not groups:
        return rk4(f, x, h, *stage_args, with_k1=with_k1)
    n = x.numel()

    def at(j):
        return [a[j] if isinstance(a, tuple) else a for a in stage_args]

    ops = []
    for g in groups:
        op, th = MatrixPhi(g.A), g.rate * h
        ops.append((np.asarray(g.index, dtype=int), {
            "E2": op.matrix({0: 1.0}, 0.5 * th), "Q": 0.5 * h * op.matrix({1: 1.0}, 0.5 * th),
            "E": op.matrix({0: 1.0}, th), "F1": h * op.matrix({1: 1.0, 2: -3.0, 3: 4.0}, th),
            "F2": h * op.matrix({2: 1.0, 3: -2.0}, th), "F3": h * op.matrix({2: -1.0, 3: 4.0}, th),
            "L": g.rate * ca.DM(np.asarray(g.A, dtype=float))}))

    def lin(v):
        out: dict[int, Any] = {}
        for idx, c in ops:
            out.update(_mix(c["L"], v, idx))
        return _with(ca.SX.zeros(n), n, out)

    def N(v, j):
        return f(v, *at(j)) - lin(v)

    def combine(base, terms):
        """``base`` with each group's entries replaced by ``sum M @ v`` over ``terms``."""
        out: dict[int, Any] = {}
        for idx, c in ops:
            parts = [_mix(c[key], v, idx) for key, v in terms]
            out.update({i: sum(p[i] for p in parts) for i in parts[0]})
        return _with(base, n, out)

    h2 = 0.5 * h
    k1 = N(x, 0)
    xa = combine(k1 * h2 + x, [("E2", x), ("Q", k1)])
    k2 = N(xa, 1)
    xb = combine(k2 * h2 + x, [("E2", x), ("Q", k2)])
    k3 = N(xb, 1)
    xc = combine(k3 * h + x, [("E2", xa), ("Q", 2.0 * k3 - k1)])
    k4 = N(xc, 2)
    xn = combine(x + (((k2 + k3) * 2.0 + k1) + k4) * (h / 6.0),
                 [("E", x), ("F1", k1), ("F2", 2.0 * (k2 + k3)), ("F3", k4)])
    return (xn, k1 + lin(x)) if with_k1 else xn
