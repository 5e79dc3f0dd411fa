"""Fixed-step classical Runge-Kutta (RK4): the symbolic step both backends evaluate, and its
stability limit.

Fixed steps keep runs bit-reproducible and make the per-step noise samples well defined; the
step size is the scenario's ``dt``. RK4 is stable where ``|R(lambda dt)| <= 1``,
``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` (``|lambda dt| < 2.78`` on the negative real axis);
``vfa sim`` refuses a ``dt`` beyond the limit of the loop's fastest mode at ``t = 0``.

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

import numpy as np

__all__ = ["rk4", "rk4_stability_limit"]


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
