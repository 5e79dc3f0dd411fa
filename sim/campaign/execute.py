"""Run a campaign on dask.distributed: embedded LocalCluster or an existing scheduler.

``run_campaign(spec, out_dir)``

1. prepares the backend once in the parent (the compiled libraries are built there, once,
   and workers load the ``.so`` by path; for a remote scheduler the files are shipped to
   every worker - including replacements - by the :class:`ShipFiles` worker plugin; the
   vfa runner also applies ``vfa sim``'s step-size check, :mod:`.adapter`);
2. locks ``out_dir`` (:class:`~.identity.DirectoryLock`: one campaign per directory),
   checks that it holds this campaign - same identity, i.e. same spec, scenario file, tables
   and code (:func:`~.identity.open_campaign_dir`) - and reads the journal strictly
   (:func:`~.journal.load_journal`): final ``(run, controller)`` records are skipped (and
   counted), infrastructure failures below the attempt bound are planned again;
3. submits one task per remaining pair on a LocalCluster with one single-threaded worker
   process per core (or ``--workers N``; the workers ignore the terminal's SIGINT,
   :mod:`.interrupt`), with the scheduler's ``allowed-failures = 1``: a worker that dies
   is replaced by its nanny and the run is rerun once; a second death makes the attempt a
   ``worker_died`` record;
4. journals every record as it arrives (parent is the only writer; each record carries the
   campaign identity, its ``attempt`` and ``max_attempts``); an infrastructure failure
   (``error``, ``timeout``, ``worker_died``) is resubmitted at once while
   ``attempt < max_attempts`` (unless it is marked ``retryable: false``); drives the
   progress bar, and finally writes the results (:mod:`.results`, :mod:`.report`,
   :mod:`.plots`).

Ctrl-C (SIGINT, also when the terminal sends it to the whole process group) stops the
campaign within about a second: futures cancelled, workers closed with 1 s timeouts and
killed when they do not stop, exit status 130; every finished run is in the journal, runs in
progress are redone by the resume. A second Ctrl-C aborts at once.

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

import asyncio
import hashlib
import logging
import os
import signal
import sys
import time
import uuid
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

from .errors import CampaignError
from .identity import DirectoryLock, campaign_inputs, identity_of, open_campaign_dir
from .interrupt import SigintFlag, sigint_immune_spawning
from .job import INFRA_STATUSES, Job
from .journal import Journal, load_journal
from .progress import Progress
from .results import spec_meta
from .spec import CampaignSpec
from .write import write_all

__all__ = ["DEFAULT_RUNNER", "CampaignOutcome", "ShipFiles", "default_stall_timeout", "plan_jobs",
           "run_campaign"]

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
    #: attempts resubmitted after an infrastructure failure (this session)
    n_retries: int = 0
    #: ``(run, controller)`` of the runs in flight when the campaign stopped because no run
    #: finished for ``stall_timeout`` seconds (empty: it did not stall)
    stalled: tuple[tuple[int, str], ...] = ()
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


def is_final(rec: dict, max_attempts: int) -> bool:
    """Whether a journal record is the run's final outcome (not to be retried).

    A controller outcome (``ok``, ``diverged``) is final; an infrastructure failure is final
    once ``attempt >= max_attempts`` or when it is marked ``retryable: false``.

    Examples
    --------
    >>> is_final({"status": "ok", "attempt": 1}, 3)
    True
    >>> is_final({"status": "worker_died", "attempt": 1}, 3), \\
    ...     is_final({"status": "worker_died", "attempt": 3}, 3)
    (False, True)
    """
    if rec.get("status") not in INFRA_STATUSES or rec.get("retryable", True) is False:
        return True
    return int(rec.get("attempt", 1)) >= max_attempts


def plan_jobs(spec: CampaignSpec, *, runner: str, backend: str, context: dict,
              fault_dir: str | None, skip: set[tuple[int, str]] | frozenset = frozenset(),
              attempts: dict[tuple[int, str], int] | None = None) -> list[Job]:
    """All jobs of the campaign not in ``skip``, ordered by run index then controller.

    ``attempts`` gives the attempt number of a job (default 1).

    Examples
    --------
    >>> from vfa.sim.campaign.spec import parse_spec
    >>> s = parse_spec({"campaign": {"scenario": "x", "controllers": ["rd1", "rd3"],
    ...                 "runs": 2, "seed": 0}})
    >>> [j.key for j in plan_jobs(s, runner="m:f", backend="python", context={},
    ...                           fault_dir=None, skip={(0, "rd3")})]
    [(0, 'rd1'), (1, 'rd1'), (1, 'rd3')]
    """
    attempts = attempts or {}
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
                            context=context, faults=spec.faults, fault_dir=fault_dir,
                            attempt=attempts.get((i, c), 1)))
    return jobs


#: Bounded waits when closing the cluster [s]: a worker that does not stop is killed.
WORKER_CLOSE_TIMEOUT = 1.0
CLOSE_TIMEOUT = 10.0


class _Cluster:
    """The Dask client (and, unless ``scheduler`` is given, the embedded LocalCluster).

    Closing is bounded: :meth:`close` with ``abort=True`` (Ctrl-C, or an exception)
    cancels the given futures, closes every worker with a 1 s timeout and kills the worker
    processes still alive; without it the idle workers get :data:`CLOSE_TIMEOUT`.
    """

    def __init__(self, workers: int | None, scheduler: str | None) -> None:
        self.workers, self.scheduler = workers, scheduler
        self.client: Any = None
        self.cluster: Any = None
        self._spawning: Any = None
        self._pids: set[int] = set()

    def __enter__(self) -> _Cluster:
        try:
            self._start()
        except BaseException:
            self.close(abort=True)
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close(abort=exc[0] is not None)

    def _start(self) -> None:
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                self.client = Client(self.scheduler, timeout="20s")
            except OSError as exc:
                raise CampaignError(f"cannot connect to Dask scheduler {self.scheduler!r}: "
                                    f"{exc}") from exc
            return
        n = self.workers if self.workers is not None else (os.cpu_count() or 1)
        if n < 1:
            raise CampaignError(f"--workers must be >= 1 (got {n})")
        self._spawning = sigint_immune_spawning()
        self._spawning.__enter__()
        with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                              # one task per worker thread: a dying worker takes only its run
                              "distributed.scheduler.worker-saturation": 1.0,
                              "distributed.worker.daemon": False,
                              "distributed.worker.multiprocessing-method": "spawn",
                              "distributed.admin.log-events": 0,
                              "distributed.scheduler.worker-ttl": None}):
            # the scheduler's HTTP server always starts; a random port avoids clashes on 8787
            self.cluster = LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                scheduler_kwargs={"dashboard": False}, silence_logs=logging.CRITICAL,
                preload=["vfa.sim.campaign.interrupt"])
            self.client = Client(self.cluster)
        self._note_pids()

    def _note_pids(self) -> None:
        if self.cluster is not None:
            for w in list(self.cluster.workers.values()):
                pid = getattr(w, "pid", None)
                if pid:
                    self._pids.add(int(pid))

    def close(self, abort: bool = False, futures: list | None = None) -> None:
        """Close the client and the embedded cluster (bounded; see the class docstring)."""
        try:
            if abort and futures and self.client is not None:
                try:
                    self.client.cancel(futures, force=True)
                except Exception:  # noqa: BLE001 - closing anyway
                    pass
            if self.cluster is not None:
                self._note_pids()
                if abort:
                    self._close_workers_fast()
            if self.client is not None:
                try:
                    self.client.close(timeout=2.0 if abort else CLOSE_TIMEOUT)
                except Exception:  # noqa: BLE001
                    pass
            if self.cluster is not None:
                try:
                    self.cluster.close(timeout=3.0 if abort else CLOSE_TIMEOUT)
                except Exception:  # noqa: BLE001 - e.g. TimeoutError: kill below
                    pass
        finally:
            self._kill_leftovers()
            if self._spawning is not None:
                self._spawning.__exit__(None, None, None)
                self._spawning = None

    def _close_workers_fast(self) -> None:
        cluster = self.cluster

        async def close_all() -> None:
            await asyncio.gather(*(w.close(timeout=WORKER_CLOSE_TIMEOUT)
                                   for w in list(cluster.workers.values())),
                                 return_exceptions=True)

        try:
            cluster.sync(close_all, callback_timeout=4.0 * WORKER_CLOSE_TIMEOUT)
        except Exception:  # noqa: BLE001 - leftovers are killed
            pass

    def _kill_leftovers(self) -> None:
        """SIGKILL the worker processes this campaign started that are still running."""
        import multiprocessing

        children = {p.pid: p for p in multiprocessing.active_children()}
        for pid in sorted(self._pids):
            proc = children.get(pid)
            if proc is None or not proc.is_alive():
                continue
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                continue
            proc.join(timeout=2.0)
        self._pids.clear()


def _failure_record(job: Job, exc: BaseException | None, fut: Any = None) -> dict:
    from distributed import KilledWorker

    if exc is None:
        status, msg = "error", f"task ended in Dask state {getattr(fut, 'status', '?')!r}"
    elif isinstance(exc, KilledWorker):
        status, msg = "worker_died", (
            "the worker process died twice running this run (Dask reran it once on a new "
            "worker): a crash in native code, memory exhaustion, or a run stuck in compiled "
            "code beyond the hard timeout; last: "
            f"{str(exc).splitlines()[0] if str(exc) else 'KilledWorker'}"
        )
    else:
        status, msg = "error", f"task failed outside the run: {type(exc).__name__}: {exc}"
    return {"run": job.run, "controller": job.controller, "params": dict(job.params),
            "status": status, "message": msg, "metrics": {}, "worker": "", "wall_time": None}


@dataclass
class _Session:
    """What one call of :func:`run_campaign` collects while the runs execute."""

    identity: str
    max_attempts: int
    new_records: list[dict] = field(default_factory=list)
    arrivals: list[float] = field(default_factory=list)
    n_retries: int = 0
    n_cancelled: int = 0
    stalled: tuple[tuple[int, str], ...] = ()
    n_not_started: int = 0


def _execute_jobs(jobs: list[Job], workers: int | None, scheduler: str | None, prep: Any,
                  journal_path: Path, session: _Session, bar: Progress | None,
                  stop_after: int | None, stop: SigintFlag, stall_timeout: float,
                  batch: int = 1) -> bool:
    """Run ``jobs`` with one task in flight per worker thread, journal every record as it
    arrives, resubmit infrastructure failures below the attempt bound; return True when
    interrupted (Ctrl-C, ``stop_after``, or no record for ``stall_timeout`` seconds while
    runs are in flight: ``session.stalled`` names them).

    At most one task per worker thread is submitted at a time (refilled as records arrive),
    so a worker never holds a queued run besides the one it executes: a dying worker takes
    only its own run with it, and a Ctrl-C has little to cancel. With ``batch > 1`` a task
    is a batch of runs (:mod:`.batching`); its records are journaled one by one as above,
    and a run to retry is retried on its own.
    """
    from distributed import as_completed

    from .batching import plan_batches

    interrupted = False
    nonce = uuid.uuid4().hex[:6]
    futures: dict[Any, list[Job]] = {}
    pending = deque(plan_batches(jobs, batch))
    with _Cluster(workers, scheduler) as cl, Journal(journal_path) as journal:
        aborted = True
        try:
            client = cl.client
            if scheduler and prep.ship:
                client.register_plugin(ShipFiles(prep.ship))
            ac = as_completed(with_results=True, raise_errors=False)
            window = _Window(client)

            def refill() -> None:
                while pending and len(futures) < window.size() and not stop.is_set():
                    task = pending.popleft()
                    job = task[0]
                    key = (f"run-{job.run}-{job.controller}-a{job.attempt}-"
                           f"{session.identity[:10]}-{nonce}")
                    if len(task) == 1:
                        fut = client.submit(_execute, job, key=key, pure=False)
                    else:
                        fut = client.submit(_execute_batch, task, key=f"{key}-b{len(task)}",
                                            pure=False)
                    futures[fut] = task
                    ac.add(fut)

            refill()
            last_record = time.monotonic()
            while True:
                if stop.is_set():
                    interrupted = True
                    break
                if not ac.has_ready():
                    if not futures and not pending:
                        break
                    if futures and time.monotonic() - last_record > stall_timeout:
                        session.stalled = tuple(sorted(j.key for t in futures.values()
                                                       for j in t))
                        session.n_not_started = len(pending)
                        interrupted = True
                        break
                    _wait_for_result(ac, stop)
                    refill()  # the window may have grown (workers joined the scheduler)
                    continue
                # with_results: the record is fetched as soon as the task finishes (a worker
                # that dies before that makes Dask recompute it: same record, runs are
                # deterministic; only the stateful test fault hooks could tell)
                fut, res = next(ac)
                task = futures.pop(fut)
                last_record = time.monotonic()
                got = res if isinstance(res, list) else [res]
                if not (len(got) == len(task) and all(
                        isinstance(r, dict) and r.get("run") == j.run
                        for r, j in zip(got, task, strict=True))):
                    exc = res if isinstance(res, BaseException) else (
                        fut.exception() if fut.status == "error" else None)
                    got = [_failure_record(j, exc, fut) for j in task]
                fut.release()
                for job, rec in zip(task, got, strict=True):
                    rec = {**rec, "campaign": session.identity, "attempt": job.attempt,
                           "max_attempts": session.max_attempts}
                    journal.append(rec)
                    if not is_final(rec, session.max_attempts):
                        session.n_retries += 1
                        if bar is not None:
                            bar.retry()
                        pending.appendleft([replace(job, attempt=job.attempt + 1)])
                        continue
                    session.new_records.append(rec)
                    session.arrivals.append(time.perf_counter())
                    if bar is not None:
                        bar.update(rec["status"])
                if stop_after is not None and len(session.new_records) >= stop_after:
                    interrupted = True
                    break
                refill()
            aborted = interrupted
        finally:
            session.n_cancelled = len(futures) if aborted else 0
            cl.close(abort=aborted, futures=list(futures))
            cl.cluster = cl.client = None  # closed: the context exit has nothing left to do
    return interrupted


def _wait_for_result(ac: Any, stop: SigintFlag, timeout: float = 0.1) -> None:
    """Sleep until a result arrives in ``ac``, ``stop`` is set, or ``timeout`` passes."""
    cond = getattr(ac, "thread_condition", None)  # notified by as_completed on arrival
    if cond is None:  # pragma: no cover - other distributed versions
        stop.wait(min(timeout, 0.02))
        return
    with cond:
        if not ac.has_ready() and not stop.is_set():
            cond.wait(timeout)


class _Window:
    """How many tasks may be in flight: the worker threads of the cluster (at least 1);
    for an external scheduler re-read every few seconds (workers may come and go)."""

    def __init__(self, client: Any) -> None:
        self.client = client
        self._size = 1
        self._at = -1e9

    def size(self) -> int:
        now = time.monotonic()
        if now - self._at > 5.0:
            self._at = now
            try:
                self._size = max(1, sum(self.client.nthreads().values()))
            except Exception:  # noqa: BLE001 - keep the last known size
                pass
        return self._size


def run_campaign(spec: CampaignSpec, out_dir: str | Path, *, workers: int | None = None,
                 scheduler: str | None = None, progress: bool = True,
                 runner: str = DEFAULT_RUNNER, stop_after: int | None = None,
                 write_plots: bool = True, resimulate_worst: int = 3,
                 stream: TextIO | None = None, allow_code_change: bool = False,
                 stop: SigintFlag | None = None, stall_timeout: float | None = None,
                 resume: bool = False, batch: int = 1) -> CampaignOutcome:
    """Run (or resume) ``spec`` writing into ``out_dir`` (see the module docstring).

    Parameters
    ----------
    spec : CampaignSpec
    out_dir : path
        Results directory (``campaign.json``, ``campaign.lock``, ``journal.jsonl``,
        ``runs.parquet``, ``runs.csv``, ``summary.json``, ``report.md``, plots).
    workers : int, optional
        Worker processes of the embedded cluster (default: one per core).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``) instead.
    progress : bool
        Draw the progress bar on ``stream`` (stderr).
    runner : str
        ``"module:function"`` simulating one run (default: the vfa simulator).
    stop_after : int, optional
        Stop after this many new final records (simulated interruption, for tests).
    write_plots : bool
        Also write the plots (and re-simulate the worst runs with logging).
    resimulate_worst : int
        How many worst runs to re-simulate for the trajectory plot.
    stream : text stream, optional
        Messages and progress (default stderr).
    allow_code_change : bool
        Resume a directory whose only changed input is the code version (else refused).
    stop : SigintFlag, optional
        A flag that stops the campaign when set (default: installed here on SIGINT).
    stall_timeout : float, optional
        Stop when runs are in flight and none has finished for this many seconds (workers
        frozen, a scheduler that lost them): one line names the runs in flight and how to
        resume; every finished run stays in the journal. Default
        :func:`default_stall_timeout` of the spec's per-run ``timeout`` and ``batch``.
    resume : bool
        Require ``out_dir`` to hold this campaign already (``--resume``); without it an
        existing directory of the same campaign is resumed too, a new one is started.
    batch : int
        Runs per task (``--batch``, :mod:`.batching`): with the compiled backend up to
        ``batch`` runs of a controller share one task and advance together in the
        lane-batched loop; 1 (default): one run per task. The records do not depend on it.

    Raises
    ------
    CampaignError
        Directory in use (lock), or it holds another campaign / a journal this campaign
        cannot vouch for (:mod:`.identity`, :func:`~.journal.load_journal`).
    CampaignSpecError, StepSizeError
        The spec does not fit its scenario, or its ``dt`` exceeds the RK4 limit.
    """
    stream = stream if stream is not None else sys.stderr
    if scheduler and workers is not None:
        raise CampaignError("--workers applies to the embedded cluster, not to --scheduler")
    if workers is not None and workers < 1:
        raise CampaignError(f"--workers must be >= 1 (got {workers})")
    if not (isinstance(batch, int) and batch >= 1):
        raise CampaignError(f"--batch must be an integer >= 1 (got {batch})")
    stall = default_stall_timeout(spec.timeout, batch) if stall_timeout is None else stall_timeout
    if not (stall > 0 and stall < float("inf")):
        raise CampaignError(f"--stall-timeout must be a finite number > 0 [s] (got {stall})")
    t0 = time.perf_counter()
    out = Path(out_dir)
    if resume and not (out / "campaign.json").is_file():
        raise CampaignError(f"--resume: {out} holds no campaign to resume (no campaign.json); "
                            "drop --resume to start it")
    from .adapter import prepare_backend

    # everything that can refuse the spec runs before the directory is touched
    prep = prepare_backend(spec, runner=runner)
    if batch > 1 and prep.backend == "compiled" and runner == DEFAULT_RUNNER:
        from .batching import lanes_for, prepare_batched

        prep = replace(prep, context=dict(prep.context))
        prep = replace(prep, ship={**prep.ship, **prepare_batched(spec, prep.context,
                                                                   lanes_for(batch))})
    eff = replace(spec, backend=prep.backend)
    with DirectoryLock(out):
        inputs = campaign_inputs(eff, runner)
        identity = identity_of(inputs)
        resumed, accepted, note = open_campaign_dir(
            out, identity, inputs, spec_meta(eff, runner),
            allow_code_change=allow_code_change)
        if prep.note:
            print(f"vfa campaign: {prep.note}", file=stream)
        if note:
            print(f"vfa campaign: {note}", file=stream)
        journal_path = out / "journal.jsonl"
        done = load_journal(journal_path, accepted)
        wanted = {(i, c) for i in range(eff.runs) for c in eff.controllers}
        skip = {k for k, r in done.items() if k in wanted and is_final(r, eff.max_attempts)}
        again = {k: int(done[k].get("attempt", 1)) + 1 for k in wanted
                 if k in done and k not in skip}
        fault_dir = str(out / ".faults") if eff.faults.any else None
        jobs = plan_jobs(eff, runner=runner, backend=prep.backend, context=prep.context,
                         fault_dir=fault_dir, skip=skip, attempts=again)
        total = len(wanted)
        if resumed or skip or again:
            retry = (f" ({len(again)} of them retries of infrastructure failures, attempt "
                     f"bound {eff.max_attempts})" if again else "")
            print(f"vfa campaign: resuming {out}: {len(skip)} of {total} runs already "
                  f"recorded (skipped), {len(jobs)} to do{retry}", file=stream)
        bar = Progress(total, skipped=len(skip), stream=stream, label=eff.name) \
            if progress else None
        session = _Session(identity=identity, max_attempts=eff.max_attempts)
        interrupted = False
        if jobs:
            own = stop is None
            stop = SigintFlag() if own else stop
            try:
                interrupted = _execute_jobs(jobs, workers, scheduler, prep, journal_path,
                                            session, bar, stop_after, stop, stall, batch)
            except KeyboardInterrupt:  # second Ctrl-C: the cluster is closed on the way out
                interrupted = True
            finally:
                if own:
                    stop.restore()
        if bar is not None:
            bar.close()
        all_records = load_journal(journal_path, accepted)
        files: tuple[str, ...] = ()
        if interrupted:
            n_rec = len([k for k, r in all_records.items()
                         if k in wanted and is_final(r, eff.max_attempts)])
            if session.stalled:
                print(stall_message(session, stall, n_rec, total, journal_path), file=stream)
            else:
                why = "stopped" if stop_after is not None and not (stop and stop.is_set()) \
                    else "interrupted (Ctrl-C)"
                print(f"vfa campaign: {why} after {len(session.new_records)} new runs"
                      f" ({session.n_cancelled} in progress cancelled, redone on resume); "
                      f"{n_rec} of {total} recorded in {journal_path}; rerun the same command "
                      "to resume (--resume makes it explicit)", file=stream)
        else:
            recs = [all_records[(i, c)] for i in range(eff.runs) for c in eff.controllers]
            files = write_all(out, eff, recs, runner=runner,
                                          backend_note=prep.note, write_plots=write_plots,
                                          resimulate_worst=resimulate_worst, stream=stream,
                                          context=prep.context)
    return CampaignOutcome(
        out_dir=out, n_total=total, n_new=len(session.new_records), n_skipped=len(skip),
        interrupted=interrupted, backend=prep.backend, backend_note=prep.note,
        wall_time=time.perf_counter() - t0, files=files, records=tuple(session.new_records),
        first_result_at=session.arrivals[0] if session.arrivals else None,
        last_result_at=session.arrivals[-1] if session.arrivals else None,
        n_retries=session.n_retries, stalled=session.stalled,
    )


def default_stall_timeout(run_timeout: float, batch: int = 1) -> float:
    """Seconds without a finished run after which a campaign is stalled: the hard bound of
    one task plus 55 s for the nanny to replace its worker. A task of one run ends its worker
    after ``2 x timeout + 5`` s (see :mod:`.watchdog`). A task of ``batch > 1`` runs
    (:func:`.batching.execute_batch`) journals its records when it returns: its lane-batched
    call is bounded by 2 x the sum of its runs' timeouts, and the runs it could not finish
    fall back to the single path (2 x timeout each), hence ``4 batch timeout``.

    Examples
    --------
    >>> default_stall_timeout(300.0)
    660.0
    >>> default_stall_timeout(300.0, batch=16)
    19260.0
    """
    hard = 2.0 * float(run_timeout) if batch == 1 else 4.0 * batch * float(run_timeout)
    return hard + 60.0


def stall_message(session: _Session, stall: float, n_rec: int, total: int,
                  journal_path: Path) -> str:
    """The one line printed when a campaign stalls (names the runs in flight)."""
    names = ", ".join(f"{c} run {i}" for i, c in session.stalled)
    later = f", {session.n_not_started} not started" if session.n_not_started else ""
    return (f"vfa campaign: stalled: no run finished for {stall:g} s; in flight: {names}"
            f"{later}; {n_rec} of {total} recorded in {journal_path}; check the workers, then "
            f"resume with the same command plus --resume (--out {journal_path.parent})")


def _execute(job: Job) -> dict:
    """The task run on a worker (module-level so it pickles by reference)."""
    from .job import execute_job

    return execute_job(job)


def _execute_batch(jobs: list[Job]) -> list[dict]:
    """The task of a batch of runs (:func:`.batching.execute_batch`)."""
    from .batching import execute_batch

    return execute_batch(jobs)
