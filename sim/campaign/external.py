"""A Dask scheduler and worker processes on this host, started with the ``dask`` CLI modules.

For checks and benchmarks of campaigns on a cluster the campaign did not start
(``vfa campaign --scheduler``): real processes, threaded workers, each behind its nanny, as a
user starts them by hand (``dask scheduler``, ``dask worker --nthreads N``).

Examples
--------
>>> with dask_processes(Path(tempfile.mkdtemp()), [2]) as (address, pids):  # doctest: +SKIP
...     run_campaign(spec, "out", scheduler=address)
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

__all__ = ["dask_processes"]


@contextlib.contextmanager
def dask_processes(tmp: Path, threads: list[int], start_timeout: float = 90.0
                   ) -> Iterator[tuple[str, list[int]]]:
    """A ``dask scheduler`` and one ``dask worker`` (with its nanny) per entry of ``threads``
    (its thread count), files under ``tmp``; yields the scheduler address and the pids of the
    worker processes. On exit every process is resumed (if stopped) and terminated.

    Raises
    ------
    TimeoutError
        The scheduler or the workers did not come up within ``start_timeout`` seconds.
    """
    from distributed import Client

    tmp.mkdir(parents=True, exist_ok=True)
    sched_file = tmp / "scheduler.json"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--scheduler-file",
         str(sched_file), "--host", "127.0.0.1", "--port", "0", "--no-dashboard"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    pids: list[int] = []
    try:
        address = _scheduler_address(sched_file, procs[0], start_timeout)
        for i, n in enumerate(threads):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                 str(sched_file), "--nthreads", str(n), "--nworkers", "1",
                 "--no-dashboard", "--local-directory", str(tmp / f"w{i}"), "--name", f"w{i}"],
                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(len(threads), timeout=start_timeout)
            pids = sorted(c.run(os.getpid).values())
        yield address, pids
    finally:
        for pid in pids:  # a worker a caller froze (SIGSTOP) must be able to stop
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGCONT)
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)


def _scheduler_address(sched_file: Path, proc: subprocess.Popen, timeout: float) -> str:
    """The address the scheduler writes into its scheduler file (waits for it)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return json.loads(sched_file.read_text())["address"]
        except (OSError, ValueError, KeyError):
            pass
        if time.monotonic() > deadline or proc.poll() is not None:
            raise TimeoutError(f"the Dask scheduler did not start within {timeout:g} s")
        time.sleep(0.1)
