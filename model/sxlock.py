"""One process-wide lock for building CasADi expression graphs.

CasADi's symbolic nodes are reference-counted without atomic operations, so two threads that
build or copy SX expressions at the same time can corrupt the counts and crash the process.
Numeric evaluation of a built Function with its own work memory is safe to run concurrently
(the compiled backend releases the GIL in C, the Python backend evaluates through per-thread
buffers). Every place that builds expressions in code that may run on several threads (a
Dask worker with 2 threads, a thread pool of runs) holds :data:`SX_LOCK` while it does.

Examples
--------
>>> with SX_LOCK:
...     pass
"""

from __future__ import annotations

import functools
import threading

__all__ = ["SX_LOCK", "sx_locked"]

#: Re-entrant: a locked builder may call another one.
SX_LOCK = threading.RLock()


def sx_locked(fn):
    """Decorator: run ``fn`` holding :data:`SX_LOCK` (a function that builds expressions).

    Examples
    --------
    >>> @sx_locked
    ... def build():
    ...     return 1
    >>> build()
    1
    """
    @functools.wraps(fn)
    def locked(*args, **kwargs):
        with SX_LOCK:
            return fn(*args, **kwargs)

    return locked
