"""Emit C for controller and closed-loop units (CasADi CodeGenerator) and compile them.

A *unit* is a set of CasADi SX functions sharing one prefix plus the hand-written C of
:mod:`vfa.codegen.c_templates` around them:

* :class:`ControllerUnit` ``vfa_<kind>``: a law's ``<P>_rhs(xc, y, zcmd, sched) -> (xc_dot,
  u)`` (on the law's state), ``<P>_out(xc, y, zcmd, sched) -> u`` and ``<P>_step(xc, y,
  zcmd, sched, h) -> (xc_next, u)`` (the compiled simulator's step between communication
  points, :mod:`vfa.codegen.held_step`; on the unit's state: the law's, plus the
  first-order hold's memory of ``y`` for a law with tuner groups), in double or single
  precision;
* :class:`ClosedLoopUnit` ``vfa_cl_<kind>``: the simulator's closed-loop Functions (built by
  ``vfa.sim.loop.closed_loop``, common subexpressions merged): ``<P>_step(X, r0, rh, r1, n, p,
  h) -> (X_next, k1)``, ``<P>_rhs``, ``<P>_log(X, r, n, p) -> sig`` and ``<P>_env(X, p)``,
  driven by ``<P>_run``.

Every unit is generated with the CodeGenerator options ``with_header`` (declarations in
``<P>_cg.h``), ``casadi_real = double`` (``float`` for a single-precision controller
unit), ``casadi_int = long long int`` (CasADi's default, mirrored by the ctypes
wrapper), ``with_mem = False`` (no memory-pool statics: the functions are pure SX, their
``_checkout`` is trivial), no ``main``. The generated functions take the
caller's ``arg``/``res``/``iw``/``w`` arrays (sizes from ``<P>_work``), so the libraries hold
no mutable state.

Examples
--------
>>> import numpy as np
>>> from vfa.controller.runtime import make_controller, LawMatrices
>>> M = LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.array([[1.0], [0.0]]),
...                 C=np.eye(2), Bz=np.array([[0.0], [-1.0]]), K=np.ones((1, 2)),
...                 L=np.eye(2), d=1)
>>> unit = ControllerUnit.from_law("vfa_demo", make_controller("baseline", M))
>>> unit.step.name_in()
['xc', 'y', 'zcmd', 'sched', 'h']
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
from vfa.controller.runtime import Law

from . import c_templates as T
from . import toolchain
from .held_step import held_step_functions, unit_state
from .precision import check_precision, real_type, to_single

#: CodeGenerator options used for every unit (see the module docstring).
CG_OPTIONS: dict[str, object] = {
    "with_header": True,
    "casadi_real": "double",
    "casadi_int": "long long int",
    "with_mem": False,
    "main": False,
    "verbose": False,
    "indent": 1,
}


#: Arithmetic CasADi operations counted as one flop each (:func:`operation_count`).
CHEAP_OPS = {ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_DIV, ca.OP_NEG, ca.OP_FABS, ca.OP_FMIN,
             ca.OP_FMAX, ca.OP_SQ, ca.OP_TWICE, ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE,
             ca.OP_NOT, ca.OP_AND, ca.OP_OR, ca.OP_IF_ELSE_ZERO, ca.OP_SIGN, ca.OP_INV}
_IGNORED_OPS = {ca.OP_CONST, ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_ASSIGN, ca.OP_PARAMETER}


def operation_count(f: ca.Function) -> dict[str, int]:
    """Flops (arithmetic) and other calls (sin, atan2, sqrt, exp, pow, ...) of an SX
    Function, from its instruction list (what the generated C executes)."""
    flops = other = 0
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op in _IGNORED_OPS:
            continue
        if op in CHEAP_OPS:
            flops += 1
        else:
            other += 1
    return {"flops": flops, "transcendental": other}


def _names(xs: Sequence[str]) -> str:
    return ", ".join(xs) if xs else "(none)"


def _work_sizes(funcs: Sequence[ca.Function]) -> dict[str, int]:
    return {
        "SZ_ARG": max(max(f.sz_arg() for f in funcs), 1),
        "SZ_RES": max(max(f.sz_res() for f in funcs), 1),
        "SZ_IW": max(max(f.sz_iw() for f in funcs), 1),
        "SZ_W": max(max(f.sz_w() for f in funcs), 1),
    }


def _c_array(values: np.ndarray) -> str:
    vals = np.asarray(values, dtype=float).ravel()
    if vals.size == 0:
        return "0.0"
    return ", ".join(repr(float(v)) for v in vals)


@dataclass(frozen=True)
class ControllerUnit:
    """A controller to generate: the law's continuous RHS, the control at the step start and
    one step of the compiled simulator's scheme between communication points
    (:func:`~vfa.codegen.held_step.held_step_functions`: held components sampled, ETDRK4
    on the exponential groups with a first-order hold of ``y``, RK4 with the inputs held
    otherwise), names, the unit's initial state (:func:`~vfa.codegen.held_step.unit_state`),
    precision.

    The one builder of every generated controller: the embedding library (``vfa codegen
    --design``, :func:`~vfa.codegen.build.build_library`), the FMU
    (:mod:`vfa.codegen.fmu`) and the flight-processor builds (:mod:`vfa.codegen.cross`).
    """

    prefix: str
    kind: str
    rhs: ca.Function
    out: ca.Function
    step: ca.Function
    xc0: tuple[float, ...]
    y_names: tuple[str, ...] = ()
    z_names: tuple[str, ...] = ()
    s_names: tuple[str, ...] = ("eta",)
    u_names: tuple[str, ...] = ()
    tables_hash: str = ""
    precision: str = "double"

    @staticmethod
    def from_law(prefix: str, law: Law, precision: str = "double") -> ControllerUnit:
        """The unit of a law: ``<P>_rhs`` (the law's ``rhs``), ``<P>_out`` and ``<P>_step``
        (:func:`~vfa.codegen.held_step.held_step_functions`), in ``precision``."""
        check_precision(precision)
        rhs = law.rhs
        rhs_n = ca.Function(f"{prefix}_rhs", rhs.sx_in(), rhs.call(rhs.sx_in()),
                            ["xc", "y", "zcmd", "sched"], ["xc_dot", "u"])
        out, step = held_step_functions(prefix, law)
        return ControllerUnit(prefix=prefix, kind=law.kind, rhs=rhs_n, out=out, step=step,
                              xc0=tuple(float(v) for v in unit_state(law)),
                              y_names=law.y_names,
                              z_names=law.z_names, u_names=law.u_names,
                              tables_hash=law.schedule_hash, precision=precision)

    @property
    def functions(self) -> list[ca.Function]:
        """The generated Functions (``rhs``, ``out``, ``step``)."""
        return [self.rhs, self.out, self.step]

    def sizes(self) -> dict[str, int]:
        """Vector sizes of the C API: ``NXC`` the unit's state (``step``, ``out``),
        ``NXC_LAW`` the law's (``rhs``; its first entries)."""
        return {"NXC": self.step.size1_in(0), "NXC_LAW": self.rhs.size1_in(0),
                "NY": self.rhs.size1_in(1), "NZ": self.rhs.size1_in(2),
                "NS": self.rhs.size1_in(3), "NU": self.rhs.size1_out(1)}

    def write_generated(self, src: Path) -> Path:
        """Write ``<P>_cg.c/.h`` (CasADi C of :attr:`functions`, ``casadi_real`` of the
        precision; single: float literals and libm, :func:`~vfa.codegen.precision.to_single`)
        into ``src``; the C file."""
        cg = ca.CodeGenerator(f"{self.prefix}_cg.c",
                              {**CG_OPTIONS, "casadi_real": real_type(self.precision)})
        for f in self.functions:
            cg.add(f)
        cg.generate(str(src) + "/")
        cg_c = src / f"{self.prefix}_cg.c"
        if self.precision == "single":
            cg_c.write_text(to_single(cg_c.read_text()))
        return cg_c

    def write(self, src: Path) -> list[Path]:
        """Write ``<P>_cg.c/.h`` (generated), ``<P>.h`` and ``<P>_api.c`` into ``src``."""
        cg_c = self.write_generated(src)
        subs = {"P": self.prefix, "KIND": self.kind, "TABLES_HASH": self.tables_hash or "n/a",
                "Y_NAMES": _names(self.y_names), "Z_NAMES": _names(self.z_names),
                "S_NAMES": _names(self.s_names), "U_NAMES": _names(self.u_names),
                "NXC0": max(len(self.xc0), 1), "NXC1": max(len(self.xc0), 1),
                "XC0": _c_array(self.xc0), "REAL": real_type(self.precision),
                **self.sizes(), **_work_sizes(self.functions)}
        (src / f"{self.prefix}.h").write_text(T.render(T.CONTROLLER_H, **subs))
        (src / f"{self.prefix}_api.c").write_text(T.render(T.CONTROLLER_API_C, **subs))
        return [cg_c, src / f"{self.prefix}_api.c"]

    def n_instructions(self) -> dict[str, int]:
        """CasADi instruction counts of the generated functions (a flop-count proxy)."""
        return {"rhs": self.rhs.n_instructions(), "out": self.out.n_instructions(),
                "step": self.step.n_instructions()}


@dataclass(frozen=True, eq=False)
class LoopFunctions:
    """The closed-loop Functions the compiled simulator runs (built by ``vfa.sim``).

    Attributes
    ----------
    step : ``(X, r0, rh, r1, n, p, h) -> (X_next, k1)``
    rhs : ``(X, r, n, p) -> Xdot``
    log : ``(X, r, n, p) -> sig``
    env : ``(X, p) -> env``
    env_offsets : (int, int)
        Offsets of the lower and upper envelope limits in ``p``.
    layout : dict
        JSON-ready layouts of every vector (written next to the sources).
    """

    step: ca.Function
    rhs: ca.Function
    log: ca.Function
    env: ca.Function
    env_offsets: tuple[int, int]
    layout: dict = field(default_factory=dict)
    digests: dict = field(default_factory=dict)

    def digest_of(self, name: str) -> str:
        """sha256 of the serialized Function ``name`` (precomputed or computed now)."""
        return self.digests.get(name) or hashlib.sha256(
            getattr(self, name).serialize().encode()).hexdigest()



@dataclass(frozen=True)
class ClosedLoopUnit:
    """A closed loop to generate: its Functions renamed with the unit prefix."""

    prefix: str
    kind: str
    fns: LoopFunctions

    @staticmethod
    def from_functions(prefix: str, kind: str, loop: LoopFunctions) -> ClosedLoopUnit:
        """The unit of ``loop`` (``env(X, p)`` feeds the driver's envelope check, whose lower
        and upper limits are ``p[env_offsets[0] + i]`` and ``p[env_offsets[1] + i]``)."""
        def renamed(f: ca.Function, name: str) -> ca.Function:
            return ca.Function(f"{prefix}_{name}", f.sx_in(), f.call(f.sx_in()),
                               f.name_in(), f.name_out())

        fns = LoopFunctions(**{k: renamed(getattr(loop, k), k)
                               for k in ("step", "rhs", "log", "env")},
                            env_offsets=tuple(loop.env_offsets), layout=dict(loop.layout),
                            digests=dict(loop.digests))
        return ClosedLoopUnit(prefix=prefix, kind=kind, fns=fns)

    def sizes(self) -> dict[str, int]:
        """Vector sizes of the C API."""
        f = self.fns
        return {"NX": f.rhs.size1_in(0), "NR": f.rhs.size1_in(1), "NN": f.rhs.size1_in(2),
                "NP": f.rhs.size1_in(3), "NLOG": f.log.size1_out(0),
                "NENV": f.env.size1_out(0)}

    def write(self, src: Path) -> list[Path]:
        """Write ``<P>_cg.c/.h``, ``<P>.h``, ``<P>_driver.c`` and ``<P>_layout.json``."""
        f = self.fns
        funcs = [f.rhs, f.step, f.log, f.env]
        cg = ca.CodeGenerator(f"{self.prefix}_cg.c", CG_OPTIONS)
        for fn in funcs:
            cg.add(fn)
        cg.generate(str(src) + "/")
        sizes = self.sizes()
        subs = {"P": self.prefix, "KIND": self.kind, "NZERO": max(sizes["NN"], 1), **sizes,
                "NENV1": max(sizes["NENV"], 1), "IP_ENV_LO": f.env_offsets[0],
                "IP_ENV_HI": f.env_offsets[1], **_work_sizes(funcs)}
        (src / f"{self.prefix}.h").write_text(T.render(T.CLOSED_LOOP_H, **subs))
        (src / f"{self.prefix}_driver.c").write_text(T.render(T.CLOSED_LOOP_DRIVER_C, **subs))
        (src / f"{self.prefix}_layout.json").write_text(
            json.dumps({"sizes": sizes, **f.layout}, indent=1, sort_keys=True))
        return [src / f"{self.prefix}_cg.c", src / f"{self.prefix}_driver.c"]

    def n_instructions(self) -> dict[str, int]:
        """CasADi instruction counts (a flop-count proxy) of rhs and one RK4 step."""
        f = self.fns
        return {"rhs": f.rhs.n_instructions(), "step": f.step.n_instructions(),
                "log": f.log.n_instructions()}


def write_status_header(src: Path) -> Path:
    """Write ``vfa_status.h`` (the shared return codes)."""
    path = src / "vfa_status.h"
    path.write_text(T.STATUS_H)
    return path


def build_library_files(name: str, sources: Sequence[Path], src_dir: Path, lib_dir: Path,
                        obj_dir: Path, extra_cflags: Sequence[str] = ()) -> dict[str, Path]:
    """Compile ``sources`` into ``lib<name>.a`` and ``lib<name>.so`` (``extra_cflags`` after
    :data:`~vfa.codegen.toolchain.CFLAGS`)."""
    for d in (lib_dir, obj_dir):
        d.mkdir(parents=True, exist_ok=True)
    objs = toolchain.compile_objects(sources, obj_dir, include_dirs=[src_dir],
                                     extra=extra_cflags)
    return {
        "static": toolchain.archive(objs, lib_dir / f"lib{name}.a"),
        "shared": toolchain.link_shared(objs, lib_dir / f"lib{name}.so"),
    }
