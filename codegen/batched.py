"""Lane-batched C of an SX Function: one call advances ``lanes`` independent evaluations.

The emitter walks the Function's SX algorithm (``instruction_id`` / ``_input`` /
``_output`` / ``_constant``) and writes one statement per instruction on GCC vector
variables (``typedef double vd __attribute__((vector_size(8 * lanes)))``): arithmetic as
vector operators (``vaddpd``/``vmulpd``/... on AVX2 with 4 lanes), every other operation
(``sin``, ``atan2``, ``sqrt``, ``fmax``, comparisons, ``if_else_zero``, ...) as a loop over
the lanes calling the same C function CasADi's scalar code calls. Inputs and outputs are
structure of arrays: element ``j`` of lane ``l`` of argument ``i`` is ``arg[i][j * lanes +
l]``. Each lane executes exactly the operations of the scalar Function in the same order,
compiled with the simulation libraries' flags (``-ffp-contract=off``: no FMA contraction),
so every lane's result is bitwise the scalar one (tested against the CasADi evaluation of
the same Function), and a lane holding NaN or inf (a diverging run) changes no other lane.

Only the operations the closed-loop steps use are emitted; any other refuses with its name.

Examples
--------
>>> import casadi as ca
>>> x = ca.SX.sym("x", 2)
>>> f = ca.Function("f", [x], [ca.vertcat(x[0] * x[1], ca.sin(x[0]))])
>>> src = emit_batched(f, "f4", lanes=4)
>>> "vector_size(32)" in src and "f4(const double* const* arg, double* const* res)" in src
True
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import casadi as ca
import numpy as np

from . import toolchain

__all__ = ["LANES", "emit_batched", "BatchedFunction", "batched_statements", "batched_helpers",
           "batched_function", "check_lanes"]

#: Lanes per call (AVX2: 4 doubles per vector register).
LANES = 4

_OP = {getattr(ca, k): k[3:] for k in dir(ca) if k.startswith("OP_")}
#: Binary operators emitted as vector operators.
_INFIX = {"ADD": "+", "SUB": "-", "MUL": "*", "DIV": "/"}
#: Operations emitted as a loop over the lanes: C expression of lane ``l`` (``{x}``,
#: ``{y}``: the operands' lane values), as CasADi's scalar C writes it.
_LANEWISE = {
    "SIN": "sin({x})", "COS": "cos({x})", "TAN": "tan({x})", "EXP": "exp({x})",
    "LOG": "log({x})", "SQRT": "sqrt({x})", "FABS": "fabs({x})", "ATAN": "atan({x})",
    "ASIN": "asin({x})", "ACOS": "acos({x})", "TANH": "tanh({x})",
    "ATAN2": "atan2({x}, {y})", "FMAX": "fmax({x}, {y})", "FMIN": "fmin({x}, {y})",
    "LT": "{x} < {y}", "LE": "{x} <= {y}", "EQ": "{x} == {y}", "NE": "{x} != {y}",
    "NOT": "!{x}", "IF_ELSE_ZERO": "{x} ? {y} : 0", "FLOOR": "floor({x})",
    "CEIL": "ceil({x})",
}
_BINARY = {"ATAN2", "FMAX", "FMIN", "LT", "LE", "EQ", "NE", "IF_ELSE_ZERO"}


def _const(c: float) -> str:
    if math.isnan(c):
        return "NAN"
    if math.isinf(c):
        return "INFINITY" if c > 0 else "-INFINITY"
    return repr(float(c))


def check_lanes(lanes: int) -> int:
    """``lanes`` as an int, refused unless a power of two (a GCC vector width)."""
    L = int(lanes)
    if L < 1 or L & (L - 1):
        raise ValueError(f"lanes must be a power of two, got {lanes}")
    return L


def batched_statements(f: ca.Function, lanes: int) -> tuple[list[str], set[str]]:
    """The statements of ``f`` on ``lanes`` lanes (one per SX instruction, on ``vd``
    variables ``a0 ...``, reading ``arg`` and writing ``res``) and the lane-wise operations
    they call (``v_<op>``, defined by :func:`batched_helpers`)."""
    if not f.is_a("SXFunction"):
        raise ValueError(f"batched C needs an SX Function, {f.name()!r} is not one")
    L = check_lanes(lanes)
    splat = lambda v: "(vd){" + ", ".join([v] * L) + "}"  # noqa: E731
    body: list[str] = []
    used: set[str] = set()
    for k in range(f.n_instructions()):
        op = _OP.get(f.instruction_id(k), "?")
        i = f.instruction_input(k)
        o = f.instruction_output(k)
        if op == "INPUT":
            body.append(f"memcpy(&a{o[0]}, arg[{i[0]}] + {i[1] * L}, sizeof(vd));")
        elif op == "OUTPUT":
            body.append(f"memcpy(res[{o[0]}] + {o[1] * L}, &a{i[0]}, sizeof(vd));")
        elif op == "CONST":
            body.append(f"a{o[0]} = {splat(_const(f.instruction_constant(k)))};")
        elif op == "ASSIGN":
            body.append(f"a{o[0]} = a{i[0]};")
        elif op in _INFIX:
            body.append(f"a{o[0]} = a{i[0]} {_INFIX[op]} a{i[1]};")
        elif op == "NEG":
            body.append(f"a{o[0]} = -a{i[0]};")
        elif op == "SQ":
            body.append(f"a{o[0]} = a{i[0]} * a{i[0]};")
        elif op == "TWICE":
            body.append(f"a{o[0]} = {splat('2.')} * a{i[0]};")
        elif op in _LANEWISE:
            used.add(op)
            args = f"a{i[0]}, a{i[1]}" if op in _BINARY else f"a{i[0]}"
            body.append(f"a{o[0]} = v_{op.lower()}({args});")
        else:
            raise NotImplementedError(f"batched C: SX operation OP_{op} of {f.name()!r} is "
                                      "not supported")
    return body, used


def batched_helpers(lanes: int, used: set[str]) -> list[str]:
    """The includes, the ``vd`` vector type and the lane-wise operations ``used``."""
    L = check_lanes(lanes)
    helpers = ["#include <math.h>", "#include <string.h>",
               f"__extension__ typedef double vd __attribute__((vector_size({8 * L})));"]
    for op in sorted(used):
        sig = "vd x, vd y" if op in _BINARY else "vd x"
        expr = _LANEWISE[op].format(x="x[l]", y="y[l]")
        helpers.append(f"static inline vd v_{op.lower()}({sig}) {{\n  vd r;\n"
                       f"  for (int l = 0; l < {L}; ++l) r[l] = {expr};\n  return r;\n}}")
    return helpers


def batched_function(f: ca.Function, name: str, body: list[str]) -> list[str]:
    """``void name(const double* const* arg, double* const* res)`` around ``body``
    (:func:`batched_statements` of ``f``)."""
    decl = ", ".join(f"a{j}" for j in range(max(f.sz_w(), 1)))
    return [f"void {name}(const double* const* arg, double* const* res);",
            f"void {name}(const double* const* arg, double* const* res) {{",
            f"  vd {decl};", *("  " + s for s in body), "}"]


def emit_batched(f: ca.Function, name: str, lanes: int = LANES) -> str:
    """C source of ``void name(const double* const* arg, double* const* res)`` evaluating
    the SX Function ``f`` on ``lanes`` lanes (module docstring)."""
    L = check_lanes(lanes)
    body, used = batched_statements(f, L)
    return "\n".join([
        f"/* {name}: {f.name()} on {L} lanes (vfa.codegen.batched) */",
        *batched_helpers(L, used), *batched_function(f, name, body),
        f"void {name}_repeat(long long n, double* const* io, const double* const* arg,"
        " double* const* res);",
        "/* n calls, output 0 fed back as input 0 (timing without the caller's overhead) */",
        f"void {name}_repeat(long long n, double* const* io, const double* const* arg,"
        " double* const* res) {",
        f"  for (long long k = 0; k < n; ++k) {{ {name}(arg, res);"
        f" memcpy(io[0], res[0], sizeof(double) * {f.nnz_out(0) * L}); }}",
        "}", ""])


class BatchedFunction:
    """A compiled :func:`emit_batched` library: ``bf(inputs)`` with ``inputs[i]`` of shape
    ``(lanes, nnz_in(i))`` returns the outputs as ``(lanes, nnz_out(j))`` arrays.

    The library is built in ``build_dir`` (``lib<name>.so`` next to ``<name>.c``) and reused
    when the C text there (flags included) is the one this Function emits.

    Examples
    --------
    >>> import casadi as ca, tempfile
    >>> x = ca.SX.sym("x", 2)
    >>> f = ca.Function("f", [x], [ca.vertcat(x[0] * x[1], ca.fmax(x[0], 0.5))])
    >>> with tempfile.TemporaryDirectory() as d:
    ...     bf = BatchedFunction(f, d, lanes=4)
    ...     out = bf([np.arange(8.0).reshape(4, 2)])[0]
    >>> out[:, 0].tolist(), out[:, 1].tolist()
    ([0.0, 6.0, 20.0, 42.0], [0.5, 2.0, 4.0, 6.0])
    """

    def __init__(self, f: ca.Function, build_dir, lanes: int = LANES,
                 name: str | None = None):
        self.f, self.lanes = f, int(lanes)
        self.name = name or f"vfa_batched_{f.name()}_{self.lanes}"
        d = Path(build_dir)
        d.mkdir(parents=True, exist_ok=True)
        src, lib = d / f"{self.name}.c", d / f"lib{self.name}.so"
        text = emit_batched(f, self.name, self.lanes)
        flags = "/* cflags: " + " ".join(toolchain.CFLAGS + toolchain.sim_cflags()) + " */\n"
        if not (lib.exists() and src.exists() and src.read_text() == flags + text):
            src.write_text(flags + text)   # a library built from other text is rebuilt
            objs = toolchain.compile_objects([src], d, extra=toolchain.sim_cflags())
            toolchain.link_shared(objs, lib)
        self.path = lib
        self._lib = ctypes.CDLL(str(self.path))
        self._fn = getattr(self._lib, self.name)
        self._rep = getattr(self._lib, f"{self.name}_repeat")
        self._rep.argtypes = [ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p,
                              ctypes.c_void_p]

    def _soa(self, inputs) -> list[np.ndarray]:
        f, L = self.f, self.lanes
        if len(inputs) != f.n_in():
            raise ValueError(f"{f.name()} takes {f.n_in()} inputs, got {len(inputs)}")
        out = []
        for i, a in enumerate(inputs):
            a = np.asarray(a, dtype=float)
            if a.shape != (L, f.nnz_in(i)):
                raise ValueError(f"input {f.name_in(i)!r}: shape {a.shape}, expected "
                                 f"({L}, {f.nnz_in(i)})")
            out.append(np.ascontiguousarray(a.T))
        return out

    @staticmethod
    def _ptrs(arrays) -> ctypes.Array:
        return (ctypes.c_void_p * len(arrays))(*[a.ctypes.data for a in arrays])

    def __call__(self, inputs) -> list[np.ndarray]:
        args = self._soa(inputs)
        res = [np.empty((self.f.nnz_out(j), self.lanes)) for j in range(self.f.n_out())]
        self._fn(self._ptrs(args), self._ptrs(res))
        return [r.T.copy() for r in res]

    def repeat(self, n: int, inputs) -> None:
        """``n`` calls in C, output 0 fed back as input 0 (a timing loop)."""
        args = self._soa(inputs)
        res = [np.empty((self.f.nnz_out(j), self.lanes)) for j in range(self.f.n_out())]
        self._rep(int(n), self._ptrs(args[:1]), self._ptrs(args), self._ptrs(res))
