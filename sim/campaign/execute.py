"""Run a campaign on dask.distributed: embedded LocalCluster or an existing scheduler.

``run_campaign(spec, out_dir)``

1. prepares the backend once in the parent (the compiled libraries are built there, once,
   and workers load the ``.so`` by path; for a remote scheduler the files are shipped to
   every worker - including replacements - by the :class:`ShipFiles` worker plugin);
2. checks ``out_dir`` belongs to this spec (:func:`~.journal.check_identity`) and reads the
   journal: finished ``(run, controller)`` pairs are skipped (and counted);
3. submits one task per remaining pair, ``retries=1``, on a LocalCluster with one
   single-threaded worker process per core (or ``--workers N``), with the scheduler's
   ``allowed-failures = 1``: a worker that dies is replaced by its nanny and the run is
   retried once; a second death makes the run a ``worker_died`` row;
4. journals every record as it arrives (parent is the only writer), drives the progress bar,
   and finally writes the results (:mod:`.results`, :mod:`.report`, :mod:`.plots`).

Examples
--------
>>> from vfa.sim.campaign.spec import parse_spec
>>> import tempfile
>>> spec = parse_spec({"campaign": {"scenario": "none", "controllers": ["rd1"], "runs": 2,
...     "seed": 3, "backend": "python", "t_final": 2.0}})
>>> out = run_campaign(spec, tempfile.mkdtemp(), workers=1, progress=False,
...                    runner="vfa.sim.campaign.synthetic:run", write_plots=False)
>>> out.n_new, out.n_skipped
(2, 0)
"""

from __future__ import annotations

import hashlib
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

from .errors import CampaignError
from .job import Job
from .journal import Journal, check_identity, read_journal
from .progress import Progress
from .spec import CampaignSpec

__all__ = ["DEFAULT_RUNNER", "CampaignOutcome", "ShipFiles", "plan_jobs", "run_campaign"]

#: The real simulator (scenario + controller + backend, see :mod:`.adapter`).
DEFAULT_RUNNER = "vfa.sim.campaign.adapter:run"


@dataclass(frozen=True)
class CampaignOutcome:
    """What a call of :func:`run_campaign` did."""

    out_dir: Path
    n_total: int
    n_new: int
    n_skipped: int
    interrupted: bool
    backend: str
    backend_note: str
    wall_time: float
    files: tuple[str, ...] = ()
    records: tuple[dict, ...] = field(default=(), repr=False)
    #: perf_counter times of the first and last new record (steady-state rate)
    first_result_at: float | None = None
    last_result_at: float | None = None

    @property
    def runs_per_second(self) -> float:
        """New runs finished per wall-clock second (including cluster start-up)."""
        return self.n_new / self.wall_time if self.wall_time > 0 else 0.0

    @property
    def steady_runs_per_second(self) -> float:
        """Runs per second between the first and the last new record (no start-up)."""
        if self.n_new < 2 or self.first_result_at is None or self.last_result_at is None:
            return float("nan")
        dt = self.last_result_at - self.first_result_at
        return (self.n_new - 1) / dt if dt > 0 else float("nan")


try:  # the plugin base class exists whenever distributed is installed
    from distributed.diagnostics.plugin import WorkerPlugin as _WorkerPlugin
except ImportError:  # pragma: no cover
    _WorkerPlugin = object  # type: ignore[misc,assignment]


class ShipFiles(_WorkerPlugin):  # type: ignore[misc]
    """Worker plugin: write prebuilt files (the compiled libraries) into each worker's directory.

    Used with a remote scheduler, whose workers may not see the parent's filesystem. Each
    ``{relative path: bytes}`` entry lands in ``<worker.local_directory>/vfa-ship/<path>``
    (the layout of ``build/codegen``, so the content-hashed cache finds the library current
    and never compiles). Runs again on replacement workers.
    """

    name = "vfa-ship-files"

    def __init__(self, files: dict[str, bytes]) -> None:
        self.files = files

    def setup(self, worker: Any) -> None:  # noqa: D102
        root = Path(worker.local_directory) / "vfa-ship"
        for rel, data in self.files.items():
            dst = root / rel
            if dst.exists() and hashlib.sha256(dst.read_bytes()).digest() == \
                    hashlib.sha256(data).digest():
                continue
            dst.parent.mkdir(parents=True, exist_ok=True)
            tmp = dst.with_name(dst.name + ".tmp")
            tmp.write_bytes(data)
            os.replace(tmp, dst)


def plan_jobs(spec: CampaignSpec, *, runner: str, backend: str, context: dict,
              fault_dir: str | None, skip: set[tuple[int, str]] | frozenset = frozenset()
              ) -> list[Job]:
    """All jobs of the campaign not in ``skip``, ordered by run index then controller.

    Examples
    --------
    >>> from vfa.sim.campaign.spec import parse_spec
    >>> s = parse_spec({"campaign": {"scenario": "x", "controllers": ["rd1", "rd3"],
    ...                 "runs": 2, "seed": 0}})
    >>> [j.key for j in plan_jobs(s, runner="m:f", backend="python", context={},
    ...                           fault_dir=None, skip={(0, "rd3")})]
    [(0, 'rd1'), (1, 'rd1'), (1, 'rd3')]
    """
    jobs = []
    for i in range(spec.runs):
        params = None
        for c in spec.controllers:
            if (i, c) in skip:
                continue
            if params is None:
                params = spec.parameters_of(i)
            jobs.append(Job(run=i, controller=c, params=params, scenario=spec.scenario,
                            backend=backend, runner=runner, timeout=spec.timeout,
                            context=context, faults=spec.faults, fault_dir=fault_dir))
    return jobs


@contextmanager
def _client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        if workers is not None:
            raise CampaignError("--workers applies to the embedded cluster, not to --scheduler")
        try:
            client = Client(scheduler, timeout="20s")
        except OSError as exc:
            raise CampaignError(f"cannot connect to Dask scheduler {scheduler!r}: {exc}") from exc
        try:
            yield client
        finally:
            client.close()
        return
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise CampaignError(f"--workers must be >= 1 (got {n})")
    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          # one task per worker thread: a dying worker takes only its own run
                          "distributed.scheduler.worker-saturation": 1.0,
                          "distributed.worker.daemon": False,
                          "distributed.admin.log-events": 0,
                          "distributed.scheduler.worker-ttl": None}):
        # the scheduler's HTTP server always starts; a random port avoids clashes on 8787
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0", scheduler_kwargs={"dashboard": False},
                               silence_logs=logging.CRITICAL)
        client = Client(cluster)
        try:
            yield client
        finally:
            try:
                client.close()
            finally:
                cluster.close()


def _failure_record(job: Job, exc: BaseException | None, fut: Any = None) -> dict:
    from distributed import KilledWorker

    if exc is None:
        status, msg = "error", f"task ended in Dask state {getattr(fut, 'status', '?')!r}"
    elif isinstance(exc, KilledWorker):
        status, msg = "worker_died", (
            "the worker process died twice running this run (retried once): a crash in "
            "native code, memory exhaustion, or a run stuck in compiled code beyond the hard "
            f"timeout; last: {str(exc).splitlines()[0] if str(exc) else 'KilledWorker'}"
        )
    else:
        status, msg = "error", f"task failed outside the run: {type(exc).__name__}: {exc}"
    return {"run": job.run, "controller": job.controller, "params": dict(job.params),
            "status": status, "message": msg, "metrics": {}, "worker": "", "wall_time": None}


def _execute_jobs(jobs: list[Job], workers: int | None, scheduler: str | None, prep: Any,
                  identity: str, journal_path: Path, new_records: list[dict],
                  arrivals: list[float], bar: Progress | None, stop_after: int | None) -> bool:
    """Submit ``jobs``, journal every record as it arrives; return True when interrupted."""
    from distributed import as_completed

    interrupted = False
    stop = _SigintFlag()
    with _client(workers, scheduler) as client, Journal(journal_path) as journal:
        if scheduler and prep.ship:
            client.register_plugin(ShipFiles(prep.ship))
        futures = {}
        try:
            for job in jobs:
                fut = client.submit(_execute, job, key=f"run-{job.run}-{job.controller}-"
                                    f"{identity[:10]}", pure=False, retries=1)
                futures[fut] = job
            # with_results: the record is fetched as soon as the task finishes, so a later
            # death of the worker holding it cannot lose it (Dask would recompute it)
            for fut, res in as_completed(futures, with_results=True, raise_errors=False):
                job = futures[fut]
                if isinstance(res, dict) and res.get("run") == job.run:
                    rec = res
                else:
                    exc = res if isinstance(res, BaseException) else (
                        fut.exception() if fut.status == "error" else None)
                    rec = _failure_record(job, exc, fut)
                fut.release()
                journal.append(rec)
                new_records.append(rec)
                arrivals.append(time.perf_counter())
                if bar is not None:
                    bar.update(rec["status"])
                if stop.is_set() or (stop_after is not None
                                     and len(new_records) >= stop_after):
                    interrupted = True
                    break
        except KeyboardInterrupt:
            interrupted = True
        finally:
            stop.restore()
        if interrupted:
            client.cancel(list(futures))
    return interrupted


class _SigintFlag:
    """Ctrl-C as a flag checked after every arriving record (a KeyboardInterrupt raised in
    the middle of Dask's client code can be swallowed there); a second Ctrl-C raises."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self._old = None
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handle)

    def _handle(self, signum, frame) -> None:
        if self._event.is_set():
            raise KeyboardInterrupt
        self._event.set()

    def is_set(self) -> bool:
        return self._event.is_set()

    def restore(self) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
            self._old = None


def run_campaign(spec: CampaignSpec, out_dir: str | Path, *, workers: int | None = None,
                 scheduler: str | None = None, progress: bool = True,
                 runner: str = DEFAULT_RUNNER, stop_after: int | None = None,
                 write_plots: bool = True, resimulate_worst: int = 3,
                 stream: TextIO | None = None) -> CampaignOutcome:
    """Run (or resume) ``spec`` writing into ``out_dir`` (see the module docstring).

    Parameters
    ----------
    spec : CampaignSpec
    out_dir : path
        Results directory (``campaign.json``, ``journal.jsonl``, ``runs.parquet``,
        ``runs.csv``, ``summary.json``, plots).
    workers : int, optional
        Worker processes of the embedded cluster (default: one per core).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``) instead.
    progress : bool
        Draw the progress bar on ``stream`` (stderr).
    runner : str
        ``"module:function"`` simulating one run (default: the vfa simulator).
    stop_after : int, optional
        Stop after this many new records (simulated interruption, for tests).
    write_plots : bool
        Also write the plots (and re-simulate the worst runs with logging).
    resimulate_worst : int
        How many worst runs to re-simulate for the trajectory plot.
    """
    from . import results as results_mod

    stream = stream if stream is not None else sys.stderr
    if scheduler and workers is not None:
        raise CampaignError("--workers applies to the embedded cluster, not to --scheduler")
    if workers is not None and workers < 1:
        raise CampaignError(f"--workers must be >= 1 (got {workers})")
    t0 = time.perf_counter()
    out = Path(out_dir)
    from .adapter import prepare_backend

    prep = prepare_backend(spec, runner=runner)
    if prep.note:
        print(f"vfa campaign: {prep.note}", file=stream)
    eff = replace(spec, backend=prep.backend)
    identity = results_mod.campaign_identity(eff, runner)
    version = results_mod.code_version()
    resumed = check_identity(out, identity, {**results_mod.spec_meta(eff, runner),
                                             "code_version": version})
    if resumed:
        import json

        old_version = json.loads((out / "campaign.json").read_text()).get("spec", {}).get(
            "code_version")
        if old_version and old_version != version:
            print(f"vfa campaign: warning: {out} was started with code {old_version}, now "
                  f"{version}; earlier runs are kept as they are", file=stream)
    journal_path = out / "journal.jsonl"
    done = read_journal(journal_path)
    wanted = {(i, c) for i in range(eff.runs) for c in eff.controllers}
    skip = {k for k in done if k in wanted}
    fault_dir = str(out / ".faults") if eff.faults.any else None
    jobs = plan_jobs(eff, runner=runner, backend=prep.backend, context=prep.context,
                     fault_dir=fault_dir, skip=skip)
    total = len(wanted)
    if resumed or skip:
        print(f"vfa campaign: resuming {out}: {len(skip)} of {total} runs already recorded "
              f"(skipped), {len(jobs)} to do", file=stream)
    bar = Progress(total, skipped=len(skip), stream=stream, label=eff.name) if progress else None
    new_records: list[dict] = []
    arrivals: list[float] = []
    interrupted = False
    if jobs:
        try:
            interrupted = _execute_jobs(jobs, workers, scheduler, prep, identity,
                                        journal_path, new_records, arrivals, bar, stop_after)
        except KeyboardInterrupt:  # during start-up or shutdown of the cluster
            interrupted = True
    if bar is not None:
        bar.close()
    all_records = read_journal(journal_path)
    files: tuple[str, ...] = ()
    if interrupted:
        print(f"vfa campaign: interrupted after {len(new_records)} new runs; "
              f"{len([k for k in all_records if k in wanted])} of {total} recorded in "
              f"{journal_path}; rerun the same command to resume", file=stream)
    else:
        recs = [all_records[(i, c)] for i in range(eff.runs) for c in eff.controllers]
        files = results_mod.write_all(out, eff, recs, runner=runner, backend_note=prep.note,
                                      write_plots=write_plots,
                                      resimulate_worst=resimulate_worst, stream=stream,
                                      context=prep.context)
    return CampaignOutcome(
        out_dir=out, n_total=total, n_new=len(new_records), n_skipped=len(skip),
        interrupted=interrupted, backend=prep.backend, backend_note=prep.note,
        wall_time=time.perf_counter() - t0, files=files, records=tuple(new_records),
        first_result_at=arrivals[0] if arrivals else None,
        last_result_at=arrivals[-1] if arrivals else None,
    )


def _execute(job: Job) -> dict:
    """The task run on a worker (module-level so it pickles by reference)."""
    from .job import execute_job

    return execute_job(job)
