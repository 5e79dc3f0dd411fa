"""A dependency-free progress bar on stderr: done/total, runs/s, ETA, failures.

On a terminal the bar redraws in place (at most 10 times a second); otherwise (logs, CI) it
prints a line every ``log_every`` seconds. Rates count only runs finished in this session
(skipped, already-journaled runs are shown separately).

Examples
--------
>>> import io
>>> s = io.StringIO()
>>> p = Progress(10, skipped=2, stream=s, label="demo")
>>> for _ in range(8):
...     p.update("ok")
>>> p.close()
>>> "10/10" in s.getvalue()
True
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from typing import TextIO

__all__ = ["Progress", "format_duration"]


def format_duration(seconds: float) -> str:
    """``h:mm:ss`` or ``m:ss``.

    Examples
    --------
    >>> format_duration(75), format_duration(3725)
    ('1:15', '1:02:05')
    """
    if seconds != seconds or seconds == float("inf"):
        return "--:--"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


class Progress:
    """Progress of ``total`` runs of which ``skipped`` were already done."""

    def __init__(self, total: int, skipped: int = 0, stream: TextIO | None = None,
                 label: str = "campaign", log_every: float = 10.0, width: int = 28) -> None:
        self.total = total
        self.skipped = skipped
        self.done = skipped
        self.stream = stream if stream is not None else sys.stderr
        self.label = label
        self.log_every = log_every
        self.width = width
        self.counts: Counter[str] = Counter()
        self.retries = 0
        self.t0 = time.perf_counter()
        self._last = 0.0
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    @property
    def rate(self) -> float:
        """Runs per second in this session."""
        el = time.perf_counter() - self.t0
        n = self.done - self.skipped
        return n / el if el > 0 and n > 0 else 0.0

    def line(self) -> str:
        """The current progress line."""
        frac = self.done / self.total if self.total else 1.0
        fill = int(round(frac * self.width))
        rate = self.rate
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        bad = sum(v for k, v in self.counts.items() if k != "ok")
        return (f"{self.label} [{'#' * fill}{'.' * (self.width - fill)}] "
                f"{self.done}/{self.total} {rate:6.2f} runs/s ETA {format_duration(eta)}"
                f" elapsed {format_duration(time.perf_counter() - self.t0)}"
                + (f" not-ok {bad}" if bad else "")
                + (f" retried {self.retries}" if self.retries else "")
                + (f" (skipped {self.skipped})" if self.skipped else ""))

    def update(self, status: str = "ok") -> None:
        """Count one finished run and redraw if due."""
        self.done += 1
        self.counts[status] += 1
        now = time.perf_counter()
        due = (now - self._last >= 0.1) if self._tty else (now - self._last >= self.log_every)
        if due or self.done == self.total:
            self._draw(final=False)
            self._last = now
            self._drawn_at = self.done

    def retry(self) -> None:
        """Count an attempt that ended in an infrastructure failure and is resubmitted."""
        self.retries += 1

    def _draw(self, final: bool) -> None:
        if self._tty:
            self.stream.write("\r" + self.line() + ("\n" if final else ""))
        else:
            self.stream.write(self.line() + "\n")
        self.stream.flush()

    def close(self) -> None:
        """Final redraw (skipped when the last state is already on screen, off a tty)."""
        if self._tty:
            self._draw(final=True)
        elif getattr(self, "_drawn_at", -1) != self.done:
            self._draw(final=True)
