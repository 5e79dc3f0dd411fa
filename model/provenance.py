"""Provenance of written results: code version and content hash (common rules).

Examples
--------
>>> content_hash({"b": 1, "a": [1.0, 2]}) == content_hash({"a": [1.0, 2], "b": 1})
True
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
import tempfile
from functools import lru_cache
from pathlib import Path

from vfa.model.lazy_import import lazy_module

_metadata = lazy_module("importlib.metadata")  # imported on first use (vfa.model.lazy_import)


def canonical_json(obj) -> str:
    """Canonical JSON text: sorted keys, no whitespace, floats via ``repr``."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def content_hash(obj) -> str:
    """``sha256:<hex>`` of :func:`canonical_json` of ``obj``."""
    return "sha256:" + hashlib.sha256(canonical_json(obj).encode()).hexdigest()


@lru_cache(maxsize=8)
def code_version(package: str = "vfa.model") -> dict[str, str]:
    """Package version and, when the source is a git work tree, ``git describe``
    (``package`` names the layer that wrote the file)."""
    version = installed_version("vfa")
    out = {"package": package, "version": "unknown" if version == "absent" else version}
    try:
        desc = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],
            cwd=Path(__file__).resolve().parent, capture_output=True, text=True, timeout=5,
        )
        if desc.returncode == 0 and desc.stdout.strip():
            out["git"] = desc.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def installed_version(dist: str) -> str:
    """The version of the installed distribution ``dist`` (``"absent"`` if none): the
    ``Version:`` header of its ``*.dist-info/METADATA`` on ``sys.path``, found without
    importing it, and without ``importlib.metadata`` (~25 ms to import; used only for a
    distribution installed some other way).

    Examples
    --------
    >>> installed_version("numpy") == __import__("numpy").__version__
    True
    >>> installed_version("no-such-distribution-vfa")
    'absent'
    """
    path = _dist_info_dirs().get(_normalized(dist))
    if path is not None:
        try:
            with open(os.path.join(path, "METADATA"), encoding="utf-8") as fh:
                for line in fh:
                    if line.startswith("Version:"):
                        return line.split(":", 1)[1].strip()
                    if not line.strip():
                        break
        except OSError:
            pass
    try:
        return _metadata.version(dist)
    except _metadata.PackageNotFoundError:
        return "absent"


def _normalized(name: str) -> str:
    return re.sub(r"[-_.]+", "_", name).lower()


@lru_cache(maxsize=1)
def _dist_info_dirs() -> dict[str, str]:
    """Normalized project name -> its ``.dist-info`` directory (first on ``sys.path``)."""
    out: dict[str, str] = {}
    for entry in sys.path:
        try:
            names = sorted(os.listdir(entry or "."))
        except OSError:
            continue
        for name in names:
            if name.endswith(".dist-info") and "-" in name:
                out.setdefault(_normalized(name[:-len(".dist-info")].split("-", 1)[0]),
                               os.path.join(entry or ".", name))
    return out


class ProvenanceError(ValueError):
    """A file carrying a content hash does not verify (edited, truncated or not ours)."""


def read_json(path: str | os.PathLike, what: str):
    """Parse the JSON file ``path`` (a ``what`` file); unreadable or invalid JSON raises
    :class:`ProvenanceError` naming the file."""
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except FileNotFoundError:
        raise ProvenanceError(f"{what} {path} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ProvenanceError(f"{path}: not a readable {what} ({exc})") from None


def verify_content_hash(meta, body, path: str | os.PathLike, what: str) -> str:
    """Check ``meta["content_hash"] == content_hash(body)`` and return the hash.

    ``body`` is the hashed part of the document (the ``points`` of a trim grid or gain
    tables, a design record without its ``meta``).

    Raises
    ------
    ProvenanceError
        No hash recorded, or the recomputed hash differs (the file was edited after it was
        written, or is corrupt).

    Examples
    --------
    >>> body = {"K": [[1.0]]}
    >>> verify_content_hash({"content_hash": content_hash(body)}, body, "D.json", "design")[:7]
    'sha256:'
    """
    recorded = meta.get("content_hash") if isinstance(meta, dict) else None
    if not recorded:
        raise ProvenanceError(f"{path}: {what} has no meta.content_hash; only files written by"
                              " vfa can be used (their hash is verified on loading)")
    try:
        actual = content_hash(body)
    except (TypeError, ValueError) as exc:
        raise ProvenanceError(f"{path}: {what} content cannot be hashed ({exc})") from None
    if actual != recorded:
        raise ProvenanceError(
            f"{path}: {what} content hash mismatch: the file records {recorded[:19]}... but "
            f"its content hashes to {actual[:19]}... (edited after it was written, or "
            "corrupt); regenerate it")
    return actual


def write_json_atomic(path: str | os.PathLike, doc) -> Path:
    """Write ``doc`` as JSON to ``path`` via a temp file + rename (never a partial file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(doc, fh, indent=1, allow_nan=False)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def store_entry(path: str | os.PathLike, body: dict) -> Path:
    """Write the cache entry ``body`` to ``path`` with ``meta.content_hash`` of it, atomically
    (:func:`write_json_atomic`); :func:`load_entry` reads it back.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> load_entry(store_entry(f"{d}/e.json", {"key": "k", "x": [1.0]}), "entry", "k")
    {'key': 'k', 'x': [1.0]}
    """
    return write_json_atomic(path, {"meta": {"content_hash": content_hash(body)}, **body})


def load_entry(path: str | os.PathLike, what: str, key: str) -> dict | None:
    """The body of the cache entry at ``path`` written by :func:`store_entry` whose ``key``
    is ``key``, or None when it is absent, unreadable, edited (its content hash does not
    verify) or of another key: a cache never uses an entry it cannot verify."""
    try:
        doc = read_json(path, what)
        body = {k: v for k, v in doc.items() if k != "meta"}
        verify_content_hash(doc.get("meta"), body, path, what)
    except (ProvenanceError, AttributeError):
        return None
    return body if body.get("key") == key else None

