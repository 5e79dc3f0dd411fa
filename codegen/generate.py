"""Emit C for controller and closed-loop units (CasADi CodeGenerator) and compile them.

A *unit* is a set of CasADi SX functions sharing one prefix plus the hand-written C of
:mod:`vfa.codegen.c_templates` around them:

* :class:`ControllerUnit` ``vfa_<kind>``: ``<P>_rhs(xc, y, zcmd, sched) -> (xc_dot, u)`` and
  ``<P>_step(xc, y, zcmd, sched, h) -> (xc_next, u)`` (one RK4 step, inputs held);
* :class:`ClosedLoopUnit` ``vfa_cl_<kind>``: ``<P>_step(X, r0, rh, r1, n, p, h) ->
  (X_next, k1)`` (one RK4 step of plant + controller with the exogenous signals at ``t``,
  ``t+h/2``, ``t+h``, and the first stage derivative for the divergence check; common
  subexpressions merged with ``casadi.cse``),
  ``<P>_rhs``, ``<P>_log(X, r, n, p) -> sig`` and ``<P>_env(X, p)`` (envelope quantities),
  driven by ``<P>_run``.

Every unit is generated with the CodeGenerator options ``with_header`` (declarations in
``<P>_cg.h``), ``casadi_real = double``, ``casadi_int = long long int`` (CasADi's default,
mirrored by the ctypes wrapper), ``with_mem = False`` (no memory-pool statics: the functions
are pure SX, their ``_checkout`` is trivial), no ``main``. The generated functions take the
caller's ``arg``/``res``/``iw``/``w`` arrays (sizes from ``<P>_work``), so the libraries hold
no mutable state.

Examples
--------
>>> import casadi as ca
>>> x = ca.SX.sym("x", 1)
>>> unit = ControllerUnit.from_rhs("vfa_demo", "demo", ca.Function(
...     "f", [x, ca.SX.sym("y", 1), ca.SX.sym("z", 1), ca.SX.sym("s", 1)], [-x, x]),
...     xc0=[0.0])
>>> unit.step.name_in()
['xc', 'y', 'zcmd', 'sched', 'h']
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from . import c_templates as T
from . import toolchain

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


def rk4(f, x, h, *stage_args, with_k1: bool = False):
    """Symbolic classical RK4 step ``x + h/6 (k1 + 2 k2 + 2 k3 + k4)``.

    ``stage_args`` are triples ``(a0, ah, a1)`` of the time-varying arguments at ``t``,
    ``t + h/2`` and ``t + h``, or single values held over the step. ``f(x, *args)`` returns
    the state derivative. The stage order and the combination ``k2 + k3``, ``2 (.)``,
    ``+ k1 + k4``, ``h/6 (.)`` follow ``vfa.sim.integrate`` / ``vfa.sim.simulate``.
    With ``with_k1`` the first stage derivative is returned as well.
    """
    def at(j):
        return [a[j] if isinstance(a, tuple) else a for a in stage_args]

    h2 = 0.5 * h
    k1 = f(x, *at(0))
    k2 = f(k1 * h2 + x, *at(1))
    k3 = f(k2 * h2 + x, *at(1))
    k4 = f(k3 * h + x, *at(2))
    xn = x + (((k2 + k3) * 2.0 + k1) + k4) * (h / 6.0)
    return (xn, k1) if with_k1 else xn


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
    """A controller to generate: continuous RHS, one RK4 step, names, initial state."""

    prefix: str
    kind: str
    rhs: ca.Function
    step: ca.Function
    xc0: tuple[float, ...]
    y_names: tuple[str, ...] = ()
    z_names: tuple[str, ...] = ()
    s_names: tuple[str, ...] = ("eta",)
    u_names: tuple[str, ...] = ()
    tables_hash: str = ""

    @staticmethod
    def from_rhs(prefix: str, kind: str, rhs: ca.Function, xc0, **kw) -> ControllerUnit:
        """Build the unit from ``rhs(xc, y, zcmd, sched) -> (xc_dot, u)`` (RK4 added)."""
        xc = ca.SX.sym("xc", rhs.size1_in(0))
        y = ca.SX.sym("y", rhs.size1_in(1))
        z = ca.SX.sym("zcmd", rhs.size1_in(2))
        s = ca.SX.sym("sched", rhs.size1_in(3))
        h = ca.SX.sym("h")
        rhs_n = ca.Function(f"{prefix}_rhs", [xc, y, z, s], rhs(xc, y, z, s),
                            ["xc", "y", "zcmd", "sched"], ["xc_dot", "u"])
        u0 = rhs_n(xc, y, z, s)[1]
        xn = rk4(lambda x: rhs_n(x, y, z, s)[0], xc, h)
        step = ca.Function(f"{prefix}_step", [xc, y, z, s, h], [ca.cse(xn), ca.cse(u0)],
                           ["xc", "y", "zcmd", "sched", "h"], ["xc_next", "u"])
        return ControllerUnit(prefix=prefix, kind=kind, rhs=rhs_n, step=step,
                              xc0=tuple(float(v) for v in np.ravel(xc0)), **kw)

    def sizes(self) -> dict[str, int]:
        """Vector sizes of the C API."""
        return {"NXC": self.rhs.size1_in(0), "NY": self.rhs.size1_in(1),
                "NZ": self.rhs.size1_in(2), "NS": self.rhs.size1_in(3),
                "NU": self.rhs.size1_out(1)}

    def write(self, src: Path) -> list[Path]:
        """Write ``<P>_cg.c/.h`` (generated), ``<P>.h`` and ``<P>_api.c`` into ``src``."""
        cg = ca.CodeGenerator(f"{self.prefix}_cg.c", CG_OPTIONS)
        cg.add(self.rhs)
        cg.add(self.step)
        cg.generate(str(src) + "/")
        subs = {"P": self.prefix, "KIND": self.kind, "TABLES_HASH": self.tables_hash or "n/a",
                "Y_NAMES": _names(self.y_names), "Z_NAMES": _names(self.z_names),
                "S_NAMES": _names(self.s_names), "U_NAMES": _names(self.u_names),
                "NXC0": max(len(self.xc0), 1), "XC0": _c_array(self.xc0),
                **self.sizes(), **_work_sizes([self.rhs, self.step])}
        (src / f"{self.prefix}.h").write_text(T.render(T.CONTROLLER_H, **subs))
        (src / f"{self.prefix}_api.c").write_text(T.render(T.CONTROLLER_API_C, **subs))
        return [src / f"{self.prefix}_cg.c", src / f"{self.prefix}_api.c"]

    def n_instructions(self) -> dict[str, int]:
        """CasADi instruction counts of the generated functions (a flop-count proxy)."""
        return {"rhs": self.rhs.n_instructions(), "step": self.step.n_instructions()}


@dataclass(frozen=True)
class ClosedLoopUnit:
    """A closed loop to generate: ``rhs(X, r, n, p) -> Xdot`` and ``log(X, r, n, p)``."""

    prefix: str
    kind: str
    rhs: ca.Function
    log: ca.Function
    step: ca.Function
    env: ca.Function
    ip_env: int
    layout: dict = field(default_factory=dict)

    @staticmethod
    def from_rhs(prefix: str, kind: str, rhs: ca.Function, log: ca.Function,
                 env: ca.Function, ip_env: int, layout: dict | None = None) -> ClosedLoopUnit:
        """Add the RK4 step (exogenous ``r`` at three stage times, ``n``, ``p`` held).

        ``env(X, p) -> [V, alpha, q, eta]`` feeds the driver's envelope check, whose limits
        are ``p[ip_env : ip_env + 5]``.
        """
        nx, nr, nn, npar = (rhs.size1_in(i) for i in range(4))
        X = ca.SX.sym("X", nx)
        r0, rh, r1 = (ca.SX.sym(f"r{j}", nr) for j in ("0", "h", "1"))
        n = ca.SX.sym("n", nn)
        p = ca.SX.sym("p", npar)
        h = ca.SX.sym("h")
        xn, k1 = rk4(lambda x, r: rhs(x, r, n, p), X, h, (r0, rh, r1), with_k1=True)
        step = ca.Function(f"{prefix}_step", [X, r0, rh, r1, n, p, h], [ca.cse(xn), ca.cse(k1)],
                           ["X", "r0", "rh", "r1", "n", "p", "h"], ["X_next", "k1"])
        rhs_n = ca.Function(f"{prefix}_rhs", [X, r0, n, p], [rhs(X, r0, n, p)],
                            ["X", "r", "n", "p"], ["Xdot"])
        log_n = ca.Function(f"{prefix}_log", [X, r0, n, p], [log(X, r0, n, p)],
                            ["X", "r", "n", "p"], ["sig"])
        env_n = ca.Function(f"{prefix}_env", [X, p], [env(X, p)], ["X", "p"], ["env"])
        if env_n.size1_out(0) != 4:
            raise ValueError("env must return [V, alpha, q, eta]")
        return ClosedLoopUnit(prefix=prefix, kind=kind, rhs=rhs_n, log=log_n, step=step,
                              env=env_n, ip_env=int(ip_env), layout=dict(layout or {}))

    def sizes(self) -> dict[str, int]:
        """Vector sizes of the C API."""
        return {"NX": self.rhs.size1_in(0), "NR": self.rhs.size1_in(1),
                "NN": self.rhs.size1_in(2), "NP": self.rhs.size1_in(3),
                "NLOG": self.log.size1_out(0)}

    def write(self, src: Path) -> list[Path]:
        """Write ``<P>_cg.c/.h``, ``<P>.h``, ``<P>_driver.c`` and ``<P>_layout.json``."""
        cg = ca.CodeGenerator(f"{self.prefix}_cg.c", CG_OPTIONS)
        cg.add(self.rhs)
        cg.add(self.step)
        cg.add(self.log)
        cg.add(self.env)
        cg.generate(str(src) + "/")
        sizes = self.sizes()
        subs = {"P": self.prefix, "KIND": self.kind, "NZERO": max(sizes["NN"], 1), **sizes,
                "IP_ENV": self.ip_env,
                **_work_sizes([self.rhs, self.step, self.log, self.env])}
        (src / f"{self.prefix}.h").write_text(T.render(T.CLOSED_LOOP_H, **subs))
        (src / f"{self.prefix}_driver.c").write_text(T.render(T.CLOSED_LOOP_DRIVER_C, **subs))
        (src / f"{self.prefix}_layout.json").write_text(
            json.dumps({"sizes": sizes, **self.layout}, indent=1, sort_keys=True))
        return [src / f"{self.prefix}_cg.c", src / f"{self.prefix}_driver.c"]

    def n_instructions(self) -> dict[str, int]:
        """CasADi instruction counts (a flop-count proxy) of rhs and one RK4 step."""
        return {"rhs": self.rhs.n_instructions(), "step": self.step.n_instructions(),
                "log": self.log.n_instructions()}


def write_status_header(src: Path) -> Path:
    """Write ``vfa_status.h`` (the shared return codes)."""
    path = src / "vfa_status.h"
    path.write_text(T.STATUS_H)
    return path


def build_library(name: str, sources: Sequence[Path], src_dir: Path, lib_dir: Path,
                  obj_dir: Path) -> dict[str, Path]:
    """Compile ``sources`` into ``lib<name>.a`` and ``lib<name>.so``."""
    for d in (lib_dir, obj_dir):
        d.mkdir(parents=True, exist_ok=True)
    objs = toolchain.compile_objects(sources, obj_dir, include_dirs=[src_dir])
    return {
        "static": toolchain.archive(objs, lib_dir / f"lib{name}.a"),
        "shared": toolchain.link_shared(objs, lib_dir / f"lib{name}.so"),
    }
