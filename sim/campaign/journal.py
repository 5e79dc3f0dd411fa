"""Append-only per-run journal (JSON lines) that makes a campaign resumable.

``DIR/journal.jsonl`` gets one line per finished attempt of a run, written by the parent
process only, flushed after every record (and fsync'ed at most every half second). Every
record carries the campaign identity (``"campaign"``, see :mod:`.identity`), its attempt
number (``"attempt"``) and the bound in force (``"max_attempts"``). The last record of a
``(run, controller)`` wins.

On restart the journal is read back by :func:`load_journal`, which refuses (with
:class:`~.errors.CampaignError`, naming the line) a record that is not a JSON object with an
integer ``run`` >= 0, a string ``controller``, a known ``status`` and an accepted
``campaign`` identity. Only a *torn* last line - no trailing newline, not valid JSON: the
process died mid-write - is ignored (and cut off by :class:`Journal` before it appends), so
that run is simply redone. :func:`read_journal` is the lenient reader (skips what it cannot
parse) for tools and tests.

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> with Journal(d / "journal.jsonl") as j:
...     j.append({"run": 0, "controller": "rd1", "status": "ok", "campaign": "abc"})
>>> sorted(load_journal(d / "journal.jsonl", {"abc"}))
[(0, 'rd1')]
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .errors import CampaignError
from .job import STATUSES

__all__ = ["Journal", "load_journal", "read_journal"]


def _lines(path: Path) -> Iterator[tuple[int, str, bool]]:
    """``(line number, text, complete)``; ``complete`` is False for a last line without
    its newline."""
    with open(path, encoding="utf-8", errors="replace", newline="") as fh:
        for no, line in enumerate(fh, start=1):
            yield no, line, line.endswith("\n")


def read_journal(path: Path) -> dict[tuple[int, str], dict]:
    """Records by ``(run, controller)``; later lines win; unparsable lines are skipped."""
    out: dict[tuple[int, str], dict] = {}
    if not path.exists():
        return out
    for _, line, _ in _lines(path):
        line = line.strip()
        if not line:
            continue
        try:
            rec = json.loads(line)
            key = (int(rec["run"]), str(rec["controller"]))
        except (ValueError, KeyError, TypeError):
            continue
        out[key] = rec
    return out


def _check_record(rec: Any, accepted: frozenset[str] | set[str] | None) -> str | None:
    """Why ``rec`` is not a valid record of this campaign (None when it is)."""
    if not isinstance(rec, dict):
        return f"not a JSON object ({type(rec).__name__})"
    for key in ("run", "controller", "status"):
        if key not in rec:
            return f"record without {key!r}"
    run = rec["run"]
    if isinstance(run, bool) or not isinstance(run, int) or run < 0:
        return f"'run' must be an integer >= 0 (got {run!r})"
    if not isinstance(rec["controller"], str):
        return f"'controller' must be a string (got {rec['controller']!r})"
    if rec["status"] not in STATUSES:
        return f"unknown status {rec['status']!r} (known: {', '.join(STATUSES)})"
    if accepted is not None:
        ident = rec.get("campaign")
        if not isinstance(ident, str):
            return "record without a campaign identity ('campaign'; written by an older vfa?)"
        if ident not in accepted:
            return f"record of another campaign (identity {ident[:12]}..)"
    return None


def load_journal(path: Path, accepted: frozenset[str] | set[str] | None
                 ) -> dict[tuple[int, str], dict]:
    """The journal's records by ``(run, controller)`` (last wins), strictly validated.

    Parameters
    ----------
    path : Path
        ``journal.jsonl`` (missing = empty).
    accepted : set of str or None
        Campaign identities whose records belong here (None: do not check identities).

    Raises
    ------
    CampaignError
        On the first malformed or foreign record, naming its line (a torn last line is
        ignored).
    """
    out: dict[tuple[int, str], dict] = {}
    if not path.exists():
        return out
    for no, line, complete in _lines(path):
        text = line.strip()
        if not text:
            continue
        try:
            rec = json.loads(text)
        except ValueError:
            if not complete:  # torn by a crash mid-write: redo that run
                continue
            raise CampaignError(
                f"{path} line {no}: malformed record (not valid JSON): {text[:60]!r}; the "
                "journal was edited or corrupted - fix or remove that line, or use another "
                "--out"
            ) from None
        why = _check_record(rec, accepted)
        if why is not None:
            raise CampaignError(
                f"{path} line {no}: {why}; refusing to resume from a journal this campaign "
                "cannot vouch for - fix or remove that line, or use another --out"
            )
        out[(rec["run"], rec["controller"])] = rec
    return out


class Journal:
    """Append records to a JSON-lines file (context manager)."""

    def __init__(self, path: Path, fsync_interval: float = 0.5) -> None:
        self.path = Path(path)
        self.fsync_interval = fsync_interval
        self._fh: Any = None
        self._last_sync = 0.0

    def __enter__(self) -> Journal:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and self.path.stat().st_size > 0:
            self._repair_tail()
        self._fh = open(self.path, "a", encoding="utf-8")
        return self

    def _repair_tail(self) -> None:
        """A last line without newline: complete it if it parses, else cut it off (torn)."""
        with open(self.path, "rb+") as fh:
            fh.seek(-1, os.SEEK_END)
            if fh.read(1) == b"\n":
                return
            size = fh.seek(0, os.SEEK_END)
            block = min(size, 1 << 20)
            fh.seek(size - block)
            tail = fh.read(block)
            cut = tail.rfind(b"\n") + 1  # start of the last line within the block
            try:
                json.loads(tail[cut:])
            except ValueError:
                fh.truncate(size - block + cut)
            else:
                fh.write(b"\n")

    def append(self, record: dict) -> None:
        """Write one record and flush it."""
        self._fh.write(json.dumps(record, sort_keys=True, allow_nan=True) + "\n")
        self._fh.flush()
        now = time.monotonic()
        if now - self._last_sync >= self.fsync_interval:
            os.fsync(self._fh.fileno())
            self._last_sync = now

    def __exit__(self, *exc: object) -> None:
        if self._fh is not None:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            self._fh = None
