"""Allocation-free calls of CasADi Functions from the hot loop (``Function.buffer``).

A plain ``casadi.Function`` call from Python costs ~30 us (argument conversion to DM);
evaluating through a pre-bound buffer with numpy-owned memory costs ~0.5 us. The outputs
are views into arrays owned by the wrapper: copy them before the next call if kept.

Examples
--------
>>> import casadi as ca, numpy as np
>>> x = ca.SX.sym("x", 2)
>>> f = FastFunction(ca.Function("f", [x], [2 * x, ca.sum1(x)]))
>>> y, s = f(np.array([1.0, 2.0]))
>>> y.tolist(), float(s[0])
([2.0, 4.0], 3.0)
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .sxlock import SX_LOCK

__all__ = ["FastFunction"]


class FastFunction:
    """Wrap a dense-input ``casadi.Function`` for repeated numeric evaluation.

    Parameters
    ----------
    fun : casadi.Function
        Inputs and outputs must be dense column vectors (or scalars).
    """

    def __init__(self, fun: ca.Function) -> None:
        self.fun = fun
        with SX_LOCK:
            self._buf, self._eval = fun.buffer()
        self.inputs = [np.zeros(fun.nnz_in(i)) for i in range(fun.n_in())]
        self.outputs = [np.zeros(fun.nnz_out(i)) for i in range(fun.n_out())]
        for i in range(fun.n_in()):
            if fun.nnz_in(i) != fun.numel_in(i):
                raise ValueError(f"input {i} of {fun.name()} is sparse; FastFunction needs dense")
            self._buf.set_arg(i, memoryview(self.inputs[i]))
        for i in range(fun.n_out()):
            if fun.nnz_out(i) != fun.numel_out(i):
                raise ValueError(f"output {i} of {fun.name()} is sparse; FastFunction needs dense")
            self._buf.set_res(i, memoryview(self.outputs[i]))

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """Evaluate; returns the (reused) output arrays."""
        for dst, src in zip(self.inputs, args, strict=True):
            dst[:] = src
        self._eval()
        return self.outputs

    def evaluate(self) -> list[np.ndarray]:
        """Evaluate on the current contents of :attr:`inputs` (no copying in)."""
        self._eval()
        return self.outputs
