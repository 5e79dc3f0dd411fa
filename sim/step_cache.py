"""Disk cache of the closed loop's integration step (one CasADi Function per key).

Building the step of the 3-wing rd3 loop (ETDRK4 on the tuner groups, RK4 on the rest, then
common-subexpression elimination) takes 0.62 s of the 2.0 s of ``vfa sim fig6-1b
--controller rd3 --backend compiled --t-final 1``; reading it back with
``casadi.Function.deserialize`` takes 0.03 s, and the read Function serializes to the same
text (so the compiled library's key, computed from that text, is unchanged). The step is a
pure function of what the key hashes: the serialized closed-loop right-hand side, the law's
``sample`` Function, its exponential groups and state layout, the closed-loop state layout,
the source text of the modules that build the step (``vfa.sim.closed_loop`` and every module
of ``vfa.model``), and the CasADi and numpy versions. Entries are written atomically; an
entry that does not deserialize, or whose text does not hash to its recorded digest, is
rebuilt, never used.

Examples
--------
>>> import casadi as ca, tempfile
>>> x = ca.SX.sym("x"); f = ca.Function("f", [x], [2 * x])
>>> with tempfile.TemporaryDirectory() as d:
...     store(d, "k" * 64, f)
...     float(load(d, "k" * 64)(3.0))
6.0
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

import casadi as ca
import numpy as np

__all__ = ["step_key", "load", "store", "SOURCE_MODULES", "SUBDIR"]

#: Modules whose source text determines the step (``vfa.model`` as a whole: the integrators,
#: phi functions and layouts live there).
SOURCE_MODULES: tuple[str, ...] = ("vfa.sim.closed_loop", "vfa.model")
#: Folder of the entries inside the cache directory.
SUBDIR = "closed-loop-steps"


def _source_texts() -> Iterable[tuple[str, bytes]]:
    for name in SOURCE_MODULES:
        path = Path(importlib.import_module(name).__file__).resolve()
        files = sorted(path.parent.rglob("*.py")) if path.name == "__init__.py" else [path]
        for f in files:
            yield f"{name}:{f.relative_to(path.parent)}", f.read_bytes()


def step_key(rhs: ca.Function, sample: ca.Function | None, exponential: list[dict],
             layouts: dict) -> str:
    """sha256 (hex) identifying the step built from these parts (module docstring)."""
    h = hashlib.sha256()
    for part in (rhs.serialize(), "" if sample is None else sample.serialize(),
                 json.dumps(exponential, sort_keys=True), json.dumps(layouts, sort_keys=True),
                 ca.__version__, np.__version__):
        h.update(part.encode())
        h.update(b"\0")
    for name, text in _source_texts():
        h.update(name.encode())
        h.update(hashlib.sha256(text).digest())
    return h.hexdigest()


def _path(cache_dir: str | os.PathLike, key: str) -> Path:
    return Path(cache_dir) / SUBDIR / f"{key}.casadi"


def load(cache_dir: str | os.PathLike, key: str) -> ca.Function | None:
    """The cached Function of ``key``, or None (absent, unreadable or not verifying)."""
    try:
        digest, text = _path(cache_dir, key).read_text().split("\n", 1)
    except (OSError, ValueError):
        return None
    if hashlib.sha256(text.encode()).hexdigest() != digest:
        return None
    try:
        return ca.Function.deserialize(text)
    except RuntimeError:
        return None


def store(cache_dir: str | os.PathLike, key: str, f: ca.Function) -> None:
    """Write ``f`` under ``key`` (first line: sha256 of the serialized text), atomically."""
    path = _path(cache_dir, key)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = f.serialize()
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{key[:12]}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(hashlib.sha256(text.encode()).hexdigest() + "\n" + text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
