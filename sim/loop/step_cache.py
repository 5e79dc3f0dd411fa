"""Disk cache of the closed loop's integration step (one CasADi Function per key).

Building the step of the 3-wing rd3 loop (ETDRK4 on the tuner groups, RK4 on the rest, then
common-subexpression elimination) takes 0.62 s of the 2.0 s of ``vfa sim fig6-1b
--controller rd3 --backend compiled --t-final 1``; reading it back with
``casadi.Function.deserialize`` takes 0.03 s, and the read Function serializes to the same
text (so the compiled library's key, computed from that text, is unchanged). The step is a
pure function of what the key hashes: the serialized closed-loop right-hand side, the law's
``sample`` Function, its exponential groups and state layout, the closed-loop state layout,
the source text of the packages that build the step (:data:`SOURCE_PACKAGES`: ``vfa.sim``
holds ``closed_loop.py``, ``vfa.model`` the integrators, phi functions and layouts; the
codegen cache's :func:`~vfa.codegen.cache.source_hash`), and the CasADi and numpy versions.
An entry is a JSON file with the serialized text and its content hash in ``meta``
(:mod:`vfa.model.provenance`, written atomically); one that does not parse, verify or
deserialize is rebuilt, never used.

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
import json
import os
from pathlib import Path

import casadi as ca
import numpy as np
from vfa.codegen.cache import source_hash
from vfa.model.provenance import (
    ProvenanceError,
    content_hash,
    read_json,
    verify_content_hash,
    write_json_atomic,
)

__all__ = ["step_key", "load", "load_text", "store", "SOURCE_PACKAGES", "SUBDIR"]

#: Packages whose source text determines the step.
SOURCE_PACKAGES: tuple[str, ...] = ("vfa.sim", "vfa.model")
#: Folder of the entries inside the cache directory.
SUBDIR = "closed-loop-steps"
#: What an entry is called in error messages.
_WHAT = "closed-loop step cache entry"


def step_key(rhs: ca.Function, sample: ca.Function | None, exponential: list[dict],
             layouts: dict) -> str:
    """sha256 (hex) identifying the step built from these parts (module docstring)."""
    h = hashlib.sha256()
    for part in (rhs.serialize(), "" if sample is None else sample.serialize(),
                 json.dumps(exponential, sort_keys=True), json.dumps(layouts, sort_keys=True),
                 ca.__version__, np.__version__, source_hash(SOURCE_PACKAGES)):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def _path(cache_dir: str | os.PathLike, key: str) -> Path:
    return Path(cache_dir) / SUBDIR / f"{key}.json"


def load_text(cache_dir: str | os.PathLike, key: str) -> str | None:
    """The verified serialized text of ``key``, or None (absent, unreadable or not
    verifying)."""
    path = _path(cache_dir, key)
    try:
        doc = read_json(path, _WHAT)
        text = doc["function"]
        verify_content_hash(doc.get("meta"), text, path, _WHAT)
    except (ProvenanceError, KeyError, TypeError, AttributeError):
        return None
    return text if isinstance(text, str) else None


def load(cache_dir: str | os.PathLike, key: str) -> ca.Function | None:
    """The cached Function of ``key``, or None (absent, unreadable, not verifying or not a
    serialized Function)."""
    text = load_text(cache_dir, key)
    try:
        return None if text is None else ca.Function.deserialize(text)
    except RuntimeError:
        return None


def store(cache_dir: str | os.PathLike, key: str, f: ca.Function) -> None:
    """Write ``f`` under ``key`` (the serialized text and its content hash), atomically."""
    text = f.serialize()
    write_json_atomic(_path(cache_dir, key),
                      {"meta": {"content_hash": content_hash(text)}, "function": text})
