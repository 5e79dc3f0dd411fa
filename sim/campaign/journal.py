"""Append-only per-run journal (JSON lines) that makes a campaign resumable.

``DIR/campaign.json`` holds the spec and its identity hash (:meth:`CampaignSpec.identity`);
``DIR/journal.jsonl`` gets one line per finished run, written by the parent process only,
flushed after every record (and fsync'ed at most every half second). On restart the journal is
read back; a torn last line (the process died mid-write) is ignored and the run redone.
A directory written by a different spec identity is refused rather than mixed.

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> with Journal(d / "journal.jsonl") as j:
...     j.append({"run": 0, "controller": "rd1", "status": "ok"})
>>> sorted(read_journal(d / "journal.jsonl"))
[(0, 'rd1')]
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

from .errors import CampaignError

__all__ = ["Journal", "check_identity", "read_journal"]


def read_journal(path: Path) -> dict[tuple[int, str], dict]:
    """Records by ``(run, controller)``; later lines win; torn/invalid lines are skipped."""
    out: dict[tuple[int, str], dict] = {}
    if not path.exists():
        return out
    with open(path, encoding="utf-8") as fh:
        for line in fh:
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


class Journal:
    """Append records to a JSON-lines file (context manager)."""

    def __init__(self, path: Path, fsync_interval: float = 0.5) -> None:
        self.path = Path(path)
        self.fsync_interval = fsync_interval
        self._fh: Any = None
        self._last_sync = 0.0

    def __enter__(self) -> Journal:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # a torn last line from a crash must not glue onto the next record
        if self.path.exists() and self.path.stat().st_size > 0:
            with open(self.path, "rb") as fh:
                fh.seek(-1, os.SEEK_END)
                torn = fh.read(1) != b"\n"
        else:
            torn = False
        self._fh = open(self.path, "a", encoding="utf-8")
        if torn:
            self._fh.write("\n")
        return self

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


def check_identity(out_dir: Path, identity: str, spec_dict: dict) -> bool:
    """Create ``campaign.json`` or check that ``out_dir`` belongs to this spec identity.

    Returns True when the directory already held this campaign (a resume).

    Raises
    ------
    CampaignError
        If ``out_dir`` holds a campaign with another identity.
    """
    meta = out_dir / "campaign.json"
    if meta.exists():
        try:
            old = json.loads(meta.read_text())
        except ValueError as exc:
            raise CampaignError(f"{meta} is not valid JSON; remove it or use another --out")\
                from exc
        if old.get("identity") != identity:
            raise CampaignError(
                f"{out_dir} holds another campaign (identity {str(old.get('identity'))[:12]}"
                f" != {identity[:12]}: spec, seed, parameters or backend differ); "
                "use another --out"
            )
        return True
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = meta.with_suffix(".json.tmp")
    tmp.write_text(json.dumps({"identity": identity, "spec": spec_dict}, indent=2,
                              sort_keys=True, default=str))
    os.replace(tmp, meta)
    return False
