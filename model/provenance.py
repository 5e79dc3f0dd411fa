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
import subprocess
import tempfile
from functools import lru_cache
from importlib import metadata
from pathlib import Path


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
    try:
        version = metadata.version("vfa")
    except metadata.PackageNotFoundError:  # pragma: no cover - not installed
        version = "unknown"
    out = {"package": package, "version": version}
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
