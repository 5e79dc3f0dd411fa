"""Floating-point precision of generated C: ``double`` (binary64) or ``single`` (binary32).

One idea: what changes in the generated C when the controller computes in single
precision - CasADi's ``casadi_real`` is ``float``, every floating literal carries the
``f`` suffix (no silent promotion of an expression to ``double``) and every libm call is
its single-precision variant (``sinf``, ``expf``, ``sqrtf``, ``fmaxf``, ...). The
interfaces around the controller (FMI variables, the report of a cross build) stay
``double``; values are converted once on the way in and out.

Examples
--------
>>> to_single("a0=1.2345678901234567e+00;\\n a2=sin(a1);\\n a3=casadi_fmax(a1,a3);")
'a0=1.2345678901234567e+00f;\\n a2=sinf(a1);\\n a3=casadi_fmax(a1,a3);'
>>> real_type("single")
'float'
"""

from __future__ import annotations

import re

__all__ = ["PRECISIONS", "real_type", "to_single", "check_precision", "check_single_law"]

#: Precision name -> C type of ``casadi_real``.
PRECISIONS: dict[str, str] = {"double": "double", "single": "float"}

#: libm functions CasADi's generated code and the hand-written C call (double versions).
LIBM = ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
        "asinh", "acosh", "atanh", "exp", "expm1", "log", "log10", "log1p", "sqrt", "cbrt",
        "pow", "fabs", "fmax", "fmin", "floor", "ceil", "fmod", "erf", "erfc", "hypot",
        "copysign", "round", "trunc", "remainder")

_CALL = re.compile(r"(?<![\w.])(" + "|".join(LIBM) + r")\s*\(")
_LITERAL = re.compile(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)"
                      r"(?![\w.])")
_COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)


def check_precision(precision: str) -> str:
    """``precision`` if known, else a ``ValueError`` naming the choices."""
    if precision not in PRECISIONS:
        raise ValueError(f"unknown precision {precision!r}; choose from {sorted(PRECISIONS)}")
    return precision


def check_single_law(law, precision: str, allow_unvalidated: bool = False) -> None:
    """Refuse ``precision="single"`` for a law with exponential tuner groups (rd3's
    (6.80)-(6.86), time scales ~4e6 gamma): measured, float breaks it - flown as a
    sampled-data controller on the 2990 s fig6-1b run at its 2 ms step (first-order hold of
    ``y``), the float library diverges at 272 s, 42 s after the first command, where the
    double library succeeds (codegen/README.md, "Single vs double precision in closed
    loop"). ``allow_unvalidated=True`` builds it anyway (measurements only)."""
    groups = getattr(law, "exponential", ())
    if precision == "single" and groups and not allow_unvalidated:
        raise ValueError(f"single precision breaks {law.name}: with its exponential tuner "
                         f"groups ({', '.join(g.rate for g in groups)}) the float controller "
                         "diverges on fig6-1b 42 s after the first command where double "
                         "flies (codegen/README.md); use double")


def real_type(precision: str) -> str:
    """The C type of ``casadi_real`` for ``precision``."""
    return PRECISIONS[check_precision(precision)]


def _code_to_single(code: str) -> str:
    code = _CALL.sub(lambda m: m.group(1) + "f(", code)
    return _LITERAL.sub(lambda m: m.group(1) + "f", code)


def to_single(c_source: str) -> str:
    """``c_source`` with floating literals suffixed ``f`` and libm calls replaced by their
    ``float`` variants (comments and preprocessor lines are left as they are)."""
    out, pos = [], 0
    for m in _COMMENT.finditer(c_source):
        out.append(_lines_to_single(c_source[pos:m.start()]))
        out.append(m.group(0))
        pos = m.end()
    out.append(_lines_to_single(c_source[pos:]))
    return "".join(out)


def _lines_to_single(code: str) -> str:
    return "".join(line if line.lstrip().startswith("#") else _code_to_single(line)
                   for line in code.splitlines(keepends=True))
