"""Fixed-step classical Runge-Kutta (RK4) on the joint plant + controller state.

One step of ``s' = F(t, s)`` with preallocated stage buffers (no per-step allocation
beyond what ``F`` itself does). Fixed steps keep runs bit-reproducible and make the
per-step noise samples well defined; the step size is the scenario's ``dt`` (see
``sim/README.md`` for the stability argument: RK4 is stable for ``|lambda dt| < 2.78`` on
the real axis, and the fastest closed-loop eigenvalue is measured on the linearization).

Examples
--------
>>> import numpy as np
>>> stepper = RK4(1)
>>> def F(t, s, out): out[:] = -s
>>> s = np.array([1.0])
>>> for _ in range(100): stepper.step(F, 0.0, s, 0.01)
>>> round(float(s[0]), 8) == round(float(np.exp(-1.0)), 8)
True
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["RK4", "rk4_stability_limit"]


class RK4:
    """Classical RK4 with reusable buffers for an ``n``-dimensional state.

    ``F(t, s, out)`` must write ``ds/dt`` into ``out``; :meth:`step` advances ``s`` in place.
    """

    def __init__(self, n: int) -> None:
        self.k1, self.k2, self.k3, self.k4 = (np.zeros(n) for _ in range(4))
        self.tmp = np.zeros(n)

    def step(self, F: Callable[..., None], t: float, s: np.ndarray, dt: float,
             k1_done: bool = False, start: tuple = (), half: tuple = (),
             end: tuple = ()) -> None:
        """Advance ``s`` by one step ``dt`` from ``t``.

        ``k1_done``: ``self.k1`` already holds ``F(t, s)``. ``start``, ``half``, ``end``
        are extra arguments of ``F`` at ``t``, ``t + dt/2`` (stages 2, 3) and ``t + dt``
        (the simulator passes its step index and the commands of each stage).
        """
        k1, k2, k3, k4, tmp = self.k1, self.k2, self.k3, self.k4, self.tmp
        h2 = 0.5 * dt
        if not k1_done:
            F(t, s, k1, *start)
        np.multiply(k1, h2, out=tmp)
        tmp += s
        F(t + h2, tmp, k2, *half)
        np.multiply(k2, h2, out=tmp)
        tmp += s
        F(t + h2, tmp, k3, *half)
        np.multiply(k3, dt, out=tmp)
        tmp += s
        F(t + dt, tmp, k4, *end)
        k2 += k3
        k2 *= 2.0
        k2 += k1
        k2 += k4
        k2 *= dt / 6.0
        s += k2


def rk4_stability_limit(eigenvalues: np.ndarray) -> float:
    """Largest ``dt`` for which ``|R(lambda dt)| <= 1`` for all given eigenvalues (RK4).

    ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24``; found by bisection per eigenvalue.

    Examples
    --------
    >>> round(rk4_stability_limit(np.array([-1.0])), 3)
    2.785
    """
    ev = np.asarray(eigenvalues, dtype=complex).ravel()
    ev = ev[np.abs(ev) > 0]
    if ev.size == 0:
        return float("inf")
    best = float("inf")
    for lam in ev:
        if lam.real > 0:
            continue  # unstable mode: no step makes the discrete map contractive
        lo, hi = 0.0, 10.0 / abs(lam)
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            z = lam * mid
            r = abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)
            lo, hi = (mid, hi) if r <= 1.0 + 1e-12 else (lo, mid)
        best = min(best, float(lo))
    return best
