"""Ctrl-C handling of a campaign: the parent decides, the workers do not hear it.

A Ctrl-C typed in a terminal sends SIGINT to the whole foreground process group: the
campaign's parent *and* the Dask worker processes of its embedded ``LocalCluster`` (spawned
children in the same group). Left alone, every worker dies with a ``KeyboardInterrupt``
traceback and the parent waits for runs that never come. Here:

* the workers ignore SIGINT from their first instruction: :func:`sigint_immune_spawning`
  points ``multiprocessing``'s spawn executable at a two-line ``/bin/sh`` wrapper
  (``trap '' INT; exec python "$@"``). An ignored signal stays ignored across ``exec`` and
  CPython installs its ``KeyboardInterrupt`` handler only over the default disposition, so
  the worker - and every replacement the nanny spawns later - ignores it. As a second line,
  the worker preload :func:`dask_setup` (module ``vfa.sim.campaign.interrupt``) ignores
  SIGINT when the worker starts, in case the wrapper cannot be used (e.g. ``noexec``
  temporary directory: it is tested once before use);
* the parent turns the first SIGINT into a flag (:class:`SigintFlag`), polled every 0.1 s by
  the executor, which then cancels the futures, closes the workers with short timeouts (and
  kills those that do not stop, e.g. stuck in C code) and exits 130; runs in progress are
  not journaled and are redone on resume. A second Ctrl-C raises ``KeyboardInterrupt``.

Examples
--------
>>> flag = SigintFlag(install=False)
>>> flag.is_set(), flag.wait(0.01)
(False, False)
"""

from __future__ import annotations

import contextlib
import os
import shlex
import shutil
import signal
import subprocess
import tempfile
import threading
from collections.abc import Iterator
from typing import Any

__all__ = ["SigintFlag", "dask_setup", "sigint_immune_spawning"]


class SigintFlag:
    """The first SIGINT sets a flag; a second one raises ``KeyboardInterrupt``.

    Parameters
    ----------
    install : bool
        Install the handler (only possible in the main thread; otherwise the flag is inert
        and Ctrl-C keeps its default behaviour).
    """

    def __init__(self, install: bool = True) -> None:
        self._event = threading.Event()
        self._old: Any = None
        if install and threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handle)

    def _handle(self, signum: int, frame: Any) -> None:
        if self._event.is_set():
            raise KeyboardInterrupt
        self._event.set()

    def set(self) -> None:
        """Set the flag (as a first Ctrl-C would)."""
        self._event.set()

    def is_set(self) -> bool:
        """Whether Ctrl-C was pressed."""
        return self._event.is_set()

    def wait(self, timeout: float) -> bool:
        """Sleep up to ``timeout`` s, returning early (True) when the flag gets set."""
        return self._event.wait(timeout)

    def restore(self) -> None:
        """Put the previous SIGINT handler back."""
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
            self._old = None


def _wrapper_works(path: str) -> bool:
    try:
        res = subprocess.run([path, "-c", "import signal,sys; sys.exit(0 if "
                              "signal.getsignal(signal.SIGINT) == signal.SIG_IGN else 3)"],
                             capture_output=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return False
    return res.returncode == 0


@contextlib.contextmanager
def sigint_immune_spawning() -> Iterator[bool]:
    """While active, processes spawned by ``multiprocessing`` (start method ``spawn``)
    ignore SIGINT from their start; yields whether the wrapper is in use.

    The spawn executable is process-global: every ``spawn`` child started meanwhile (the
    campaign's Dask workers, and replacements of dead workers) is affected; it is restored
    on exit.
    """
    import multiprocessing.spawn as mp_spawn

    sh = "/bin/sh"
    if os.name != "posix" or not os.path.exists(sh):  # pragma: no cover
        yield False
        return
    real = mp_spawn.get_executable()
    if isinstance(real, bytes):  # pragma: no cover
        real = os.fsdecode(real)
    tmp = tempfile.mkdtemp(prefix="vfa-campaign-")
    wrapper = os.path.join(tmp, "python-sigint-ignored")
    try:
        with open(wrapper, "w") as fh:
            fh.write(f"#!{sh}\n# vfa campaign worker: ignore the terminal's Ctrl-C\n"
                     f"trap '' INT\nexec {shlex.quote(str(real))} \"$@\"\n")
        os.chmod(wrapper, 0o755)
        if not _wrapper_works(wrapper):
            yield False
            return
        mp_spawn.set_executable(wrapper)
        try:
            yield True
        finally:
            mp_spawn.set_executable(real)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def dask_setup(worker: Any = None) -> None:
    """Dask worker preload hook: ignore SIGINT in this worker process (main thread only)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
