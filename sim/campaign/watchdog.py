"""Per-run wall-clock timeout inside a Dask worker thread.

Dask runs tasks in worker threads, where ``signal.alarm`` is unavailable. :func:`call_with_timeout`
arms a timer that, on expiry, raises :class:`RunTimeout` *in the task thread* via
``PyThreadState_SetAsyncExc`` - delivered at the next Python bytecode, so it interrupts
pure-Python simulation loops and Python callbacks of ODE solvers. A run stuck inside one long
C call cannot be interrupted that way: after ``hard_factor x timeout`` a second timer ends the
worker process (``os._exit``); the Dask nanny replaces the worker and the scheduler retries the
run once, after which it is recorded as ``worker_died``.

Examples
--------
>>> call_with_timeout(lambda: 41 + 1, 5.0)
42
>>> import time
>>> try:
...     call_with_timeout(lambda: [time.sleep(0.01) for _ in range(1000)], 0.05)
... except RunTimeout as exc:
...     print("timeout")
timeout
"""

from __future__ import annotations

import ctypes
import os
import threading
from collections.abc import Callable
from typing import TypeVar

__all__ = ["RunTimeout", "call_with_timeout"]

T = TypeVar("T")


class RunTimeout(Exception):
    """A run exceeded its wall-clock limit."""


def _async_raise(tid: int, exc: type[BaseException] | None) -> None:
    ctypes.pythonapi.PyThreadState_SetAsyncExc(
        ctypes.c_ulong(tid), ctypes.py_object(exc) if exc is not None else None
    )


def call_with_timeout(fn: Callable[[], T], timeout: float, *, hard_factor: float | None = None
                      ) -> T:
    """Call ``fn()``; raise :class:`RunTimeout` if it runs longer than ``timeout`` seconds.

    Parameters
    ----------
    fn : callable
        No-argument callable (the run).
    timeout : float
        Wall-clock limit [s].
    hard_factor : float, optional
        If given, end the whole process after ``hard_factor * timeout + 5`` s when the soft
        timeout could not interrupt ``fn`` (stuck in C code). Only for worker processes.
    """
    tid = threading.get_ident()
    lock = threading.Lock()
    state = {"done": False, "fired": False}

    def fire() -> None:
        with lock:
            if state["done"]:
                return
            state["fired"] = True
            _async_raise(tid, RunTimeout)

    def hard_kill() -> None:
        with lock:
            if state["done"]:
                return
        os._exit(70)  # worker is replaced by its nanny; the run is retried once

    timer = threading.Timer(timeout, fire)
    timer.daemon = True
    hard = None
    if hard_factor is not None:
        hard = threading.Timer(hard_factor * timeout + 5.0, hard_kill)
        hard.daemon = True
        hard.start()
    timer.start()
    try:
        try:
            result = fn()
        finally:
            with lock:
                state["done"] = True
                fired = state["fired"]
            timer.cancel()
            if hard is not None:
                hard.cancel()
        if fired:  # fired just as fn returned: drop the pending exception, report a timeout
            _async_raise(tid, None)
            raise RunTimeout(f"run exceeded its {timeout:g} s wall-clock limit")
        return result
    except RunTimeout as exc:
        if not str(exc):
            raise RunTimeout(f"run exceeded its {timeout:g} s wall-clock limit") from None
        raise
