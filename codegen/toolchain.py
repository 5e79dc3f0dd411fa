"""The C toolchain: compile generated sources with the system gcc, inspect the results.

One idea: turn a directory of C sources into object files, a static archive, a shared
library and (optionally) an executable, with the flags every generated library is held to
(C99, ``-O2``, ``-fPIC``, ``-Wall -pedantic`` clean), and read back the symbol table so the
embedded-hygiene rules (no allocator, no mutable static data) can be checked with ``nm``.

Shared objects are linked with ``-nostartfiles``: the C runtime start files only add the
``completed.0`` / ``__TMC_END__`` / ``__dso_handle`` bookkeeping (``.bss``/``.data``) that a
library without constructors does not need. What remains in ``nm`` output of a ``.so`` as
``d`` are the two symbols the linker itself synthesises for every shared object
(``_DYNAMIC``, ``_GLOBAL_OFFSET_TABLE_``, see :data:`LINKER_SYMBOLS`); the object files and
the static archive have none.

Examples
--------
>>> cc = find_compiler()  # doctest: +SKIP
>>> compile_objects(["a.c"], "build/x")  # doctest: +SKIP
"""

from __future__ import annotations

import functools
import hashlib
import json
import platform
import shutil
import subprocess
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from vfa.model.lazy_import import lazy_module

_futures = lazy_module("concurrent.futures")  # imported on first use (vfa.model.lazy_import)

#: Flags every generated translation unit is compiled with (warnings are errors).
#: ``-fvect-cost-model=dynamic``: gcc 12's ``-O2`` vectorizes only loops that need no
#: run-time alias check or epilogue ("very-cheap"), which leaves out every loop of CasADi's
#: looped products (:mod:`vfa.controller.runtime.products`, length 82 at 700 plant states):
#: an 82 x 82 product 3.2 -> 1.6 us, the 700-state closed loop 1.39x faster; no
#: reassociation, so results are bitwise the same.
#: ``-fno-semantic-interposition``: CasADi emits its helpers (``casadi_sq``, ``casadi_fmax``,
#: ...) as external functions; with ``-fPIC`` gcc must assume a shared-library user could
#: interpose them and calls each one (211 helper calls per rd3 closed-loop step, every
#: vector register spilled around each) instead of inlining ``x*x``; with the flag they are
#: inlined (62 remain as direct libm ``fmax``/``fmin`` calls): the fig6-1b loops 11-21 %
#: faster (rd3 6.63 -> 5.92 us per step), bitwise the same results.
CFLAGS: tuple[str, ...] = (
    "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Wno-unused-parameter", "-Werror",
    "-O2", "-fvect-cost-model=dynamic", "-fPIC", "-fno-semantic-interposition",
    "-fno-math-errno", "-ffp-contract=off",
)
#: ``-march`` level added to simulation builds when the running CPU has all of its features
#: (measured on Zen 3: the rd3 closed-loop step 28 % faster, bitwise the same results, since
#: ``-ffp-contract=off`` keeps FMA contraction out).
SIM_MARCH = "x86-64-v3"
#: The CPU flags (``/proc/cpuinfo``) that ``-march=x86-64-v3`` may use.
X86_64_V3_FLAGS: frozenset[str] = frozenset(
    {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "movbe", "xsave", "abm", "sse4_1",
     "sse4_2", "ssse3", "popcnt", "cx16"})
#: Parallel compiler processes (the project machines have 2 cores).
JOBS = 2
#: Symbols the static linker synthesises in every shared object (nm type ``d``).
LINKER_SYMBOLS: frozenset[str] = frozenset({"_DYNAMIC", "_GLOBAL_OFFSET_TABLE_"})
#: Allocator entry points that must not be referenced by any library.
ALLOCATORS: frozenset[str] = frozenset(
    {"malloc", "calloc", "realloc", "free", "aligned_alloc", "posix_memalign", "memalign",
     "valloc", "pvalloc", "strdup", "strndup", "alloca", "__libc_malloc", "sbrk", "brk",
     "mmap"}
)
#: nm symbol types that denote mutable static storage (.data, .bss, common, small data).
MUTABLE_TYPES: frozenset[str] = frozenset("DdBbCGgSs")


class ToolchainError(RuntimeError):
    """The C compiler is missing or rejected a generated source."""


@dataclass(frozen=True)
class Symbol:
    """One ``nm`` line: symbol name and its type letter (``U`` = undefined)."""

    name: str
    kind: str


def find_compiler() -> str:
    """Return the path of the system ``gcc``.

    Raises
    ------
    ToolchainError
        If no ``gcc`` is on ``PATH``.
    """
    cc = shutil.which("gcc")
    if cc is None:
        raise ToolchainError("codegen needs the system C compiler 'gcc' on PATH (not found)")
    return cc


def _cpu_flags() -> frozenset[str]:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


@functools.cache
def sim_cflags() -> tuple[str, ...]:
    """Extra flags of the simulation (closed-loop) libraries built on this machine.

    ``("-march=x86-64-v3",)`` when this is an x86-64 Linux machine whose CPU reports every
    feature of that level (``/proc/cpuinfo``, read once; no process is started), ``()``
    anywhere else. The libraries are built where they run (the cache key includes these
    flags, so a build directory copied to an older CPU is rebuilt there, not loaded); a
    compiler that rejects the flag builds without it (``vfa.codegen.build``); the embedding
    library of ``vfa codegen --design`` never gets them (portable to any x86-64).

    Examples
    --------
    >>> sim_cflags() in ((), ("-march=x86-64-v3",))
    True
    """
    if platform.machine() not in ("x86_64", "AMD64") or not X86_64_V3_FLAGS <= _cpu_flags():
        return ()
    return (f"-march={SIM_MARCH}",)


def run(cmd: Sequence[str], cwd: Path | None = None) -> str:
    """Run a toolchain command, return stdout; raise :class:`ToolchainError` on failure."""
    proc = subprocess.run(list(cmd), cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-20:]
        raise ToolchainError(f"command failed: {' '.join(cmd)}: " + " | ".join(tail))
    return proc.stdout


def compile_objects(sources: Iterable[Path], out_dir: Path,
                    include_dirs: Iterable[Path] = (), extra: Sequence[str] = ()) -> list[Path]:
    """Compile each C source into ``out_dir/<stem>.o`` with :data:`CFLAGS`."""
    cc = find_compiler()
    incs = [f"-I{d}" for d in include_dirs]
    jobs = [([cc, *CFLAGS, *extra, *incs, "-c", str(src), "-o",
              str(out_dir / (Path(src).stem + ".o"))], out_dir / (Path(src).stem + ".o"))
            for src in sources]
    # largest sources first, at most JOBS compilers at a time
    jobs.sort(key=lambda j: -Path(j[0][-3]).stat().st_size)
    with _futures.ThreadPoolExecutor(max_workers=JOBS) as pool:
        list(pool.map(lambda j: run(j[0]), jobs))
    return [obj for _, obj in jobs]


def link_shared(objects: Sequence[Path], out: Path) -> Path:
    """Link objects into a shared library (no start files, libm only)."""
    run([find_compiler(), "-shared", "-nostartfiles", "-O2", "-fPIC",
         *map(str, objects), "-o", str(out), "-lm"])
    return out


def archive(objects: Sequence[Path], out: Path) -> Path:
    """Pack objects into a static archive ``lib*.a`` for embedding."""
    ar = shutil.which("ar")
    if ar is None:
        raise ToolchainError("codegen needs 'ar' (binutils) on PATH to build static archives")
    if out.exists():
        out.unlink()
    run([ar, "rcs", str(out), *map(str, objects)])
    return out


def link_executable(sources: Sequence[Path], archives: Sequence[Path], out: Path,
                    include_dirs: Iterable[Path] = ()) -> Path:
    """Compile and link a standalone C program against static archives."""
    incs = [f"-I{d}" for d in include_dirs]
    run([find_compiler(), *CFLAGS, *incs, *map(str, sources), *map(str, archives),
         "-o", str(out), "-lm"])
    return out


def symbols(path: Path, dynamic: bool = False) -> list[Symbol]:
    """Return the symbol table of an object, archive or shared library (``nm``)."""
    nm = shutil.which("nm")
    if nm is None:
        raise ToolchainError("hygiene checks need 'nm' (binutils) on PATH")
    args = [nm, "-D"] if dynamic else [nm]
    out = run([*args, str(path)])
    syms = []
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and len(parts[-2]) == 1:
            name = parts[-1].split("@")[0]
            syms.append(Symbol(name=name, kind=parts[-2]))
    return syms


def section_sizes(path: Path) -> dict[str, int]:
    """Section name -> size in bytes (``size -A``) of a shared object or executable."""
    tool = shutil.which("size")
    if tool is None:
        raise ToolchainError("hygiene checks need 'size' (binutils) on PATH")
    out = {}
    for line in run([tool, "-A", str(path)]).splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            out[parts[0]] = out.get(parts[0], 0) + int(parts[1])
    return out


#: Sections that hold mutable program data.
MUTABLE_SECTIONS: tuple[str, ...] = (".data", ".bss", ".tbss", ".tdata", ".sdata", ".sbss")


def hygiene_violations(path: Path) -> list[str]:
    """List the embedded-hygiene violations of a library (empty list = clean).

    A violation is any reference to an allocator (:data:`ALLOCATORS`), any symbol of a
    mutable-storage type (:data:`MUTABLE_TYPES`) other than :data:`LINKER_SYMBOLS`, and for
    a shared object any non-empty ``.data``/``.bss`` section (:data:`MUTABLE_SECTIONS`).
    """
    bad = []
    for sym in symbols(path):
        if sym.name in ALLOCATORS:
            bad.append(f"{path.name}: allocator symbol {sym.name} ({sym.kind})")
        elif sym.kind in MUTABLE_TYPES and sym.name not in LINKER_SYMBOLS:
            bad.append(f"{path.name}: mutable static data {sym.name} ({sym.kind})")
    if path.suffix == ".so":
        for sec, size in section_sizes(path).items():
            if sec in MUTABLE_SECTIONS and size > 0:
                bad.append(f"{path.name}: {size} bytes in mutable section {sec}")
    return bad


def content_hash(payload: object) -> str:
    """sha256 of the canonical JSON of ``payload`` (sorted keys, no whitespace)."""
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()
