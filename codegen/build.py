"""Build (generate + compile, content-hash cached) the libraries of one controller.

For a symbolic controller and a plant structure, :func:`build_controller_library`
produces, in ``<out>/<kind>-<key12>/``::

    src/   vfa_status.h
           vfa_<kind>.h  vfa_<kind>_cg.c/.h  vfa_<kind>_api.c          controller unit
           vfa_cl_<kind>.h  vfa_cl_<kind>_cg.c/.h  vfa_cl_<kind>_driver.c
           vfa_cl_<kind>_layout.json                                   closed-loop unit
    obj/   *.o
    lib/   libvfa_<kind>.a   libvfa_<kind>_<key12>.so
    manifest.json  (cache key, sizes, instruction counts, hygiene result)

The key hashes the gain tables, the controller options, the compiled-in plant structure and
the generating source code (:mod:`vfa.codegen.cache`); a current build is reused as is. The
shared object's file name carries the key so a process can load a rebuilt library next to
an old one. Every library is checked with ``nm`` (:func:`vfa.codegen.toolchain.hygiene_violations`)
and the build fails on a violation.

Examples
--------
>>> lib = build_controller_library(ctrl, pm, "build/codegen")  # doctest: +SKIP
>>> lib.shared.name  # doctest: +SKIP
'libvfa_rd3_0123456789ab.so'
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from . import cache, toolchain
from .closed_loop import ClosedLoopModel, closed_loop
from .generate import ClosedLoopUnit, ControllerUnit, build_library, write_status_header
from .symbolic_controllers import SymbolicController
from .symbolic_plant import ENVELOPE_LIMITS

#: Builds kept per controller kind (older content-hash directories are deleted).
KEEP_BUILDS = 6


class CodegenError(RuntimeError):
    """Generated code failed a build or hygiene check."""


@dataclass(frozen=True)
class BuiltLibrary:
    """Paths and metadata of one built controller library."""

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
    def controller_prefix(self) -> str:
        """C prefix of the controller unit."""
        return self.manifest["controller_prefix"]

    @property
    def closed_loop_prefix(self) -> str:
        """C prefix of the closed-loop unit."""
        return self.manifest["closed_loop_prefix"]


def envelope_offset(cl: ClosedLoopModel) -> int:
    """Offset of the envelope limits in the run-parameter vector ``p``."""
    return cl.plant.param_layout.slice("env").start


def build_inputs(ctrl: SymbolicController, pm) -> dict:
    """Everything that determines the generated C of one library (hashed for the cache)."""
    return {"kind": ctrl.kind, "tables": ctrl.tables_hash, "options": ctrl.options,
            "structure": pm.structure(), "envelope_limits": list(ENVELOPE_LIMITS)}


def build_controller_library(ctrl: SymbolicController, pm, out: str | Path,
                             force: bool = False) -> BuiltLibrary:
    """Generate, compile and check the controller + closed-loop library (cached)."""
    key = cache.build_key(build_inputs(ctrl, pm))
    directory = Path(out) / f"{ctrl.kind}-{key[:12]}"
    with cache.build_lock(directory):  # one builder per key (threads and processes)
        if not force:
            current = _current(directory, ctrl.kind, key)
            if current is not None:
                return current
        return _build(ctrl, pm, Path(out), directory, key)


def _current(directory: Path, kind: str, key: str) -> BuiltLibrary | None:
    """The finished build of ``key`` in ``directory``, if there is one."""
    if cache.is_current(directory, key, ("lib",)):
        man = cache.read_manifest(directory)
        if (directory / "lib" / man["shared"]).exists():
            return BuiltLibrary(directory=directory, kind=kind, manifest=man)
    return None


def _build(ctrl: SymbolicController, pm, out: Path, directory: Path, key: str) -> BuiltLibrary:
    """Generate and compile into ``directory`` (caller holds the build lock)."""

    def build(tmp: Path) -> dict:
        src = tmp / "src"
        src.mkdir()
        write_status_header(src)
        cp, clp = f"vfa_{ctrl.kind}", f"vfa_cl_{ctrl.kind}"
        cu = ControllerUnit.from_rhs(cp, ctrl.kind, ctrl.rhs, ctrl.xc0, y_names=ctrl.y_names,
                                     z_names=ctrl.z_names, u_names=ctrl.u_names,
                                     tables_hash=ctrl.tables_hash)
        cl = closed_loop(pm, ctrl)
        clu = ClosedLoopUnit.from_rhs(clp, ctrl.kind, cl.rhs, cl.log, cl.env,
                                      envelope_offset(cl), cl.layout_json())
        sources = cu.write(src) + clu.write(src)
        name = f"vfa_{ctrl.kind}"
        libs = build_library(name, sources, src, tmp / "lib", tmp / "obj")
        shared = libs["shared"].with_name(f"lib{name}_{key[:12]}.so")
        libs["shared"].rename(shared)
        bad = []
        for lib in (libs["static"], shared):
            bad += toolchain.hygiene_violations(lib)
        if bad:
            raise CodegenError("generated library violates the embedded rules: " + "; ".join(bad))
        return {
            "kind": ctrl.kind, "controller_prefix": cp, "closed_loop_prefix": clp,
            "shared": shared.name, "static": libs["static"].name,
            "inputs": build_inputs(ctrl, pm), "controller_sizes": cu.sizes(),
            "closed_loop_sizes": clu.sizes(), "layout": cl.layout_json(),
            "n_instructions": {"controller": cu.n_instructions(),
                               "closed_loop": clu.n_instructions()},
            "sources": sorted(p.name for p in src.iterdir()),
            "hygiene": "clean",
        }

    man = cache.atomic_build(directory, key, build)
    prune(out, ctrl.kind, keep=directory)
    return BuiltLibrary(directory=directory, kind=ctrl.kind, manifest=man)


def prune(out: Path, kind: str, keep: Path, n_keep: int = KEEP_BUILDS) -> None:
    """Delete all but the ``n_keep`` most recent builds of ``kind`` (never ``keep``)."""
    import shutil

    olds = sorted((d for d in out.glob(f"{kind}-*") if d.is_dir() and d != keep),
                  key=lambda d: d.stat().st_mtime, reverse=True)
    for d in olds[max(n_keep - 1, 0):]:
        shutil.rmtree(d, ignore_errors=True)
