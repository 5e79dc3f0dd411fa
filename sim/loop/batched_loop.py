"""Several runs of one closed loop in the lane-batched compiled loop, each run's output the
single compiled run's.

:func:`run_batched` takes the prepared inputs of runs that share a closed loop (the same
``step``/``env``/``log`` Functions: one controller, one plant structure; their ``p`` - true
actuators, Lambda*, Theta*, trim, limits -, ``h``, noise seeds, commands, lengths and logging
intervals may all differ) and runs them ``lanes`` at a time in
:class:`vfa.codegen.batched_run.BatchedLoop`: a lane whose run stops (envelope, non-finite
state) or ends takes the next run of the list, a lane waiting for its next input window
(:meth:`RunInputs.windows`, :data:`BATCH_WINDOW_STEPS` steps) gets it. Each run's
:class:`RunOutput` (log rows, ``k_end``, ``why``, final state) is bitwise the one
:func:`vfa.sim.loop.compiled.run_compiled_loop` returns: every lane evaluates the scalar
Functions' operations in their order, compiled with the same flags (no FMA contraction),
and the loop logic is the single driver's (``tests/sim/test_batched_loop.py``). The CPU and
wall time of the batch are shared among its runs in proportion to their steps; ``extra``
holds the batch's CPU time, the part of it spent in C and its run-steps.

Examples
--------
>>> outs = run_batched(cl, [run_inputs(sc, plant, law) for sc in scenarios])  # doctest: +SKIP
>>> [o.why for o in outs]  # doctest: +SKIP
[0, 0, 1, 0]
"""

from __future__ import annotations

import threading
import time
from collections import deque
from pathlib import Path

import numpy as np
from vfa.codegen.batched_run import IDLE, NEEDS_WINDOW, RUNNING, STOPPED, BatchedLoop
from vfa.sim.loop.closed_loop import ClosedLoop
from vfa.sim.loop.compiled import DEFAULT_BUILD_DIR
from vfa.sim.loop.run_inputs import RunInputs, RunOutput

__all__ = ["BATCH_WINDOW_STEPS", "batched_loop", "run_batched", "NonFiniteInput"]

#: Steps per input window of a lane (rounded up to whole logging intervals).
BATCH_WINDOW_STEPS = 1 << 14


class NonFiniteInput(ValueError):
    """A run's initial state, parameters, step or input tables are not finite (the single
    compiled run refuses such a run with an error; the caller runs it there)."""


_LOOPS = threading.local()


def batched_loop(cl: ClosedLoop, lanes: int, build_dir=None, build: bool = True
                 ) -> BatchedLoop:
    """The batched loop library of ``cl`` on ``lanes`` lanes (``build_dir/batched/``;
    ``build`` False: only a current build is accepted); one per thread (its work struct),
    kept for the same ``step`` Function (emitting the rd3 text to check the build takes
    about a second)."""
    cache = getattr(_LOOPS, "by_step", None)
    if cache is None:
        cache = _LOOPS.by_step = {}
    key = (id(cl.step), int(lanes), str(build_dir))
    hit = cache.get(key)
    if hit is not None and hit[0] is cl.step:
        return hit[1]
    lay = cl.plant.param_layout
    bl = BatchedLoop(cl.step, cl.env, cl.log,
                     (lay.slice("env_lo").start, lay.slice("env_hi").start),
                     Path(build_dir or DEFAULT_BUILD_DIR) / "batched", lanes,
                     kind=cl.law.kind, build=build)
    if len(cache) >= 4:
        cache.clear()
    cache[key] = (cl.step, bl)  # the Function kept alive: its id stays its own
    return bl


class _Lane:
    """What a lane holds of its run between calls."""

    def __init__(self, index: int, ri: RunInputs, nlog: int, nx: int):
        self.index, self.ri = index, ri
        self.windows = ri.windows(BATCH_WINDOW_STEPS)
        self.rows: list[np.ndarray] = []
        self.nlog = nlog
        self.x_final = np.zeros(nx)
        self.tables: tuple = ()


def _finite(a: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(a)))


def _next_window(bl: BatchedLoop, lane: int, st: _Lane) -> None:
    k0, n_w, r, noise = next(st.windows)
    r, noise = np.ascontiguousarray(r, float), np.ascontiguousarray(noise, float)
    if not (_finite(r) and _finite(noise)):
        raise NonFiniteInput(f"run {st.index}: non-finite input table")
    log = np.empty((n_w // st.ri.every + 2, st.nlog))
    st.tables = (r, noise, log)  # kept alive while the C code reads them
    bl.set_pointers(lane, r, noise, log, st.x_final)
    bl.k0[lane], bl.n_w[lane], bl.rows[lane] = k0, n_w, 0
    bl.state[lane] = RUNNING


def _start(bl: BatchedLoop, lane: int, index: int, ri: RunInputs) -> _Lane:
    h = float(ri.h)
    if not (_finite(ri.x0) and _finite(ri.p) and np.isfinite(h) and h > 0):
        raise NonFiniteInput(f"run {index}: non-finite initial state, parameters or step")
    st = _Lane(index, ri, bl.nlog, bl.nx)
    bl.X[:, lane], bl.P[:, lane], bl.H[lane] = ri.x0, ri.p, h
    bl.k[lane], bl.n[lane], bl.decim[lane] = 0, ri.n_steps, ri.every
    _next_window(bl, lane, st)
    return st


def run_batched(cl: ClosedLoop, runs: list[RunInputs], build_dir=None, lanes: int = 4,
                build: bool = True) -> list[RunOutput]:
    """The outputs of ``runs`` (all of closed loop ``cl``), in order (module docstring).

    Raises
    ------
    NonFiniteInput
        A run's inputs are not finite (run it with the single compiled loop, which refuses
        it with its own error).
    """
    bl = batched_loop(cl, lanes, build_dir, build=build)
    queue = deque(enumerate(runs))
    lanes_of: dict[int, _Lane] = {}
    done: dict[int, tuple] = {}
    bl.state[:] = IDLE
    c0, t0 = time.process_time(), time.perf_counter()
    for lane in range(bl.lanes):
        if queue:
            lanes_of[lane] = _start(bl, lane, *queue.popleft())
    in_c = 0.0
    while lanes_of:
        c1 = time.process_time()
        bl.advance()
        in_c += time.process_time() - c1
        for lane in list(lanes_of):
            st = lanes_of[lane]
            s = int(bl.state[lane])
            if s == RUNNING:
                continue
            st.rows.append(st.tables[2][: int(bl.rows[lane])].copy())
            if s == NEEDS_WINDOW:
                _next_window(bl, lane, st)
                continue
            assert s == STOPPED, s
            done[st.index] = (np.concatenate(st.rows), int(bl.k[lane]), int(bl.why[lane]),
                              st.x_final.copy())
            del lanes_of[lane]
            bl.state[lane] = IDLE
            if queue:
                lanes_of[lane] = _start(bl, lane, *queue.popleft())
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    steps = np.array([max(done[i][1], 1) for i in range(len(runs))], float)
    share = steps / steps.sum() if len(runs) else steps
    extra = {"batched_library": str(bl.path), "lanes": bl.lanes, "batch_cpu_in_c": in_c,
             "batch_cpu": cpu, "batch_steps": int(steps.sum())}
    return [RunOutput(log=done[i][0], k_end=done[i][1], why=done[i][2], x_final=done[i][3],
                      cpu_time=cpu * share[i], wall_time=wall * share[i], extra=dict(extra))
            for i in range(len(runs))]
