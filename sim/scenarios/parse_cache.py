"""Disk cache of validated scenario files: ``vfa sim`` without importing pydantic.

Checking a scenario file against its declared schema (:mod:`.scenario_schema`, pydantic)
costs 0.15-0.2 s of CPU in a fresh process (importing pydantic and building the models),
about a tenth of ``vfa sim fig6-1b --controller rd3 --backend compiled --t-final 1``. The
validated document is a pure function of what the key hashes: the file's text, the source
text of ``vfa.sim`` (the schema and the parser, the codegen cache's
:func:`~vfa.codegen.cache.source_hash`) and the installed pydantic version (read from its
metadata, not imported). An entry is a JSON file with the document in a type-exact
encoding (:func:`encode`: tuples, lists and non-finite floats come back as they went in)
and its content hash in ``meta`` (:mod:`vfa.model.provenance`, written atomically); one that
does not parse, verify or decode is validated again, never used. A file that fails
validation is never stored, so its error message is the validator's every time.

Examples
--------
>>> doc = {"steps": ((1.0, 2.0),), "outputs": ["q"], "gain": float("inf")}
>>> decode(encode(doc)) == doc, type(decode(encode(doc))["steps"])
(True, <class 'tuple'>)
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vfa.codegen.cache import source_hash
from vfa.model.provenance import content_hash, installed_version, load_entry, store_entry

__all__ = ["validated", "key", "encode", "decode", "SOURCE_PACKAGES", "SUBDIR"]

#: Packages whose source text determines a validated document.
SOURCE_PACKAGES: tuple[str, ...] = ("vfa.sim",)
#: Folder of the entries inside the cache directory.
SUBDIR = "scenario-files"
_WHAT = "scenario cache entry"


class _NotEncodable(TypeError):
    """A value :func:`encode` has no exact JSON form for."""


def encode(x: Any) -> Any:
    """``x`` (dicts with str keys, lists, tuples, str, bool, int, float, None) as JSON-ready
    values that :func:`decode` turns back into an equal value of the same types: a dict is
    ``{"d": ...}``, a tuple ``{"t": [...]}``, a non-finite float ``{"f": "inf"}``; raises
    ``TypeError`` for anything else."""
    if isinstance(x, dict):
        if not all(isinstance(k, str) for k in x):
            raise _NotEncodable("dict keys must be str")
        return {"d": {k: encode(v) for k, v in x.items()}}
    if isinstance(x, tuple):
        return {"t": [encode(v) for v in x]}
    if isinstance(x, list):
        return [encode(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return {"f": repr(x)}
    if x is None or type(x) in (str, bool, int, float):
        return x
    raise _NotEncodable(f"no exact JSON form for {type(x).__name__}")


def decode(x: Any) -> Any:
    """The inverse of :func:`encode`."""
    if isinstance(x, list):
        return [decode(v) for v in x]
    if isinstance(x, dict):
        (tag, v), = x.items()
        if tag == "d":
            return {k: decode(u) for k, u in v.items()}
        if tag == "t":
            return tuple(decode(u) for u in v)
        if tag == "f":
            return float(v)
        raise ValueError(f"unknown tag {tag!r}")
    return x


def _same(a: Any, b: Any) -> bool:
    """Equal, with the same types all the way down (``1 == 1.0``, ``(1,) != [1]``)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(u, v) for u, v in zip(a, b, strict=True))
    if isinstance(a, float) and math.isnan(a):
        return math.isnan(b)
    return a == b


def key(text: str) -> str:
    """Content hash identifying the validated document of the scenario file ``text`` with
    this code and this pydantic."""
    return content_hash({"file": text, "code": source_hash(SOURCE_PACKAGES),
                         "pydantic": installed_version("pydantic")})


def _path(cache_dir: str | os.PathLike, k: str) -> Path:
    return Path(cache_dir) / SUBDIR / f"{k.removeprefix('sha256:')}.json"


def _load(cache_dir: str | os.PathLike, k: str) -> dict[str, Any] | None:
    body = load_entry(_path(cache_dir, k), _WHAT, k)
    try:
        out = None if body is None else decode(body["document"])
    except (KeyError, TypeError, ValueError, AttributeError):
        return None
    return out if isinstance(out, dict) else None


def validated(cache_dir: str | os.PathLike, text: str,
              validate: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """The validated document of the scenario file ``text``: from the cache in
    ``cache_dir``, else ``validate()`` (stored when its encoding is exact)."""
    k = key(text)
    hit = _load(cache_dir, k)
    if hit is not None:
        return hit
    top = validate()
    try:
        enc = encode(top)
    except _NotEncodable:
        return top
    if _same(decode(enc), top):
        store_entry(_path(cache_dir, k), {"key": k, "document": enc})
    return top
