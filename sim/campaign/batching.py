"""Campaign runs in batches: one Dask task advances several runs of a controller together in
the lane-batched compiled loop (:mod:`vfa.sim.loop.batched_loop`), each run's record the one its
own task would have written.

* :func:`plan_batches` (parent) groups the planned jobs into tasks: up to ``batch`` jobs of
  one controller, in run order; only with the compiled backend and the vfa runner, and never
  with test fault hooks (they act per run, and the mechanics they test are per task).
* :func:`prepare_batched` (parent, after :func:`~.adapter.prepare_backend`) builds the
  batched loop library of every controller (the clairvoyant's library is per true plant:
  its runs stay single), and adds it to the files shipped to remote workers.
* :func:`execute_batch` (worker) prepares each run as the single path does
  (:func:`~.adapter.run_setup`, ``run_inputs``), runs the runs that share a closed loop
  together (:func:`vfa.sim.loop.batched_loop.run_batched`), and makes each record with the
  single path's code (:func:`~.job.set_outcome`, :func:`~.adapter.run_metrics`). Any run
  the batch cannot take - its setup raises, its inputs are not finite, it is alone with its
  loop, the batched library is missing, the batch exceeds its time limit (the sum of its
  runs' limits) - is run by :func:`~.job.execute_job` on its own, so its record (an error
  included) is exactly the unbatched one. Records come back in the jobs' order.

The batch size changes nothing in the records (``tests/sim/test_campaign_batching.py``),
so it is not part of the campaign identity: a campaign resumes with any ``--batch``.

Examples
--------
>>> from vfa.sim.campaign.job import Job
>>> jobs = [Job(run=i, controller=c, params={}, scenario="x", backend="compiled",
...             runner="vfa.sim.campaign.adapter:run") for i in range(3) for c in ("a", "b")]
>>> [[j.key for j in b] for b in plan_batches(jobs, 2)]
[[(0, 'a'), (1, 'a')], [(0, 'b'), (1, 'b')], [(2, 'a')], [(2, 'b')]]
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

from vfa.codegen.batched_run import batched_cflags
from vfa.sim.loop.batched_loop import batched_loop, run_batched
from vfa.sim.loop.clairvoyant import CLAIRVOYANT
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.run_inputs import run_inputs
from vfa.sim.loop.simulate import result_from_run

from .adapter import DEFAULT_RUNNER, _build_controller, run_metrics, run_setup, scenario_for
from .job import Job, base_record, execute_job, set_outcome, set_warnings
from .watchdog import RunTimeout, call_with_timeout

__all__ = ["DEFAULT_BATCH", "LANES", "batchable", "execute_batch", "lanes_for",
           "plan_batches", "prepare_batched"]

#: Lanes of the batched loop: 8 where the CPU has AVX-512 (8 doubles a register), else 4.
LANES = 8 if "-march=x86-64-v4" in batched_cflags(8) else 4
#: Runs per task of ``vfa campaign`` (``--batch``): two per lane, so that a lane whose run
#: stops early takes another one.
DEFAULT_BATCH = 2 * LANES


def lanes_for(batch: int) -> int:
    """Lanes for tasks of ``batch`` runs: the smallest power of two >= ``batch``, at most
    :data:`LANES`.

    Examples
    --------
    >>> lanes_for(3), lanes_for(100) in (4, 8)
    (4, True)
    """
    lanes = 1
    while lanes < min(int(batch), LANES):
        lanes *= 2
    return lanes


def batchable(job: Job) -> bool:
    """Whether ``job`` may share a task with other runs (module docstring)."""
    return (job.backend == "compiled" and job.runner == DEFAULT_RUNNER
            and job.controller != CLAIRVOYANT and not job.faults.any)


def plan_batches(jobs: Sequence[Job], batch: int) -> list[list[Job]]:
    """The tasks of ``jobs``: batches of up to ``batch`` batchable jobs of one controller in
    run order (each emitted when full, the rest at the end), every other job alone."""
    out: list[list[Job]] = []
    open_: dict[str, list[Job]] = {}
    for job in jobs:
        if batch <= 1 or not batchable(job):
            out.append([job])
            continue
        b = open_.setdefault(job.controller, [])
        b.append(job)
        if len(b) >= batch:
            out.append(open_.pop(job.controller))
    out.extend(open_.values())
    return out


def prepare_batched(spec: Any, context: dict, lanes: int) -> dict[str, bytes]:
    """Build the batched loop library of every batchable controller of ``spec`` (run 0's
    scenario, as :func:`~.adapter.prepare_backend` builds the single ones) in the build
    directory of ``context``; set ``context["lanes"]``; return the files to ship."""
    build_dir = Path(context["build_dir"])
    sc = scenario_for(spec.scenario, spec.parameters_of(0))
    plant = build_plant(sc)
    ship = {}
    for c in spec.controllers:
        if c == CLAIRVOYANT:
            continue
        bl = batched_loop(closed_loop(plant.model, _build_controller(sc, c)), lanes, build_dir)
        for f in (bl.path, bl.path.with_name(bl.prefix + ".c")):
            ship[str(f.relative_to(build_dir))] = f.read_bytes()
    context["lanes"] = lanes
    return ship


def _prepare(job: Job) -> tuple:
    """The single path's setup of ``job`` up to its loop, and the warnings it raised."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sc0 = scenario_for(job.scenario, dict(job.params))
        sc, ctrl, plant, lib, build_dir = run_setup(sc0, job.controller, job.backend,
                                                    dict(job.context))
        cl = closed_loop(plant.model, ctrl, cache_dir=build_dir)
        ri = run_inputs(sc, plant, ctrl)
    return sc0, sc, ctrl, plant, lib, build_dir, cl, ri, list(caught)


def execute_batch(jobs: Sequence[Job]) -> list[dict]:
    """The records of ``jobs`` (module docstring); never raises."""
    t0 = time.perf_counter()
    prepared: dict[int, tuple] = {}
    for i, job in enumerate(jobs):
        try:
            prepared[i] = _prepare(job)
        except Exception:  # noqa: BLE001 - the single path makes its record
            pass
    groups: dict[str, list[int]] = {}
    for i, p in prepared.items():
        if p[4] is not None:  # a compiled run (the others: the single path)
            groups.setdefault(p[4].key, []).append(i)
    records: dict[int, dict] = {}
    setup_wall = (time.perf_counter() - t0) / max(len(jobs), 1)
    for idx in groups.values():
        if len(idx) < 2:
            continue
        first = prepared[idx[0]]
        lanes = int(jobs[idx[0]].context.get("lanes", LANES))  # the library the parent built
        call = partial(run_batched, first[6], [prepared[i][7] for i in idx], first[5],
                       lanes=lanes, build=False)
        try:
            outs = call_with_timeout(call, sum(jobs[i].timeout for i in idx),
                                     hard_factor=2.0 if jobs[idx[0]].hard_timeout else None)
        except (Exception, RunTimeout):  # noqa: BLE001 - these runs go the single path
            continue
        for i, out in zip(idx, outs, strict=True):
            records[i] = _record(jobs[i], prepared[i], out, setup_wall)
    return [records[i] if i in records else execute_job(job) for i, job in enumerate(jobs)]


def _record(job: Job, prep: tuple, out: Any, setup_wall: float) -> dict:
    """``job``'s record from its batched run's output (execute_job's record of the run)."""
    t0 = time.perf_counter()
    sc0, sc, ctrl, plant, lib, _, cl, ri, caught = prep
    rec = base_record(job)
    extra = {"library": str(lib.shared), "build_key": lib.key}
    out = replace(out, extra=extra)  # as run_compiled_loop's
    with warnings.catch_warnings(record=True) as more:
        warnings.simplefilter("always")
        try:
            res = result_from_run(sc, ctrl, plant, cl, ri, out, "compiled")
            set_outcome(rec, run_metrics(sc0, job.controller, job.backend, res))
        except Exception:  # noqa: BLE001 - the single path makes its (error) record
            return execute_job(job)
    set_warnings(rec, caught + list(more))
    rec["wall_time"] = setup_wall + out.wall_time + time.perf_counter() - t0
    return rec

