"""Content-hash cache of generated/compiled artefacts in the build directory.

A build is identified by the sha256 of its *inputs*: the serialized CasADi Functions that are
compiled (law, closed loop: they carry the gain tables, the plant structure and the
integration scheme), the controller's initial state and names, the source code that writes
the C around them (the ``vfa.codegen`` modules), the CasADi version and the compiler flags.
A build directory holds ``manifest.json`` with that key; :func:`is_current` compares it,
:func:`atomic_build` builds into a temporary sibling directory and renames it into place
only on success (a failed build never leaves a half-written result).

Examples
--------
>>> key = build_key({"kind": "rd3"})
>>> len(key)
64
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

import casadi as ca

from . import toolchain

#: Packages whose source text determines the generated C.
SOURCE_PACKAGES: tuple[str, ...] = ("vfa.codegen",)


def source_hash(packages: tuple[str, ...] = SOURCE_PACKAGES) -> str:
    """sha256 over the ``*.py`` sources of ``packages`` and their sub-packages (default
    :data:`SOURCE_PACKAGES`), sorted by path: one package's is :func:`_package_hash`, several
    packages' the hash of theirs."""
    if len(packages) == 1:
        return _package_hash(packages[0])
    return toolchain.content_hash({pkg: _package_hash(pkg) for pkg in packages})


def _package_hash(pkg: str) -> str:
    """sha256 over the ``*.py`` sources of package ``pkg`` (read every time: an edited file
    changes it at once)."""
    import importlib

    base = Path(importlib.import_module(pkg).__file__).resolve().parent
    files = sorted(base.rglob("*.py"))
    if not files:
        raise RuntimeError(f"codegen cache: no source files of {pkg} found to hash")
    h = hashlib.sha256()
    for f in files:
        h.update(f"{pkg}/{f.relative_to(base).as_posix()}".encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def build_key(inputs: dict) -> str:
    """The cache key of a build: hash of ``inputs`` + code + CasADi version + flags."""
    return toolchain.content_hash({
        "inputs": inputs, "code": source_hash(), "casadi": ca.__version__,
        "cflags": list(toolchain.CFLAGS), "sim_cflags": list(toolchain.sim_cflags()),
    })


def read_manifest(directory: Path) -> dict | None:
    """The manifest of a build directory, or None if absent/unreadable."""
    try:
        return json.loads((Path(directory) / "manifest.json").read_text())
    except (OSError, ValueError):
        return None


def is_current(directory: Path, key: str, required: tuple[str, ...] = ()) -> bool:
    """Whether ``directory`` holds a complete build with cache key ``key``."""
    man = read_manifest(directory)
    if not man or man.get("key") != key:
        return False
    return all((Path(directory) / r).exists() for r in required)


_THREAD_LOCKS: dict[str, threading.Lock] = {}
_THREAD_LOCKS_GUARD = threading.Lock()


@contextmanager
def build_lock(directory: Path) -> Iterator[None]:
    """Exclusive right to build ``directory``: a per-path thread lock plus an ``flock`` on
    ``.<name>.lock`` next to it (other processes, e.g. Dask workers), released on exit."""
    directory = Path(directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    path = directory.with_name(f".{directory.name}.lock")
    with _THREAD_LOCKS_GUARD:
        tlock = _THREAD_LOCKS.setdefault(str(path.resolve()), threading.Lock())
    with tlock, open(path, "a") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def atomic_build(directory: Path, key: str, build: Callable[[Path], dict]) -> dict:
    """Run ``build(tmpdir) -> manifest`` and move ``tmpdir`` to ``directory`` on success."""
    directory = Path(directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", dir=directory.parent))
    try:
        manifest = dict(build(tmp))
        manifest["key"] = key
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True))
        old = None
        if directory.exists():
            old = directory.with_name(f".{directory.name}.old.{os.getpid()}")
            directory.rename(old)
        tmp.rename(directory)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return manifest
    except BaseException:
        with suppress(OSError):
            shutil.rmtree(tmp)
        raise
