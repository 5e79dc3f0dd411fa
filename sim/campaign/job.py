"""One campaign run as a picklable job, and what a worker does with it.

A :class:`Job` names a sample (``run``), a controller, the sampled parameters and how to
simulate (``runner`` = ``"module:function"``, backend, backend context such as the paths of
prebuilt shared libraries). :func:`execute_job` runs on a Dask worker and *never raises*:
every outcome is a record (a dict) with a ``status``:

``ok``           the simulation finished (``success`` may still be false)
``diverged``     the simulation reported divergence (metrics ``diverged``)
``error``        the run raised; ``message`` carries the exception
``timeout``      the run exceeded the per-run wall-clock limit
``worker_died``  set by the parent when the worker process died twice on this run

``error``, ``timeout`` and ``worker_died`` are *infrastructure failures* (:data:`INFRA_STATUSES`):
not an outcome of the controller. The parent retries them (:attr:`Job.attempt`, bounded by
the spec's ``max_attempts``) unless the record says ``"retryable": false`` (the run raised an
exception whose class has ``retryable = False``, e.g. the step-size refusal
:class:`vfa.sim.loop.stepsize.StepSizeError`: a rerun gives the same verdict).

Python warnings raised during the run (e.g. numpy overflow in a diverging run) are kept off
the terminal and counted in the record (``warnings``).

A runner is ``fn(scenario, params, controller, backend, context) -> metrics dict``
(the keys of metrics.json). Test-only fault hooks (spec ``[test_faults]``) act before the
runner is called.

Examples
--------
>>> job = Job(run=0, controller="rd1", params={"actuator.tau": 1.0, "t_final": 5.0},
...           scenario="none", backend="python",
...           runner="vfa.sim.campaign.synthetic:run")
>>> rec = execute_job(job)
>>> rec["status"], rec["run"], rec["controller"]
('ok', 0, 'rd1')
"""

from __future__ import annotations

import importlib
import math
import os
import socket
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from .spec import Faults
from .watchdog import RunTimeout, call_with_timeout

__all__ = ["INFRA_STATUSES", "STATUSES", "Job", "base_record", "execute_job", "resolve_runner",
           "set_outcome", "set_warnings"]

STATUSES = ("ok", "diverged", "error", "timeout", "worker_died")
#: Statuses that are not the controller's outcome (retried, reported apart).
INFRA_STATUSES = ("error", "timeout", "worker_died")
#: Exit code of a worker killed by a test fault hook.
FAULT_EXIT_CODE = 17


@dataclass(frozen=True)
class Job:
    """One (sample, controller) simulation to run on a worker."""

    run: int
    controller: str
    params: dict
    scenario: str
    backend: str
    runner: str
    timeout: float = 300.0
    context: dict = field(default_factory=dict)
    faults: Faults = field(default_factory=Faults)
    fault_dir: str | None = None
    #: end the worker if the soft timeout cannot interrupt the run (stuck in C code)
    hard_timeout: bool = True
    #: 1-based attempt number of this (run, controller), counted across resumes
    attempt: int = 1

    @property
    def key(self) -> tuple[int, str]:
        """``(run, controller)``, the identity of a record."""
        return (self.run, self.controller)


@lru_cache(maxsize=16)
def resolve_runner(spec: str) -> Callable[..., dict]:
    """Import ``"module:function"`` (cached per worker process).

    Examples
    --------
    >>> resolve_runner("vfa.sim.campaign.synthetic:run").__name__
    'run'
    """
    mod, _, fn = spec.partition(":")
    if not mod or not fn:
        raise ValueError(f"runner must be 'module:function' (got {spec!r})")
    return getattr(importlib.import_module(mod), fn)


def _first_time(job: Job, hook: str) -> bool:
    """True the first time test fault ``hook`` fires for this (run, controller): a marker
    file in the campaign's fault directory remembers it across worker processes."""
    if job.fault_dir is None:
        raise RuntimeError(f"test fault {hook} needs a fault directory")
    marker = Path(job.fault_dir) / f"{hook}-{job.run}-{job.controller}"
    if marker.exists():
        return False
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text(str(os.getpid()))
    return True


def _apply_faults(job: Job) -> None:
    f = job.faults
    if job.run in f.raise_runs:
        raise RuntimeError(f"test fault: injected exception in run {job.run}")
    if job.run in f.exit_always or (job.run in f.exit_first and job.attempt == 1):
        os._exit(FAULT_EXIT_CODE)
    if job.run in f.exit_once and _first_time(job, "exit_once"):
        os._exit(FAULT_EXIT_CODE)
    if job.run in f.hang_once and _first_time(job, "hang_once"):
        while True:
            time.sleep(0.02)
    if job.run in f.hang:
        while True:
            time.sleep(0.02)


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    if hasattr(v, "tolist"):
        return _jsonable(v.tolist())
    if isinstance(v, float) and math.isnan(v):
        return None
    return v


def _jsonable_metrics(metrics: dict) -> dict:
    return _jsonable(dict(metrics))


def base_record(job: Job) -> dict:
    """The record of ``job`` before its outcome is known (status ``ok``, no metrics)."""
    return {
        "run": job.run,
        "controller": job.controller,
        "params": dict(job.params),
        "status": "ok",
        "message": "",
        "metrics": {},
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


def set_outcome(rec: dict, metrics: Any) -> None:
    """Put the runner's ``metrics`` in ``rec`` (status ``diverged`` when they say so)."""
    if not isinstance(metrics, dict):
        raise TypeError(f"runner returned {type(metrics).__name__}, expected a dict")
    rec["metrics"] = _jsonable_metrics(metrics)
    if bool(rec["metrics"].get("diverged", False)):
        rec["status"] = "diverged"
        rec["message"] = str(rec["metrics"].get("diverged_reason")
                             or rec["metrics"].get("message") or "simulation diverged")


def set_warnings(rec: dict, caught: list) -> None:
    """Count the Python warnings raised during the run in ``rec`` (if any)."""
    if caught:
        first = caught[0]
        rec["warnings"] = {"count": len(caught),
                           "first": f"{first.category.__name__}: {first.message}"[:200]}


def execute_job(job: Job) -> dict:
    """Run one job and return its record (never raises; see the module docstring)."""
    t0 = time.perf_counter()
    rec = base_record(job)

    def body() -> dict:
        _apply_faults(job)
        fn = resolve_runner(job.runner)
        return fn(job.scenario, dict(job.params), job.controller, job.backend,
                  dict(job.context))

    caught: list = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")  # keep them off the terminal, count them
            metrics = call_with_timeout(body, job.timeout,
                                        hard_factor=2.0 if job.hard_timeout else None)
        set_outcome(rec, metrics)
    except RunTimeout as exc:
        rec["status"] = "timeout"
        rec["message"] = str(exc)
    except Exception as exc:  # noqa: BLE001 - a failing run is a row, never a crash
        rec["status"] = "error"
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
        rec["message"] = f"{type(exc).__name__}: {exc}{where}"
        if getattr(exc, "retryable", True) is False:
            rec["retryable"] = False
    set_warnings(rec, caught)
    rec["wall_time"] = time.perf_counter() - t0
    return rec
