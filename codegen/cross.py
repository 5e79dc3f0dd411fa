"""Cross-compile the flight controller for a flight processor with ``zig cc`` and report it.

One idea: ``cross_build(law, "cortex-m7", DIR)`` compiles the controller unit
(:class:`vfa.codegen.generate.ControllerUnit`: the held-input step, the embedding API)
with the clang of the ``ziglang`` wheel (no system cross toolchain) and reads the objects
back (:mod:`vfa.codegen.elf`, no host tool that must know the target):
``.text/.rodata/.data/.bss`` bytes, the worst-case stack of one
``*_ctrl_step`` call (the frames of ``-fstack-usage`` summed along the deepest call chain of
the objects' relocations; libm and compiler-runtime callees are listed, their frames are
measured by the emulator, :mod:`vfa.codegen.emulate`), heap calls (undefined references to
an allocator) and mutable statics (any symbol or byte in a writable section).

Targets (:data:`TARGETS`): ``cortex-m7`` (Thumb-2 with the FPv5-D16 double-precision FPU,
``-mcpu=cortex_m7+fp_armv8d16``: zig's plain ``cortex_m7`` has no FPU), ``cortex-m4``
(Thumb-2, FPv4-SP single-precision FPU, ``+vfp4d16sp``: double arithmetic runs in the
compiler runtime's soft-float ``__aeabi_d*``), ``aarch64`` and ``x86-64`` (musl libm;
``x86-64`` is the reference the others are compared with).

Examples
--------
>>> TARGETS["cortex-m7"].triple, TARGETS["cortex-m7"].cpu_flags[0]
('thumb-linux-musleabihf', '-mcpu=cortex_m7+fp_armv8d16')
>>> cross_build(law, "aarch64", "build/cross")  # doctest: +SKIP
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from vfa.controller.runtime import Law
from vfa.model.sxlock import SX_LOCK

from . import toolchain
from .elf import SHF_ALLOC, SHF_WRITE, STT_FUNC, ElfFile
from .generate import ControllerUnit, write_status_header
from .precision import check_precision, check_single_law

__all__ = ["Target", "TARGETS", "CROSS_CFLAGS", "zig_cc", "cross_build", "object_report",
           "stack_bound", "flight_prefix"]


@dataclass(frozen=True)
class Target:
    """A flight processor: zig target triple, CPU flags, unicorn architecture."""

    name: str
    triple: str
    cpu_flags: tuple[str, ...]
    arch: str


TARGETS: dict[str, Target] = {
    "cortex-m7": Target("cortex-m7", "thumb-linux-musleabihf",
                        ("-mcpu=cortex_m7+fp_armv8d16", "-fno-unwind-tables"), "arm"),
    "cortex-m4": Target("cortex-m4", "thumb-linux-musleabihf",
                        ("-mcpu=cortex_m4+vfp4d16sp", "-fno-unwind-tables"), "arm"),
    "aarch64": Target("aarch64", "aarch64-linux-musl", (), "aarch64"),
    "x86-64": Target("x86-64", "x86_64-linux-musl", (), "x86-64"),
}

#: Flags of every cross-compiled translation unit (as the host build: C99, warnings are
#: errors, no FMA contraction, no errno from libm).
CROSS_CFLAGS: tuple[str, ...] = ("-std=c99", "-pedantic", "-Wall", "-Wextra",
                                 "-Wno-unused-parameter", "-Werror", "-O2",
                                 "-ffp-contract=off", "-fno-math-errno")


def zig_cc() -> list[str]:
    """The command of the ``ziglang`` wheel's C compiler."""
    if importlib.util.find_spec("ziglang") is None:
        raise toolchain.ToolchainError("--target builds need the ziglang wheel (pip install "
                                       "ziglang; 'make install' installs it)")
    return [sys.executable, "-m", "ziglang", "cc"]


def flight_prefix(law: Law, precision: str) -> str:
    """C prefix of the flight controller (``vfa_<kind>``, ``vfa_<kind>_single``)."""
    return f"vfa_{law.kind}" + ("_single" if precision == "single" else "")


def target_of(name: str) -> Target:
    """The :class:`Target` called ``name`` (a ``ValueError`` naming the choices)."""
    if name not in TARGETS:
        raise ValueError(f"unknown target {name!r}; choose from {sorted(TARGETS)}")
    return TARGETS[name]


def compile_for(target: Target, sources: Sequence[Path], obj_dir: Path,
                include: Path) -> list[Path]:
    """Compile ``sources`` for ``target`` into ``obj_dir`` (objects + ``.su`` files)."""
    obj_dir.mkdir(parents=True, exist_ok=True)
    objs = []
    for src in sources:
        obj = obj_dir / (src.stem + ".o")
        toolchain.run([*zig_cc(), "-target", target.triple, *target.cpu_flags,
                       *CROSS_CFLAGS, f"-I{include}", "-Xclang", "-stack-usage-file",
                       "-Xclang", str(obj.with_suffix(".su")), "-c", str(src), "-o",
                       str(obj)])
        objs.append(obj)
    return objs


def _frames(su_files: Sequence[Path]) -> dict[str, int]:
    out: dict[str, int] = {}
    for su in su_files:
        for line in su.read_text().splitlines():
            parts = line.split("\t")
            if len(parts) >= 2:
                name = parts[0].rsplit(":", 1)[-1]
                out[name] = max(out.get(name, 0), int(parts[1]))
    return out


def _call_graph(elves: Sequence[ElfFile]) -> dict[str, set[str]]:
    """Caller -> callees from the relocations, plus (an over-approximation) every function
    of an object -> every local function of that object: a call to a local function may be
    resolved by the assembler without a relocation (Thumb ``bl`` within a section)."""
    graph: dict[str, set[str]] = {}
    for e in elves:
        funcs = [s for s in e.symbols() if s.type == STT_FUNC and s.defined]
        local = {f.name for f in funcs if f.bind == 0}
        for f in funcs:
            graph.setdefault(f.name, set()).update(local - {f.name})
        for sec, off, name in e.relocations():
            for f in funcs:
                if e.sections[f.shndx].name == sec and f.value <= off < f.value + max(f.size, 1):
                    graph.setdefault(f.name, set()).add(name)
    return graph


def stack_bound(entry: str, frames: dict[str, int], graph: dict[str, set[str]]
                ) -> tuple[int, list[str], list[str]]:
    """Deepest stack from ``entry``: (bytes, chain, external callees not counted)."""
    external: set[str] = set()

    def deepest(f: str, seen: frozenset[str]) -> tuple[int, list[str]]:
        best, chain = 0, []
        for g in sorted(graph.get(f, ())):
            if g in seen:  # the generated code does not recurse: an over-approximated edge
                continue
            if g not in frames:
                if g in graph or g.startswith("."):
                    continue
                external.add(g)
                continue
            d, c = deepest(g, seen | {g})
            if d > best:
                best, chain = d, c
        return frames.get(f, 0) + best, [f, *chain]

    total, chain = deepest(entry, frozenset({entry}))
    return total, chain, sorted(external)


def object_report(objects: Sequence[Path], entry: str) -> dict:
    """Sizes, stack bound, heap calls and mutable statics of ``objects`` (module doc)."""
    elves = [ElfFile.read(o) for o in objects]
    sizes = {k: sum(e.section_size(k) for e in elves)
             for k in (".text", ".rodata", ".data", ".bss")}
    undefined = sorted({s.name for e in elves for s in e.symbols()
                        if not s.defined and s.name})
    heap = sorted(set(undefined) & toolchain.ALLOCATORS)
    mutable = sorted({f"{s.name} ({e.sections[s.shndx].name})" for e in elves
                      for s in e.symbols()
                      if s.defined and s.shndx < len(e.sections) and s.name
                      and e.sections[s.shndx].flags & SHF_WRITE
                      and e.sections[s.shndx].flags & SHF_ALLOC})
    writable = sum(sec.size for e in elves for sec in e.sections
                   if sec.flags & SHF_WRITE and sec.flags & SHF_ALLOC)
    frames = _frames([o.with_suffix(".su") for o in objects])
    bound, chain, ext = stack_bound(entry, frames, _call_graph(elves))
    return {"machine": elves[0].machine, "bytes": sizes, "writable_bytes": writable,
            "stack_bytes": bound, "stack_chain": chain, "external_calls": ext,
            "heap_calls": heap, "mutable_statics": mutable,
            "clean": not heap and not mutable and writable == 0}


def cross_build(law: Law, target: str, out: str | Path, precision: str = "double",
                allow_unvalidated: bool = False) -> dict:
    """Write the flight controller's sources to ``out/src``, compile them for ``target``
    into ``out/<target>-<precision>/`` and return the report (:func:`object_report`);
    single precision of rd3 only with ``allow_unvalidated``
    (:func:`~vfa.codegen.precision.check_single_law`)."""
    tgt = target_of(target)
    check_precision(precision)
    check_single_law(law, precision, allow_unvalidated)
    out = Path(out)
    prefix = flight_prefix(law, precision)
    src = out / f"src-{precision}"
    src.mkdir(parents=True, exist_ok=True)
    write_status_header(src)
    with SX_LOCK:
        sources = ControllerUnit.from_law(prefix, law, precision).write(src)
    objs = compile_for(tgt, sources, out / f"{tgt.name}-{precision}", src)
    rep = object_report(objs, f"{prefix}_ctrl_step")
    rep.update(target=tgt.name, triple=tgt.triple, cpu_flags=list(tgt.cpu_flags),
               precision=precision, prefix=prefix, objects=[str(o) for o in objs],
               include=str(src))
    return rep
