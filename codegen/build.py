"""Build (generate + compile, content-hash cached) the C library of a law, optionally with the
simulator's closed loop around it.

:func:`build_library` turns a :class:`~vfa.controller.runtime.Law` (and, for the compiled
simulator backend, the closed-loop Functions of ``vfa.sim.loop.closed_loop``, handed over as a
:class:`LoopFunctions`) into ``<out>/<name>-<key12>/``::

    src/   vfa_status.h
           vfa_<kind>.h  vfa_<kind>_cg.c/.h  vfa_<kind>_api.c          controller unit
           vfa_cl_<kind>.h  vfa_cl_<kind>_cg.c/.h  vfa_cl_<kind>_driver.c
           vfa_cl_<kind>_layout.json                                   closed-loop unit
    obj/   *.o
    lib/   libvfa_<kind>.a   libvfa_<kind>_<key12>.so
    manifest.json  (cache key, sizes, instruction counts, hygiene result)

The key hashes the serialized CasADi Functions (so any change of a law, a plant part or the
integration scheme rebuilds), the initial state and signal names, the generating source
(:mod:`vfa.codegen.cache`), the CasADi version and the compiler flags; a current build is
reused. The shared object's name carries the key, so a process can load a rebuilt library
next to an old one. Every library is checked with ``nm`` (no allocator, no mutable static
data) and the build fails on a violation. This module knows nothing about aircraft or
scenarios: it compiles Functions.

Examples
--------
>>> lib = build_library("rd3", law, loop, "build/codegen")  # doctest: +SKIP
>>> lib.shared.name  # doctest: +SKIP
'libvfa_rd3_0123456789ab.so'
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from vfa.controller.runtime import Law
from vfa.model.sxlock import SX_LOCK

from . import cache, toolchain
from .generate import (
    ClosedLoopUnit,
    ControllerUnit,
    LoopFunctions,
    build_library_files,
    write_status_header,
)
from .precision import check_precision

__all__ = ["BuiltLibrary", "LoopFunctions", "CodegenError", "build_library", "KEEP_BUILDS"]

#: Builds kept per library name (older content-hash directories are deleted) ...
KEEP_BUILDS = 6
#: ... unless they were used within this many seconds.
KEEP_SECONDS = 24 * 3600.0


class CodegenError(RuntimeError):
    """Generated code failed a build or hygiene check."""


@dataclass(frozen=True)
class BuiltLibrary:
    """Paths and metadata of one built library."""

    directory: Path
    kind: str
    manifest: dict

    @property
    def shared(self) -> Path:
        """The shared object (for ctypes)."""
        return self.directory / "lib" / self.manifest["shared"]

    @property
    def static(self) -> Path:
        """The static archive (for embedding)."""
        return self.directory / "lib" / self.manifest["static"]

    @property
    def include(self) -> Path:
        """Directory holding the headers."""
        return self.directory / "src"

    @property
    def controller_prefix(self) -> str | None:
        """C prefix of the controller unit (None: a closed loop with run-time gains)."""
        return self.manifest["controller_prefix"]

    @property
    def closed_loop_prefix(self) -> str:
        """C prefix of the closed-loop unit (None for a controller-only library)."""
        return self.manifest.get("closed_loop_prefix")

    @property
    def key(self) -> str:
        """The content-hash cache key."""
        return self.manifest["key"]


def _runtime_gains(law: Law, loop: LoopFunctions | None) -> bool:
    """A closed-loop library of a law with run-time gains: built per law structure, with no
    controller unit (whose C API has no gains input; a controller-only library of such a
    law compiles its ``rhs``, the gains as constants)."""
    return loop is not None and law.rhs_of_gains is not None


def build_inputs(law: Law, loop: LoopFunctions | None, precision: str = "double") -> dict:
    """Everything that determines the generated C of one library (hashed for the cache; a
    closed loop around a law with run-time gains: the law's structure, not its gains)."""
    gains = _runtime_gains(law, loop)
    inputs = {"kind": law.kind, "law": law.structure_digest if gains else law.digest,
              "xc0": law.xc0.tolist(), "names": [law.y_names, law.z_names, law.u_names],
              "schedule": "run-time gains" if gains else law.schedule_hash,
              "options": dict(law.options)}
    if precision != "double":
        inputs["precision"] = precision
    if loop is not None:
        inputs["loop"] = {k: loop.digest_of(k) for k in ("step", "rhs", "log", "env")}
        inputs["env_offsets"] = list(loop.env_offsets)
    return inputs


def build_library(name: str, law: Law, loop: LoopFunctions | None, out: str | Path,
                  force: bool = False, build: bool = True, precision: str = "double"
                  ) -> BuiltLibrary:
    """Generate, compile and check the library of ``law`` (+ ``loop``), cached by content.

    Parameters
    ----------
    name : str
        Library name (the directory ``<name>-<key12>``, the C prefixes ``vfa_<name>``).
    law : Law
    loop : LoopFunctions or None
        The closed loop around the law (None: a controller-only library for embedding).
    out : path
        Build directory.
    force : bool
        Rebuild even when a current build exists.
    build : bool
        Compile when no current build exists (False: raise :class:`CodegenError`; e.g. the
        workers of a campaign, which only load what the parent built).
    precision : {"double", "single"}
        ``casadi_real`` of the controller unit (single: controller-only libraries).
    """
    check_precision(precision)
    if precision != "double" and loop is not None:
        raise ValueError("a single-precision library is controller-only (loop=None): the "
                         "closed loop's plant is simulated in double")
    inputs = build_inputs(law, loop, precision)
    key = cache.build_key(inputs)
    directory = Path(out) / f"{name}-{key[:12]}"
    with cache.build_lock(directory):  # one builder per key (threads and processes)
        if not force:
            current = _current(directory, law.kind, key)
            if current is not None:
                return current
        if not build:
            raise CodegenError(f"no current build of {name} in {out} (key {key[:12]}): the law, "
                               "the plant or the code generator changed since it was built")
        man = cache.atomic_build(directory, key,
                                 lambda tmp: _build(tmp, name, law, loop, inputs, key,
                                                    precision))
    prune(Path(out), name, keep=directory)
    return BuiltLibrary(directory=directory, kind=law.kind, manifest=man)


def _current(directory: Path, kind: str, key: str) -> BuiltLibrary | None:
    """The finished build of ``key`` in ``directory``, if there is one (its use is recorded
    in the directory's modification time, which :func:`prune` reads)."""
    if cache.is_current(directory, key, ("lib",)):
        man = cache.read_manifest(directory)
        if (directory / "lib" / man["shared"]).exists():
            os.utime(directory)
            return BuiltLibrary(directory=directory, kind=kind, manifest=man)
    return None


def _build(tmp: Path, name: str, law: Law, loop: LoopFunctions | None, inputs: dict,
           key: str, precision: str = "double") -> dict:
    """Generate and compile into ``tmp`` (caller holds the build lock); the manifest."""
    src = tmp / "src"
    src.mkdir()
    write_status_header(src)
    cp, clp = f"vfa_{name}", f"vfa_cl_{name}"
    clu = cu = None
    sources: list[Path] = []
    with SX_LOCK:  # the expression graphs are copied and code-generated here
        if not _runtime_gains(law, loop):
            cu = ControllerUnit.from_law(cp, law, precision)
            sources += cu.write(src)
        if loop is not None:
            clu = ClosedLoopUnit.from_functions(clp, law.kind, loop)
            sources += clu.write(src)
    extra = toolchain.sim_cflags() if loop is not None else ()
    try:
        libs = build_library_files(f"vfa_{name}", sources, src, tmp / "lib", tmp / "obj", extra)
    except toolchain.ToolchainError:
        if not extra:
            raise
        # a compiler without -march=x86-64-v3 (gcc < 11): the portable flags, same results
        shutil.rmtree(tmp / "obj", ignore_errors=True)
        libs = build_library_files(f"vfa_{name}", sources, src, tmp / "lib", tmp / "obj")
    shared = libs["shared"].with_name(f"libvfa_{name}_{key[:12]}.so")
    libs["shared"].rename(shared)
    bad = [v for lib in (libs["static"], shared) for v in toolchain.hygiene_violations(lib)]
    if bad:
        raise CodegenError("generated library violates the embedded rules: " + "; ".join(bad))
    man = {"kind": law.kind, "name": name, "controller_prefix": cp if cu else None,
           "shared": shared.name, "static": libs["static"].name, "inputs": inputs,
           "controller_sizes": cu.sizes() if cu else None,
           "n_instructions": {"controller": cu.n_instructions()} if cu else {},
           "sources": sorted(p.name for p in src.iterdir()), "hygiene": "clean"}
    if clu is not None:
        man.update(closed_loop_prefix=clp, closed_loop_sizes=clu.sizes(), layout=loop.layout)
        man["n_instructions"]["closed_loop"] = clu.n_instructions()
    return man


def prune(out: Path, name: str, keep: Path, n_keep: int = KEEP_BUILDS,
          min_age_s: float = KEEP_SECONDS) -> None:
    """Delete the builds of ``name`` beyond the ``n_keep`` most recently used that were not
    used for ``min_age_s`` (never ``keep``; another process may still be using a recent one)."""
    olds = sorted((d for d in out.glob(f"{name}-*") if d.is_dir() and d != keep),
                  key=lambda d: d.stat().st_mtime, reverse=True)
    now = time.time()
    for d in olds[max(n_keep - 1, 0):]:
        if now - d.stat().st_mtime < min_age_s:
            continue
        shutil.rmtree(d, ignore_errors=True)
        d.with_name(f".{d.name}.lock").unlink(missing_ok=True)
