"""Matrix-vector products of the laws: large constant matrices as looped calls.

CasADi's SX code generation unrolls a product ``M v`` into one statement per nonzero of
``M``. For the observer matrices of a large design model (``n_m = 82`` at 700 plant states,
issue 16) that is tens of thousands of statements per product, repeated at every
Runge-Kutta stage: megabytes of C and minutes of ``gcc``. :func:`product` keeps small
products as they are (every 3-wing VFA law is unchanged, bit for bit) and turns a product
with a large *constant* ``M`` (at least :data:`LOOPED_MIN_NONZEROS` nonzeros) into a call of
an MX Function ``v -> M v`` (an SX call node, ``never_inline``): the generated C holds ``M``
once as a constant array and loops over it, in every backend the same Function.

Examples
--------
>>> import casadi as ca, numpy as np
>>> M = ca.SX(ca.DM(np.arange(1.0, 1601.0).reshape(40, 40)))
>>> v = ca.SX.sym("v", 40)
>>> f = ca.Function("f", [v], [product(M, v)])
>>> unrolled = ca.Function("g", [v], [ca.mtimes(M, v)])
>>> f.n_instructions(), unrolled.n_instructions(), float(f(np.ones(40))[0])
(81, 4837, 820.0)
"""

from __future__ import annotations

import hashlib

import casadi as ca
import numpy as np

__all__ = ["LOOPED_MIN_NONZEROS", "product"]

#: Constant matrices with at least this many nonzeros are multiplied by a looped call.
LOOPED_MIN_NONZEROS = 1024
#: Matrices with at least this many rows loop over columns (:func:`_column_sum`); wider ones
#: (an output map of a few rows over hundreds of states) use ``casadi_mtimes``. Measured on
#: Zen 3 (gcc 12, ``-O2 -fvect-cost-model=dynamic``), ``M v`` over 697 columns: 2 rows
#: 1.3 us ``casadi_mtimes`` vs 2.1 us column loop, 11 rows 8.1 vs 2.2 us.
COLUMN_SUM_MIN_ROWS = 8

_CALLS: dict[tuple, ca.Function] = {}


def _looped(M: ca.DM, cols: int) -> ca.Function:
    """The MX Function ``v -> M v`` of a constant ``M`` (cached by content)."""
    dense = np.asarray(M.full())
    key = (dense.shape, cols, hashlib.sha256(dense.tobytes()).hexdigest()[:16],
           hashlib.sha256(np.asarray(M.sparsity().get_triplet()).tobytes()).hexdigest()[:8])
    if key not in _CALLS:
        v = ca.MX.sym("v", M.size2(), cols)
        Mv = _column_sum(M, v) if M.size1() >= COLUMN_SUM_MIN_ROWS else ca.mtimes(M, v)
        _CALLS[key] = ca.Function(f"mv_{key[2]}", [v], [Mv], ["v"], ["Mv"])
    return _CALLS[key]


def _column_sum(M: ca.DM, v: ca.MX) -> ca.MX:
    """``sum_j M[:, j] v[j, :]``: one contiguous loop per column in the generated C (an
    ``axpy`` the compiler vectorizes), about twice as fast as ``casadi_mtimes``' sparse
    kernel with its row indirection; empty columns are skipped."""
    cols = [j for j in range(M.size2()) if M[:, j].nnz()]
    if not cols:
        return ca.MX.zeros(M.size1(), v.size2())
    acc = None
    for j in cols:
        term = ca.mtimes(ca.DM(M[:, j]), v[j, :])
        acc = term if acc is None else acc + term
    return acc


def product(M, v):
    """``M v`` (``ca.mtimes``), as a looped call when ``M`` is a large SX constant.

    Parameters
    ----------
    M : casadi.SX or casadi.DM or ndarray
        The matrix (an SX from :meth:`~.schedule.GainSchedule.at`: constant entries for a
        fixed gain, expressions of the scheduling variable for a scheduled one).
    v : casadi.SX
        The vector (or matrix) it multiplies.

    Returns
    -------
    casadi.SX
    """
    if (isinstance(v, ca.SX) and isinstance(M, ca.SX | ca.DM)
            and M.nnz() >= LOOPED_MIN_NONZEROS and (isinstance(M, ca.DM) or M.is_constant())):
        Md = M if isinstance(M, ca.DM) else ca.evalf(M)
        return _looped(Md, v.size2()).call([v], False, True)[0]
    return ca.mtimes(M, v)
