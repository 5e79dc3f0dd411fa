"""Run the cross-compiled flight controller on an emulated CPU (unicorn) and count its cost.

One idea: a recorded input sequence goes through ``*_ctrl_step`` on the target's
instruction set. :func:`build_harness` links a static executable (``zig cc -static``,
entry ``vfa_emu_start``: no C runtime start-up; freestanding - no C library - when the
objects reference only what :data:`FREESTANDING_C` defines, else musl) that calls the controller
once per recorded row and ``write``s ``u`` and the status code; :func:`run_emulated` loads
its ``PT_LOAD`` segments into unicorn (AArch64; the Cortex-M Thumb-2 code runs in
unicorn's ARM mode with thumb state on its ``max`` A-profile CPU with the VFP enabled -
the M-profile system model with its exception vectors is not needed, the step uses no
M-only instruction; x86-64), emulates the Linux system calls the program makes
(``write``, ``exit``, ``exit_group``), and returns the outputs, the instructions
executed per step (AArch64: 4-byte instructions; Thumb-2: 2- and 4-byte instructions
decoded from each basic block once; x86-64: not counted; the count between two ``write``
calls, i.e. one step plus the harness's input conversion) and the stack the step used
(measured: the stack is painted before the run, the lowest overwritten byte against the
stack pointer at the entry of ``*_ctrl_step``).

:func:`run_native` runs the x86-64 executable on this machine (the reference).

Examples
--------
>>> res = run_emulated(build_harness(rep, inputs, "build/emu"))  # doctest: +SKIP
>>> res.u.shape, res.instructions_per_step.mean()  # doctest: +SKIP
((1000, 2), 41873.2)
"""

from __future__ import annotations

import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import toolchain
from .c_templates import render
from .cross import TARGETS, zig_cc

try:  # extra "embedded" (make install): only run_emulated needs it
    import unicorn as U
    from unicorn import arm64_const as A64
    from unicorn import arm_const as ARM
    from unicorn import x86_const as X86
except ImportError:  # pragma: no cover - reported by run_emulated
    U = A64 = ARM = X86 = None
from .elf import ElfFile

__all__ = ["EmulatedRun", "build_harness", "run_emulated", "run_native", "HARNESS_C",
           "FREESTANDING_C"]

#: Program entry per architecture (top-level asm: stack aligned, then the C entry).
_START = {
    "aarch64": '__asm__(".globl vfa_emu_start\\nvfa_emu_start:\\n mov x29, #0\\n mov x30, #0\\n"\n'
               '        " bl vfa_emu_main\\n1: b 1b\\n");',
    "arm": '__asm__(".globl vfa_emu_start\\n.thumb_func\\nvfa_emu_start:\\n mov r0, sp\\n"\n'
           '        " bic r0, r0, #7\\n mov sp, r0\\n bl vfa_emu_main\\n1: b 1b\\n");',
    "x86-64": '__asm__(".globl vfa_emu_start\\nvfa_emu_start:\\n xor %rbp, %rbp\\n"\n'
              '        " and $-16, %rsp\\n call vfa_emu_main\\n hlt\\n");',
}

#: Linux system call of each architecture (number in x8 / r7 / rax).
_SYSCALL = {
    "aarch64": ("64", "93", 'register long r_n __asm__("x8") = n;\n'
                '  register long r_a __asm__("x0") = a;\n'
                '  register long r_b __asm__("x1") = b;\n'
                '  register long r_c __asm__("x2") = c;\n'
                '  __asm__ volatile("svc #0" : "+r"(r_a) : "r"(r_n), "r"(r_b), "r"(r_c)'
                ' : "memory");\n  return r_a;'),
    "arm": ("4", "1", 'register long r_n __asm__("r7") = n;\n'
            '  register long r_a __asm__("r0") = a;\n'
            '  register long r_b __asm__("r1") = b;\n'
            '  register long r_c __asm__("r2") = c;\n'
            '  __asm__ volatile("svc #0" : "+r"(r_a) : "r"(r_n), "r"(r_b), "r"(r_c)'
            ' : "memory");\n  return r_a;'),
    "x86-64": ("1", "60", 'long r;\n'
               '  __asm__ volatile("syscall" : "=a"(r) : "a"(n), "D"(a), "S"(b), "d"(c)'
               ' : "rcx", "r11", "memory");\n  return r;'),
}

HARNESS_C = """\
/* vfa_emu_main - run @P@_ctrl_step on the recorded inputs (casadi_real), write u and the
 * status (casadi_real). */
#include "@P@.h"
#include "vfa_emu_inputs.h"

static long vfa_sys(long n, long a, long b, long c) {
  @SYSCALL@
}

@START@

void vfa_emu_main(void);
void vfa_emu_main(void) {
  @P@_work wk;
  casadi_real xc[@P@_NXC], y[@P@_NY], z[@P@_NZ], s[1], u[@P@_NU];
  casadi_real out[@P@_NU + 1];
  long k;
  int i;
  @P@_init(xc);
  for (k = 0; k < VFA_EMU_N; ++k) {
    const casadi_real *in = vfa_emu_in + k * VFA_EMU_NIN;
    int rc;
    for (i = 0; i < @P@_NY; ++i) y[i] = in[i];
    for (i = 0; i < @P@_NZ; ++i) z[i] = in[@P@_NY + i];
    s[0] = in[@P@_NY + @P@_NZ];
    rc = @P@_ctrl_step(xc, y, z, s, (casadi_real)@H@, u, &wk);
    for (i = 0; i < @P@_NU; ++i) out[i] = u[i];
    out[@P@_NU] = (casadi_real)rc;
    vfa_sys(@SYS_WRITE@, 1, (long)out, (long)sizeof out);
  }
  vfa_sys(@SYS_EXIT@, 0, 0, 0);
}
"""


#: C of the few library functions a controller object may reference, for the freestanding
#: harness (no C library linked): IEEE fmax/fmin (musl's definitions: a NaN argument loses,
#: -0 < +0) and byte-wise memcpy/memset. sqrt, fabs and (with an FPv5 or AArch64/x86-64 FPU)
#: fmax/fmin are instructions at -O2 -fno-math-errno, so most builds reference none of these.
FREESTANDING_C: dict[str, str] = {
    "memcpy": "void *memcpy(void *restrict d, const void *restrict s, unsigned long n) {\n"
              "  unsigned char *a = d; const unsigned char *b = s;\n"
              "  while (n--) *a++ = *b++;\n  return d;\n}\n",
    "memset": "void *memset(void *d, int c, unsigned long n) {\n"
              "  unsigned char *a = d;\n  while (n--) *a++ = (unsigned char)c;\n"
              "  return d;\n}\n",
    **{f"{op}{suf}": (f"{t} {op}{suf}({t} x, {t} y) {{\n"
                      "  if (isnan(x)) return y;\n  if (isnan(y)) return x;\n"
                      f"  if (signbit(x) != signbit(y)) return signbit(x) ? {pick[0]} : "
                      f"{pick[1]};\n  return x < y ? {pick[2]} : {pick[3]};\n}}\n")
       for op, pick in (("fmax", "yxyx"), ("fmin", "xyxy"))
       for suf, t in (("", "double"), ("f", "float"))},
}


def _undefined(objects: Sequence[Path]) -> set[str]:
    """Symbols the objects reference and none of them defines."""
    syms = [s for o in objects for s in ElfFile.read(o).symbols() if s.name]
    return {s.name for s in syms if not s.defined} - {s.name for s in syms if s.defined}


def build_harness(report: dict, inputs: np.ndarray, out: str | Path, h: float) -> dict:
    """Link the static executable of a cross build (``report`` of
    :func:`~vfa.codegen.cross.cross_build`) that runs ``inputs`` (rows ``[y, zcmd,
    sched]``, rounded to the build's precision) with step ``h``; returns the report extended
    by ``executable`` and ``libc``.

    Freestanding (``libc = "none"``: ``-nostdlib``, the referenced functions of
    :data:`FREESTANDING_C` compiled in; links in a fraction of a second on a cold zig cache)
    when the objects reference nothing else; otherwise (e.g. ``exp`` of rd3's tuner groups,
    the soft-float double of the Cortex-M4) against musl (``libc = "musl"``: a cold zig
    cache builds musl for the target first, about a minute on 2 cores)."""
    tgt = TARGETS[report["target"]]
    inputs = np.ascontiguousarray(inputs, dtype=float)
    if inputs.ndim != 2 or not np.isfinite(inputs).all():
        raise ValueError("recorded inputs must be a finite (n_steps, n_in) array")
    d = Path(out) / f"emu-{tgt.name}-{report['precision']}"
    d.mkdir(parents=True, exist_ok=True)
    single = report["precision"] == "single"
    rows = inputs.astype(np.float32).astype(float) if single else inputs
    vals = ",\n".join(", ".join(float(v).hex() + ("f" if single else "") for v in row)
                       for row in rows)
    (d / "vfa_emu_inputs.h").write_text(
        f"#define VFA_EMU_N {inputs.shape[0]}L\n#define VFA_EMU_NIN {inputs.shape[1]}\n"
        f"static const casadi_real vfa_emu_in[{inputs.size}] = {{\n{vals}\n}};\n")
    sys_write, sys_exit, body = _SYSCALL[tgt.arch]
    (d / "harness.c").write_text(render(HARNESS_C, P=report["prefix"], SYSCALL=body,
                                        START=_START[tgt.arch], H=repr(float(h)),
                                        SYS_WRITE=sys_write, SYS_EXIT=sys_exit))
    cc = [*zig_cc(), "-target", tgt.triple, *tgt.cpu_flags, "-std=gnu99", "-O2",
          "-ffp-contract=off", "-fno-math-errno", "-fomit-frame-pointer"]
    harness_o = d / "harness.o"
    toolchain.run([*cc, f"-I{report['include']}", f"-I{d}", "-c", str(d / "harness.c"),
                   "-o", str(harness_o)])
    objects = [harness_o, *map(Path, report["objects"])]
    need = _undefined(objects)
    exe = d / "harness"
    link = [*cc, "-static", "-Wl,--entry=vfa_emu_start"]
    if need <= FREESTANDING_C.keys():
        sup = d / "freestanding.c"
        sup.write_text("#include <math.h>\n" + "".join(FREESTANDING_C[n] for n in sorted(need)))
        sup_o = d / "freestanding.o"
        toolchain.run([*cc, "-fno-builtin", "-c", str(sup), "-o", str(sup_o)])
        toolchain.run([*link, "-nostdlib", *map(str, objects), str(sup_o), "-o", str(exe)])
        libc = "none"
    else:
        toolchain.run([*link, *map(str, objects), "-lm", "-o", str(exe)])
        libc = "musl"
    return {**report, "executable": str(exe), "n_steps": int(inputs.shape[0]), "libc": libc,
            "undefined": sorted(need)}


@dataclass(frozen=True)
class EmulatedRun:
    """Outputs and cost of one emulated run."""

    u: np.ndarray
    status: np.ndarray
    instructions_per_step: np.ndarray | None
    stack_bytes: int | None


def _parse(raw: bytes, nu: int, precision: str) -> tuple[np.ndarray, np.ndarray]:
    rec = np.frombuffer(raw, dtype="<f4" if precision == "single" else "<f8")
    rec = rec.reshape(-1, nu + 1).astype(float)
    return rec[:, :nu].copy(), rec[:, nu].astype(int)


def run_native(harness: dict, nu: int) -> tuple[np.ndarray, np.ndarray]:
    """Run an x86-64 harness on this machine: ``(u, status)``."""
    if harness["target"] != "x86-64":
        raise ValueError(f"only the x86-64 harness runs natively, not {harness['target']}")
    proc = subprocess.run([harness["executable"]], capture_output=True, timeout=120)
    if proc.returncode != 0:
        raise toolchain.ToolchainError(f"harness exited with {proc.returncode}")
    return _parse(proc.stdout, nu, harness["precision"])


_STACK_TOP, _STACK_SIZE, _PAINT = 0x7F000000, 1 << 20, 0xA5


def _thumb_count(code: bytes) -> int:
    n, i = 0, 0
    while i + 1 < len(code):
        hw = code[i] | (code[i + 1] << 8)
        i += 4 if (hw >> 11) in (0x1D, 0x1E, 0x1F) else 2
        n += 1
    return n


def run_emulated(harness: dict, nu: int, max_instructions: int = 2_000_000_000
                 ) -> EmulatedRun:
    """Emulate the harness executable (module docstring)."""
    if U is None:
        raise toolchain.ToolchainError("emulated runs need the unicorn wheel (pip install "
                                       "unicorn; 'make install' installs it)")
    arch = TARGETS[harness["target"]].arch
    elf = ElfFile.read(harness["executable"])
    if arch == "aarch64":
        uc = U.Uc(U.UC_ARCH_ARM64, U.UC_MODE_ARM)
        sp_reg = A64.UC_ARM64_REG_SP
    elif arch == "arm":
        uc = U.Uc(U.UC_ARCH_ARM, U.UC_MODE_THUMB)
        # the "max" A-profile CPU: the Cortex-M7's FPv5 has the ARMv8 instructions
        # (vmaxnm, vrint...) that unicorn's ARMv7 models (cortex-a15) reject
        uc.ctl_set_cpu_model(ARM.UC_CPU_ARM_MAX)
        sp_reg = ARM.UC_ARM_REG_SP
        uc.reg_write(ARM.UC_ARM_REG_C1_C0_2, uc.reg_read(ARM.UC_ARM_REG_C1_C0_2) | (0xF << 20))
        uc.reg_write(ARM.UC_ARM_REG_FPEXC, 0x40000000)
    else:
        uc = U.Uc(U.UC_ARCH_X86, U.UC_MODE_64)
        sp_reg = X86.UC_X86_REG_RSP
    page = 0x1000
    spans: list[list[int]] = []
    for seg in elf.segments:
        lo, hi = seg.vaddr & ~(page - 1), (seg.vaddr + seg.memsz + page - 1) & ~(page - 1)
        if spans and lo <= spans[-1][1]:
            spans[-1][1] = max(spans[-1][1], hi)
        else:
            spans.append([lo, hi])
    for lo, hi in spans:
        uc.mem_map(lo, hi - lo)
    for seg in elf.segments:
        uc.mem_write(seg.vaddr, elf.data[seg.offset:seg.offset + seg.filesz])
    base = _STACK_TOP - _STACK_SIZE
    uc.mem_map(base, _STACK_SIZE)
    uc.mem_write(base, bytes([_PAINT]) * _STACK_SIZE)
    uc.reg_write(sp_reg, _STACK_TOP - 256)

    out = bytearray()
    marks: list[int] = []
    count = [0]
    sizes: dict[int, int] = {}
    sp_entry: list[int] = []

    def on_block(uc_, addr, size, _):
        n = sizes.get(addr)
        if n is None:
            n = size // 4 if arch == "aarch64" else _thumb_count(bytes(uc_.mem_read(addr, size)))
            sizes[addr] = n
        count[0] += n

    def syscall(nr, a, b, c):
        if nr in ((64,), (4,), (1,))[("aarch64", "arm", "x86-64").index(arch)]:
            out.extend(uc.mem_read(b, c))
            marks.append(count[0])
            return c
        if nr in {"aarch64": (93, 94), "arm": (1, 248), "x86-64": (60, 231)}[arch]:
            uc.emu_stop()
            return 0
        raise toolchain.ToolchainError(f"emulated program made the unexpected system call {nr}")

    if arch == "aarch64":
        def on_intr(uc_, intno, _):
            r = [uc_.reg_read(getattr(A64, f"UC_ARM64_REG_X{i}")) for i in (8, 0, 1, 2)]
            uc_.reg_write(A64.UC_ARM64_REG_X0, syscall(*r))
        uc.hook_add(U.UC_HOOK_INTR, on_intr)
    elif arch == "arm":
        def on_intr(uc_, intno, _):
            r = [uc_.reg_read(getattr(ARM, f"UC_ARM_REG_R{i}")) for i in (7, 0, 1, 2)]
            uc_.reg_write(ARM.UC_ARM_REG_R0, syscall(*r))
        uc.hook_add(U.UC_HOOK_INTR, on_intr)
    else:
        def on_syscall(uc_, _):
            r = [uc_.reg_read(getattr(X86, f"UC_X86_REG_{n}")) for n in ("RAX", "RDI", "RSI",
                                                                        "RDX")]
            uc_.reg_write(X86.UC_X86_REG_RAX, syscall(*r))
        uc.hook_add(U.UC_HOOK_INSN, on_syscall, None, 1, 0, X86.UC_X86_INS_SYSCALL)
    if arch != "x86-64":
        uc.hook_add(U.UC_HOOK_BLOCK, on_block)
    entry_sym = next((s for s in elf.symbols() if s.name == f"{harness['prefix']}_ctrl_step"),
                     None)
    if entry_sym is not None:
        addr = entry_sym.value & ~1
        uc.hook_add(U.UC_HOOK_CODE, lambda uc_, a, s, _: sp_entry.append(uc_.reg_read(sp_reg))
                    if not sp_entry else None, None, addr, addr)
    start = elf.entry | (1 if arch == "arm" else 0)
    uc.emu_start(start, 0, count=max_instructions if arch == "x86-64" else 0)
    u, status = _parse(bytes(out), nu, harness["precision"])
    per_step = np.diff(np.array(marks)) if arch != "x86-64" and len(marks) > 1 else None
    stack = None
    if sp_entry:
        painted = bytes(uc.mem_read(base, _STACK_SIZE))
        lowest = next(i for i, b in enumerate(painted) if b != _PAINT)
        stack = int(sp_entry[0] - (base + lowest))
    return EmulatedRun(u=u, status=status, instructions_per_step=per_step,
                       stack_bytes=stack)
