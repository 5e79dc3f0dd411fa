"""Symbolic piecewise-linear interpolation of gain tables in the scheduling variable.

The gain schedule (thesis Section 5.4: "we schedule the control parameters using real-time
eta measurements") is a table of design matrices ``G_i`` at sorted grid points ``eta_i``.
Between grid points the gains are interpolated linearly, outside the grid they are held at
the end values (clamped). Written with the hat-function basis

    G(eta) = sum_i G_i phi_i(c(eta)),  c = clamp to [eta_0, eta_N],
    phi_i(e) = max(0, min((e - eta_{i-1}) / (eta_i - eta_{i-1}),
                          (eta_{i+1} - e) / (eta_{i+1} - eta_i)))

which is exactly linear interpolation (a partition of unity on the grid), so the expression
is branch-free CasADi SX: the table entries become constants of the generated C code and the
interpolation is evaluated in C.

Examples
--------
>>> import casadi as ca, numpy as np
>>> e = ca.SX.sym("e")
>>> w = hat_weights(e, np.array([0.0, 1.0, 3.0]))
>>> f = ca.Function("f", [e], [interpolate_table(w, np.array([[1.0], [3.0], [7.0]]))])
>>> float(f(2.0)), float(f(-5.0)), float(f(9.0))
(5.0, 1.0, 7.0)
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def hat_weights(sched: ca.SX, grid: np.ndarray) -> list[ca.SX]:
    """Return the interpolation weights ``phi_i`` of a clamped linear interpolation.

    Parameters
    ----------
    sched : casadi.SX
        Scalar scheduling variable.
    grid : ndarray, shape (N,)
        Strictly increasing grid points.
    """
    g = np.asarray(grid, dtype=float).ravel()
    if g.size == 0 or np.any(np.diff(g) <= 0):
        raise ValueError("gain-schedule grid must be non-empty and strictly increasing")
    if g.size == 1:
        return [ca.SX(1.0)]
    c = ca.fmin(ca.fmax(sched, g[0]), g[-1])
    weights = []
    for i in range(g.size):
        if i == 0:
            w = (g[1] - c) / (g[1] - g[0])
        elif i == g.size - 1:
            w = (c - g[i - 1]) / (g[i] - g[i - 1])
        else:
            w = ca.fmin((c - g[i - 1]) / (g[i] - g[i - 1]), (g[i + 1] - c) / (g[i + 1] - g[i]))
        weights.append(ca.fmax(w, 0.0))
    return weights


def interpolate_table(weights: list[ca.SX], table: np.ndarray) -> ca.SX:
    """Interpolate a table ``table[i, ...]`` (first axis = grid) with given weights.

    Entries that are equal at every grid point are emitted as plain constants, so a gain
    that is not scheduled costs nothing at run time.

    Returns
    -------
    casadi.SX
        Dense matrix of shape ``table.shape[1:]`` (a vector is returned as a column).
    """
    t = np.asarray(table, dtype=float)
    if t.shape[0] != len(weights):
        raise ValueError(f"table has {t.shape[0]} grid entries, schedule has {len(weights)}")
    shape = t.shape[1:] if t.ndim > 1 else ()
    if len(shape) == 0:
        shape2 = (1, 1)
    elif len(shape) == 1:
        shape2 = (shape[0], 1)
    else:
        shape2 = shape
    flat = t.reshape(t.shape[0], shape2[0], shape2[1])
    out = ca.SX.zeros(*shape2)
    for r in range(shape2[0]):
        for col in range(shape2[1]):
            vals = flat[:, r, col]
            if np.all(vals == vals[0]):
                out[r, col] = float(vals[0])
            else:
                acc = ca.SX(0.0)
                for wi, vi in zip(weights, vals, strict=True):
                    if vi != 0.0:
                        acc = acc + wi * float(vi)
                out[r, col] = acc
    return out
