"""NumPy oracle of the exponential step (ETDRK4, Cox & Matthews 2002) for laws with held time
scales and exponential groups (rd3 with ``mu > 0``): an independent implementation of
``vfa.model.integrate.etdrk4`` / ``vfa.model.phi_functions`` (phi-functions from SciPy's
``expm`` of an augmented matrix for ``||M|| <= 1``, the inverse recursion above).

Examples
--------
>>> import numpy as np
>>> c = coefficients(np.array([[0.0, 1.0], [-1.0, -2.0]]), 1.0, 0.1)
>>> sorted(c)
['E', 'E2', 'F1', 'F2', 'F3', 'Q']
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

__all__ = ["phis", "coefficients", "sampling", "etdrk4_step"]


def phis(M: np.ndarray, kmax: int) -> list[np.ndarray]:
    """:math:`[\\varphi_0(M), ..., \\varphi_{kmax}(M)]`."""
    k = M.shape[0]
    if np.abs(M).sum(axis=1).max() <= 1.0:
        n = k * (kmax + 1)
        W = np.zeros((n, n))
        W[:k, :k] = M
        for j in range(kmax):
            W[j * k:(j + 1) * k, (j + 1) * k:(j + 2) * k] = np.eye(k)
        E = sla.expm(W)
        return [E[:k, :k]] + [E[:k, j * k:(j + 1) * k] for j in range(1, kmax + 1)]
    out = [sla.expm(M)]
    for j in range(kmax):
        out.append(np.linalg.solve(M, out[-1] - np.eye(k) / math.factorial(j)))
    return out


def coefficients(A: np.ndarray, rate: float, h: float) -> dict[str, np.ndarray]:
    """The ETDRK4 matrices of ``L = rate * A`` and step ``h``."""
    p2 = phis(0.5 * h * rate * A, 1)
    p = phis(h * rate * A, 3)
    return {"E2": p2[0], "Q": 0.5 * h * p2[1], "E": p[0],
            "F1": h * (p[1] - 3.0 * p[2] + 4.0 * p[3]), "F2": h * (p[2] - 2.0 * p[3]),
            "F3": h * (4.0 * p[3] - p[2])}


def sampling(controller):
    """``(sample, groups)`` of a product law (or its ``TimedLaw``) or an oracle law:
    ``sample(xc) -> xc`` (None when nothing is held) and ``groups`` as
    ``(index (k, q) into xc, A, index of the rate in xc)``."""
    law = getattr(controller, "law", controller)
    if hasattr(law, "rhs") and hasattr(law, "held_components"):          # product Law
        sample = None if law.sample is None else (
            lambda xc: np.array(law.sample(np.asarray(xc, dtype=float))).ravel())
        groups = [(np.vstack([law.layout.indices([c]) for c in g.components]),
                   np.asarray(g.A, dtype=float), int(law.layout.indices([g.rate])[0]))
                  for g in law.exponential]
        return sample, groups
    held = getattr(law, "held", ())
    if not held and not getattr(law, "exponential", ()):
        return None, []
    sl = law._layout.slices
    groups = [(np.vstack([np.arange(sl[c].start, sl[c].stop) for c in comps]),
               np.asarray(A, dtype=float), sl[rate].start)
              for comps, A, rate in getattr(law, "exponential", ())]
    return (law.sample if held else None), groups


def etdrk4_step(f, s: np.ndarray, h: float, groups) -> np.ndarray:
    """One ETDRK4 step of ``s' = f(j, s)`` (``j`` = 0, 1, 2: stage at ``t``, ``t + h/2``,
    ``t + h``); ``groups`` = ``(index (k, q) into s, A, rate)`` with the rate constant."""
    cs = [(idx, A, rate, coefficients(A, rate, h)) for idx, A, rate in groups]

    def lin(v):
        out = np.zeros_like(v)
        for idx, A, rate, _ in cs:
            out[idx] = rate * (A @ v[idx])
        return out

    def N(j, v):
        return f(j, v) - lin(v)

    def combine(base, terms):
        out = base.copy()
        for idx, _, _, c in cs:
            out[idx] = sum(c[key] @ v[idx] for key, v in terms)
        return out

    k1 = N(0, s)
    a = combine(s + 0.5 * h * k1, [("E2", s), ("Q", k1)])
    k2 = N(1, a)
    b = combine(s + 0.5 * h * k2, [("E2", s), ("Q", k2)])
    k3 = N(1, b)
    c = combine(s + h * k3, [("E2", a), ("Q", 2.0 * k3 - k1)])
    k4 = N(2, c)
    return combine(s + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4),
                   [("E", s), ("F1", k1), ("F2", 2.0 * (k2 + k3)), ("F3", k4)])
