"""exp and sin of an array with the C library's functions (``math``), element by element.

One idea: the exogenous signals of a run (shaped commands, sinusoids) are evaluated with the
same functions the generated C (``controller_demo``) and CasADi's virtual machine call, so
the input tables do not depend on which SIMD code NumPy dispatches to on this CPU. NumPy's
``np.exp`` on an AVX-512 CPU is 1 ulp away from the C library's ``exp`` at about 5 % of
the points (755 of 16,001 on the 40 s command grid of fig6-1b), and a loop excited by a
sinusoid amplifies such differences to 3.6e-9 of max |u| within 40 s.

Examples
--------
>>> import math
>>> bool(libm_exp(np.array([0.0, -1.5]))[1] == math.exp(-1.5))
True
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["libm_exp", "libm_sin"]


def libm_exp(x: np.ndarray) -> np.ndarray:
    """``exp`` of every element (the C library's ``exp``)."""
    a = np.asarray(x, dtype=float)
    return np.fromiter(map(math.exp, a.ravel()), float, a.size).reshape(a.shape)


def libm_sin(x: np.ndarray) -> np.ndarray:
    """``sin`` of every element (the C library's ``sin``)."""
    a = np.asarray(x, dtype=float)
    return np.fromiter(map(math.sin, a.ravel()), float, a.size).reshape(a.shape)
