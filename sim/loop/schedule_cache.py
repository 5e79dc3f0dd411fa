"""Disk cache of the gain schedules a run designs from the model (``[controller] gains =
"scheduled"``).

``vfa sim fig6-1b --controller rd3`` designs rd3 at the five eta0 points of
:data:`~vfa.model.grid.DEFAULT_ETA0_DEG`: 55 Riccati solves and the import of
``scipy.linalg`` (0.2-0.3 s), together about a third of the command's CPU time. The
schedule is a pure function of what the key hashes: the model variant, the design, the
eta0 grid, the design's sensor model and parameters, the source text of the packages that
trim, linearize and design (:data:`SOURCE_PACKAGES`, the codegen cache's
:func:`~vfa.codegen.cache.source_hash`) and the versions of the numerical libraries
(:data:`LIBRARIES`, read from the installed metadata, not imported). An entry is a JSON
file holding each point's design record (``to_dict()``, the form ``tables.json`` stores and
:meth:`~vfa.controller.runtime.schedule.GainSchedule.from_table` reads) and its content
hash in ``meta`` (:mod:`vfa.model.provenance`, written atomically); one that does not
parse or verify is designed again, never used.

Examples
--------
>>> import tempfile
>>> from vfa.controller.runtime.schedule import GainSchedule
>>> k = key({"variant": "thesis", "design": "rd3"})
>>> with tempfile.TemporaryDirectory() as d:
...     load(d, k) is None
True
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from vfa.codegen.cache import source_hash
from vfa.controller.runtime.schedule import GainSchedule
from vfa.model.provenance import (
    ProvenanceError,
    content_hash,
    installed_version,
    load_entry,
    store_entry,
)

__all__ = ["key", "load", "store", "SOURCE_PACKAGES", "LIBRARIES", "SUBDIR"]

#: Packages whose source text determines a schedule (trim and linearization, the designs,
#: the run's design parameters).
SOURCE_PACKAGES: tuple[str, ...] = ("vfa.model", "vfa.controller", "vfa.sim")
#: Libraries whose versions determine a schedule's last bits.
LIBRARIES: tuple[str, ...] = ("numpy", "scipy", "slycot", "casadi")
#: Folder of the entries inside the cache directory.
SUBDIR = "gain-schedules"
_WHAT = "gain-schedule cache entry"


def key(inputs: dict[str, Any]) -> str:
    """Content hash identifying the schedule designed from ``inputs`` (JSON-ready: variant,
    design, grid, sensor, parameters) with this code and these libraries."""
    return content_hash({"inputs": inputs, "code": source_hash(SOURCE_PACKAGES),
                         "libraries": {lib: installed_version(lib) for lib in LIBRARIES}})


def _path(cache_dir: str | os.PathLike, k: str) -> Path:
    return Path(cache_dir) / SUBDIR / f"{k.removeprefix('sha256:')}.json"


def load(cache_dir: str | os.PathLike, k: str) -> GainSchedule | None:
    """The cached schedule of key ``k``, or None (absent, unreadable or not verifying)."""
    body = load_entry(_path(cache_dir, k), _WHAT, k)
    try:
        return None if body is None else GainSchedule.from_pairs(
            [(p["eta"], p["record"]) for p in body["points"]])
    except (ProvenanceError, KeyError, TypeError, ValueError):
        return None


def store(cache_dir: str | os.PathLike, k: str, pairs: list[tuple[float, Any]]) -> Path:
    """Write the schedule of ``(eta_rad, design record)`` pairs under key ``k``."""
    return store_entry(_path(cache_dir, k), {
        "key": k, "points": [{"eta": float(e), "record": r.to_dict()} for e, r in pairs]})
