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

import numpy as np
from vfa.codegen.build import BuiltLibrary, build_library
from vfa.codegen.generate import LoopFunctions
from vfa.codegen.wrapper import CompiledClosedLoop
from vfa.sim.loop.closed_loop import ClosedLoop
from vfa.sim.loop.run_inputs import RunInputs, RunOutput

#: ``why`` of a run stopped for a non-finite state or derivative (the C driver's code).
VFA_RUN_NONFINITE = 2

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
    """Run the prepared inputs ``ri`` in the compiled library of ``cl``, one call per input
    window (:meth:`RunInputs.windows`, whole logging intervals): each call starts from the
    state the previous one ended at and its first log row, the previous call's last one, is
    dropped; a call that ends at its window's end for a non-finite right-hand side there
    (the C driver checks ``rhs`` at its last step, the whole run checks the next ``step``'s
    first stage) hands over to the next window, which checks that step itself."""
    lib = loop_library(cl, build_dir)
    loop = _loop_for(lib)
    c0, t0 = time.process_time(), time.perf_counter()
    x, rows, k_end, why = ri.x0, [], 0, 0
    for k0, n_w, r, noise in ri.windows():
        out = loop.run(x, ri.p, r, noise, ri.h, n_w, ri.every)
        log = out["log"][: out["n_logged"]]
        rows.append((log if k0 == 0 else log[1:]).copy())  # the buffer is reused
        x, k_end, why = out["x_final"].copy(), k0 + out["k_end"], out["why"]
        if (why == VFA_RUN_NONFINITE and out["k_end"] == n_w and k_end < ri.n_steps
                and np.all(np.isfinite(x))):
            why = 0  # hand over: the next window takes this step and decides
        elif why:
            break
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return RunOutput(log=np.concatenate(rows), k_end=k_end, why=why, x_final=x,
                     cpu_time=cpu, wall_time=wall,
                     extra={"library": str(lib.shared), "build_key": lib.key})
