"""Progress of a run on a terminal: simulated time and rate, quiet when not a terminal.

``vfa sim`` passes :func:`terminal_progress` to :func:`vfa.sim.loop.simulate.simulate`: on a
terminal (``stream.isatty()``) it rewrites one line
``[sim] fig6-1b rd3: t = 123.4 / 600 s (21 %), 45.6 sim-s/s`` at most every 0.2 s and ends
it with a newline; piped or redirected, it prints nothing (logs stay clean).

Examples
--------
>>> import io
>>> terminal_progress("fig4-5a rd1", io.StringIO()) is None   # not a terminal: no callback
True
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Progress", "terminal_progress"]


class Progress:
    """Callable ``(t, t_final)`` writing the progress line to ``stream`` (module docstring).

    Parameters
    ----------
    label : str
        Shown after ``[sim]``.
    stream : text stream
        Where to write (a terminal).
    min_interval : float
        Seconds of wall time between two updates (the final one is always written).
    clock : callable
        Wall clock (injectable for tests).

    Examples
    --------
    >>> import io
    >>> s = io.StringIO(); ticks = iter([0.0, 1.0, 2.0])
    >>> p = Progress("case", s, clock=lambda: next(ticks))
    >>> p(30.0, 60.0); p(60.0, 60.0)
    >>> s.getvalue().splitlines()[-1].strip()
    '[sim] case: t = 60 / 60 s (100 %), 30 sim-s/s'
    >>> ticks = iter([0.0, 1.0]); q = Progress("case", io.StringIO(), clock=lambda: next(ticks))
    >>> q.finish(5.0, 60.0)
    >>> q.stream.getvalue().strip()
    '[sim] case: t = 5 / 60 s (8 %), 5 sim-s/s, stopped'
    """

    def __init__(self, label: str, stream: TextIO, min_interval: float = 0.2,
                 clock: Callable[[], float] = time.perf_counter):
        self.label, self.stream, self.min_interval, self.clock = label, stream, min_interval, clock
        self.t0 = clock()
        self.last = -float("inf")
        self.done = False
        self.width = 0

    def __call__(self, t: float, t_final: float) -> None:
        final = t >= t_final - 1e-12
        now = self.clock()
        if self.done or (not final and now - self.last < self.min_interval):
            return
        self._write(now, t, t_final, "", final)

    def finish(self, t: float, t_final: float) -> None:
        """Close the line of a run that stopped at ``t < t_final`` (left the envelope)."""
        if not self.done:
            self._write(self.clock(), t, t_final, ", stopped", True)

    def _write(self, now: float, t: float, t_final: float, tail: str, final: bool) -> None:
        self.last = now
        rate = t / max(now - self.t0, 1e-9)
        pct = 100.0 * t / t_final if t_final > 0 else 100.0
        line = (f"[sim] {self.label}: t = {t:.4g} / {t_final:.4g} s ({pct:.0f} %), "
                f"{rate:.3g} sim-s/s{tail}")
        self.stream.write("\r" + line.ljust(self.width) + ("\n" if final else ""))
        self.stream.flush()
        self.width, self.done = len(line), final


def terminal_progress(label: str, stream: TextIO | None = None) -> Progress | None:
    """A :class:`Progress` on ``stream`` (default ``sys.stderr``) when it is a terminal,
    else None (no output when piped)."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return Progress(label, stream) if callable(isatty) and isatty() else None
