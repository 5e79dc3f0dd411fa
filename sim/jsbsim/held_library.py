"""The held controller step of a law as one CasADi Function and as compiled C (ctypes).

JSBSim sees the controller only between its own steps, so the measurements, commands and
scheduling variable are held over a step: the step of :mod:`vfa.codegen.held_step` (the
law's held components sampled at the step start, ``Law.sample``, then one ETDRK4 step,
exact on the law's exponential groups, e.g. the rd3 tuners (6.80)-(6.86)). This module
merges its ``out`` and ``step`` into one Function

    ``held(xc, y, zcmd, sched, h) -> (xc_next, u)``

(the signature of :class:`vfa.codegen.generate.ControllerUnit`'s RK4 step). The Python
backend evaluates it with CasADi's virtual machine (:class:`vfa.model.fastcall.FastFunction`),
the compiled backend calls the C that CasADi generates from the *same* Function, compiled by
:mod:`vfa.codegen.toolchain` into ``<build_dir>/held-<kind>-<key12>/`` (content-hash cached,
``nm`` hygiene checked) and called through ctypes.

Examples
--------
>>> import numpy as np
>>> from vfa.controller.runtime import make_controller, LawMatrices
>>> M = LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.array([[1.0], [0.0]]),
...                 C=np.eye(2), Bz=np.array([[0.0], [-1.0]]), K=np.ones((1, 2)),
...                 L=np.eye(2), d=1)
>>> f = held_function("vfa_demo", make_controller("baseline", M))
>>> f.name_in(), f.name_out()
(['xc', 'y', 'zcmd', 'sched', 'h'], ['xc_next', 'u'])
"""

from __future__ import annotations

import ctypes as C
import os
import shutil
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
from vfa.codegen import toolchain
from vfa.codegen.generate import CG_OPTIONS
from vfa.codegen.held_step import held_step_functions
from vfa.codegen.wrapper import load_library
from vfa.controller.runtime import Law
from vfa.model.sxlock import SX_LOCK

__all__ = ["held_function", "CompiledHeldStep"]

_DBL_P = C.POINTER(C.c_double)


def held_function(prefix: str, law: Law) -> ca.Function:
    """``<prefix>_held(xc, y, zcmd, sched, h) -> (xc_next, u)`` of ``law`` (module docstring)."""
    out, step = held_step_functions(prefix, law)
    with SX_LOCK:
        args = [ca.SX.sym(n, step.size1_in(i)) for i, n in enumerate(step.name_in())]
        xn = step(*args)
        u = out(*args[:4])
        return ca.Function(f"{prefix}_held", args, [ca.cse(xn), ca.cse(u)],
                           step.name_in(), ["xc_next", "u"])


class CompiledHeldStep:
    """The generated C of :func:`held_function`, called through ctypes with preallocated
    buffers: fill :attr:`y`, :attr:`z`, call :meth:`step` (0, or 1 on a non-finite state),
    read :attr:`u`; :attr:`xc` advances one step.

    Parameters
    ----------
    law : Law
    h : float
        The step (s), held by the library's caller.
    build_dir : path
        Cache directory; ``held-<kind>-<key12>/`` is reused when its key matches.
    """

    def __init__(self, law: Law, h: float, build_dir: str | Path):
        name = f"vfa_held_{law.kind}"
        fun = held_function(name, law)
        with SX_LOCK:
            ser = fun.serialize()
        key = toolchain.content_hash({"function": ser, "cflags": list(toolchain.CFLAGS),
                                      "casadi": ca.__version__, "cc": toolchain.find_compiler()})
        out = Path(build_dir) / f"held-{law.kind}-{key[:12]}"
        so = out / f"lib{name}_{key[:12]}.so"
        if not so.exists():
            _compile(fun, name, out, so)
        self.library = str(so)
        lib = load_library(so)
        self._fn = getattr(lib, fun.name())
        self._fn.restype = C.c_int
        self._fn.argtypes = [C.POINTER(_DBL_P), C.POINTER(_DBL_P), C.c_void_p, C.c_void_p,
                             C.c_int]
        self.xc = np.array(law.initial_state(), dtype=float)
        self.y = np.zeros(fun.nnz_in(1))
        self.z = np.zeros(fun.nnz_in(2))
        self._s = np.zeros(fun.nnz_in(3))
        self._h = np.array([float(h)])
        self._next = np.zeros(fun.nnz_out(0))
        self.u = np.zeros(fun.nnz_out(1))
        self._iw = np.zeros(max(fun.sz_iw(), 1), dtype=np.int64)
        self._w = np.zeros(max(fun.sz_w(), 1))
        ins = [self.xc, self.y, self.z, self._s, self._h]
        arg = (_DBL_P * max(fun.sz_arg(), len(ins)))(*[a.ctypes.data_as(_DBL_P) for a in ins])
        res = (_DBL_P * max(fun.sz_res(), 2))(self._next.ctypes.data_as(_DBL_P),
                                              self.u.ctypes.data_as(_DBL_P))
        self._call = (arg, res, self._iw.ctypes.data, self._w.ctypes.data, 0)

    def step(self) -> int:
        """``u`` at the current state (into :attr:`u`); the state advances one step."""
        if self._fn(*self._call) != 0:
            return 1
        self.xc[:] = self._next
        return 0 if np.isfinite(self._next).all() else 1


def _compile(fun: ca.Function, name: str, out: Path, so: Path) -> None:
    """Generate and compile ``fun`` into ``so`` (atomically: a temporary directory renamed)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=out.name + ".", dir=out.parent))
    try:
        src = tmp / "src"
        src.mkdir()
        with SX_LOCK:
            cg = ca.CodeGenerator(f"{name}.c", dict(CG_OPTIONS))
            cg.add(fun)
            cg.generate(str(src) + "/")
        objs = toolchain.compile_objects([src / f"{name}.c"], tmp, include_dirs=[src])
        toolchain.link_shared(objs, tmp / so.name)
        bad = toolchain.hygiene_violations(tmp / so.name)
        if bad:
            raise RuntimeError("generated held step violates the embedded rules: "
                               + "; ".join(bad))
        try:
            os.rename(tmp, out)
        except OSError:              # another process built the same key
            if not so.exists():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
