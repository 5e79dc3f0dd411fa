"""Dense exact Jacobians of a large CasADi Function by batched reverse-mode AD.

``ca.jacobian`` on an SX graph of ``G`` nodes with ``k`` dense output rows builds a graph of
about ``k G`` nodes (50 million at 700 states). :class:`ReverseJacobian` instead builds the
Function's ``reverse(batch)`` derivative once (``batch G`` nodes) and evaluates it on the
identity seeds, ``batch`` output rows at a time: exact to round-off (it is AD, not finite
differences) at a fraction of the memory.

Examples
--------
>>> import casadi as ca, numpy as np
>>> x = ca.SX.sym("x", 3)
>>> f = ca.Function("f", [x], [ca.vertcat(x[0] * x[1], ca.sin(x[2]))])
>>> ReverseJacobian(f, batch=1)(np.array([2.0, 3.0, 0.0])).tolist()
[[3.0, 2.0, 0.0], [0.0, 0.0, 1.0]]
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from vfa.model.sxlock import SX_LOCK

__all__ = ["ReverseJacobian"]


class ReverseJacobian:
    """Full Jacobian of all outputs (stacked) w.r.t. all inputs (stacked) of ``fun``.

    Parameters
    ----------
    fun : casadi.Function
        Dense column-vector inputs and outputs.
    batch : int
        Adjoint directions per evaluation.
    """

    def __init__(self, fun: ca.Function, batch: int = 16) -> None:
        self.fun = fun
        self.batch = batch
        with SX_LOCK:
            self.rev = fun.reverse(batch)
        self.n_in = [fun.nnz_in(i) for i in range(fun.n_in())]
        self.n_out = [fun.nnz_out(i) for i in range(fun.n_out())]

    def __call__(self, *args: np.ndarray) -> np.ndarray:
        """``J`` of shape ``(sum n_out, sum n_in)`` at ``args``."""
        outs = [np.array(o).ravel() for o in self.fun(*args)] if self.fun.n_out() > 1 else \
            [np.array(self.fun(*args)).ravel()]
        rows, b = sum(self.n_out), self.batch
        J = np.zeros((rows, sum(self.n_in)))
        starts = np.cumsum([0, *self.n_out])
        cols = np.cumsum([0, *self.n_in])
        for r0 in range(0, rows, b):
            seeds = [np.zeros((n, b)) for n in self.n_out]
            for j in range(min(b, rows - r0)):
                o = int(np.searchsorted(starts, r0 + j, side="right") - 1)
                seeds[o][r0 + j - starts[o], j] = 1.0
            res = self.rev(*args, *outs, *seeds)
            res = res if isinstance(res, list | tuple) else [res]
            nb = min(b, rows - r0)
            for i, sens in enumerate(res):
                J[r0:r0 + nb, cols[i]:cols[i + 1]] = np.array(sens)[:, :nb].T
        return J
