"""The compiled backend: the closed loop's Functions as generated C, the loop in C.

:func:`loop_library` builds (or finds, content-hash cached) the library of a closed loop
(``vfa.codegen.build_library``: the law's controller unit plus the closed-loop unit around
the same ``step``/``rhs``/``log``/``env`` Functions the Python backend evaluates);
:func:`run_compiled_loop` runs one prepared run in it. Runs in different threads use their
own work struct and log buffer (one wrapper per library and thread), so concurrent runs are
bit-identical to sequential ones.

Examples
--------
>>> res = simulate(load_scenario("fig6-1b"), law, backend="compiled")  # doctest: +SKIP
>>> res.extra["backend"], res.extra["library"]  # doctest: +SKIP
('compiled', 'build/codegen/rd3-0123456789ab/lib/libvfa_rd3_0123456789ab.so')
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

from vfa.codegen.build import BuiltLibrary, build_library
from vfa.codegen.generate import LoopFunctions
from vfa.codegen.wrapper import CompiledClosedLoop

from .closed_loop import ClosedLoop
from .run_inputs import RunInputs, RunOutput

__all__ = ["DEFAULT_BUILD_DIR", "loop_functions", "loop_library", "run_compiled_loop"]

#: Default build directory of the cached libraries.
DEFAULT_BUILD_DIR = Path("build") / "codegen"

_LOOPS = threading.local()


def loop_functions(cl: ClosedLoop) -> LoopFunctions:
    """The closed loop as the generic Functions ``vfa.codegen`` compiles."""
    lay = cl.plant.param_layout
    return LoopFunctions(step=cl.step, rhs=cl.rhs, log=cl.log, env=cl.env,
                         env_offsets=(lay.slice("env_lo").start, lay.slice("env_hi").start),
                         layout=cl.layout_json(), digests=cl.digests)


def loop_library(cl: ClosedLoop, build_dir=None, force: bool = False,
                 build: bool = True) -> BuiltLibrary:
    """The compiled library of closed loop ``cl`` (built once per content hash; ``build``
    False: only a current build is accepted, see :func:`vfa.codegen.build.build_library`)."""
    return build_library(cl.law.kind, cl.law, loop_functions(cl), build_dir or DEFAULT_BUILD_DIR,
                         force=force, build=build)


def _loop_for(lib: BuiltLibrary) -> CompiledClosedLoop:
    """This thread's wrapper of ``lib`` (created on first use)."""
    cache = getattr(_LOOPS, "by_library", None)
    if cache is None:
        cache = _LOOPS.by_library = {}
    key = (str(lib.shared), lib.closed_loop_prefix)
    if key not in cache:
        cache[key] = CompiledClosedLoop(lib.shared, lib.closed_loop_prefix)
    return cache[key]


def run_compiled_loop(cl: ClosedLoop, ri: RunInputs, build_dir=None) -> RunOutput:
    """Run the prepared inputs ``ri`` in the compiled library of ``cl``."""
    lib = loop_library(cl, build_dir)
    loop = _loop_for(lib)
    c0, t0 = time.process_time(), time.perf_counter()
    out = loop.run(ri.x0, ri.p, ri.r, ri.noise, ri.h, ri.n_steps, ri.every)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return RunOutput(log=out["log"][: out["n_logged"]].copy(), k_end=out["k_end"],
                     why=out["why"], x_final=out["x_final"].copy(), cpu_time=cpu,
                     wall_time=wall, extra={"library": str(lib.shared), "build_key": lib.key})
