"""The lane-batched closed-loop run: ``lanes`` runs of one closed loop advanced per call.

:func:`emit_batched_run` writes, around the lane-batched ``step``, ``env`` and ``log`` of a
closed loop (:mod:`vfa.codegen.batched`: every lane the scalar Function's operations in its
order), the loop of the single-run C driver (``c_templates.CLOSED_LOOP_DRIVER_C``) for every
lane at once. Before step ``k`` of a lane its envelope quantities are checked against the
limits in its ``p``; then all lanes take one RK4 step in one vector call; a lane whose
``k1`` or state is non-finite stops; a lane logs at ``k % decim == 0`` and at its stop. At
the lane's last step (``k = n``) the single driver evaluates ``rhs`` for the derivative
check: here the step's ``k1`` is used, the same operations on the same inputs (``rhs`` is
the step's first stage). Each lane has its own step index, step count, window, ``p``, ``h``
and logging interval; a lane that is not running (stopped, finished, waiting for its next
input window, or empty) computes on a copy of a running lane's inputs, whose results are
discarded, so it slows nothing (no NaN or huge arguments to libm) and changes no lane.

:meth:`BatchedLoop.advance` returns as soon as a running lane stops or reaches the end of
its input window; the caller (``vfa.sim.loop.batched_loop``) collects that lane's log rows, gives
it its next window or its next run, and calls again.

Examples
--------
>>> import casadi as ca
>>> x, r0, rh, r1, h = (ca.SX.sym(c) for c in ("x", "r0", "rh", "r1", "h"))
>>> n, p = ca.SX.sym("n", 0), ca.SX.sym("p", 2)
>>> step = ca.Function("s", [x, r0, rh, r1, n, p, h], [x + h * (r0 - x), r0 - x])
>>> env = ca.Function("e", [x, p], [x]); log = ca.Function("l", [x, r0, n, p], [x])
>>> src = emit_batched_run(step, env, log, "demo", lanes=4, env_offsets=(0, 1))
>>> "int demo_advance(" in src
True
"""

from __future__ import annotations

import ctypes
import hashlib
from pathlib import Path

import casadi as ca
import numpy as np

from . import toolchain
from .batched import batched_function, batched_helpers, batched_statements, check_lanes

__all__ = ["RUNNING", "IDLE", "NEEDS_WINDOW", "STOPPED", "emit_batched_run", "BatchedLoop",
           "batched_loop_source"]

#: The CPU flags of ``-march=x86-64-v4`` beyond v3 (AVX-512: 8 doubles a register).
AVX512_FLAGS = frozenset({"avx512f", "avx512dq", "avx512bw", "avx512vl", "avx512cd"})
#: Lane states (``state`` array of :meth:`BatchedLoop.advance`).
IDLE, RUNNING, NEEDS_WINDOW, STOPPED = 0, 1, 2, 3

_DRIVER = r"""
#define L @L@
#define NX @NX@
#define NR @NR@
#define NN @NN@
#define NP @NP@
#define NE @NE@
#define NLOG @NLOG@
#define IP_LO @IP_LO@
#define IP_HI @IP_HI@
/* structure of arrays: element j of lane l at [j * L + l] */
typedef struct {
  double X[NX * L], XN[NX * L], K1[NX * L], R0[NR * L + 1], RH[NR * L + 1], R1[NR * L + 1];
  double N[NN * L + 1], P[NP * L], H[L], E[NE * L + 1], LG[NLOG * L];
} @P@_work;

long long @P@_work_size(void);
long long @P@_work_size(void) { return (long long)sizeof(@P@_work); }

static int @P@_bad(unsigned long long bits) {
  return (bits & 0x7ff0000000000000ULL) == 0x7ff0000000000000ULL;
}

int @P@_advance(@P@_work *w, long long *k, const long long *k0, const long long *n_w,
                const long long *n, const long long *decim, int *state, int *why,
                long long *rows, const double *const *r, const double *const *nz,
                double *const *logp, double *const *xf);
int @P@_advance(@P@_work *w, long long *k, const long long *k0, const long long *n_w,
                const long long *n, const long long *decim, int *state, int *why,
                long long *rows, const double *const *r, const double *const *nz,
                double *const *logp, double *const *xf) {
  const double *a_env[2], *a_step[7], *a_log[4];
  double *r_env[1], *r_step[2], *r_log[1];
  a_env[0] = w->X; a_env[1] = w->P; r_env[0] = w->E;
  a_step[0] = w->X; a_step[1] = w->R0; a_step[2] = w->RH; a_step[3] = w->R1;
  a_step[4] = w->N; a_step[5] = w->P; a_step[6] = w->H; r_step[0] = w->XN; r_step[1] = w->K1;
  a_log[0] = w->X; a_log[1] = w->R0; a_log[2] = w->N; a_log[3] = w->P; r_log[0] = w->LG;
  for (;;) {
    int act[L], stop[L], lg[L], l, j, i, donor = -1, need = 0, change = 0;
    for (l = 0; l < L; ++l) {
      act[l] = state[l] == 1;
      if (act[l] && donor < 0) donor = l;
    }
    if (donor < 0) return 0;
    for (l = 0; l < L; ++l) {      /* gather this step's inputs (a copy of donor's if idle) */
      int s = act[l] ? l : donor;
      long long kk = k[s] - k0[s];
      const double *rk = r[s] + 2 * kk * NR;
      int last = k[s] >= n[s];     /* k = n: only k1 (= rhs) is used; any finite rows */
      for (j = 0; j < NR; ++j) {
        w->R0[j * L + l] = rk[j];
        w->RH[j * L + l] = last ? rk[j] : rk[NR + j];
        w->R1[j * L + l] = last ? rk[j] : rk[2 * NR + j];
      }
      for (j = 0; j < NN; ++j) w->N[j * L + l] = nz[s][kk * NN + j];
      if (!act[l]) {
        for (j = 0; j < NX; ++j) w->X[j * L + l] = w->X[j * L + donor];
        for (j = 0; j < NP; ++j) w->P[j * L + l] = w->P[j * L + donor];
        w->H[l] = w->H[donor];
      }
    }
    for (l = 0; l < L; ++l) stop[l] = 0;
    if (NE > 0) {                  /* the envelope, before the step */
      @P@_env(a_env, r_env);
      for (l = 0; l < L; ++l)
        for (i = 0; i < NE; ++i) {
          double v = w->E[i * L + l];
          if (!isfinite(v) || !(w->P[(IP_LO + i) * L + l] <= v && v <= w->P[(IP_HI + i) * L + l]))
            stop[l] = 1;
        }
    }
    @P@_step(a_step, r_step);
    {                              /* k1 and the state finite, lane by lane */
      unsigned long long bad[L], bits;
      for (l = 0; l < L; ++l) bad[l] = 0;
      for (j = 0; j < NX; ++j)
        for (l = 0; l < L; ++l) {
          memcpy(&bits, &w->K1[j * L + l], sizeof bits);
          bad[l] |= (unsigned long long)@P@_bad(bits);
          memcpy(&bits, &w->X[j * L + l], sizeof bits);
          bad[l] |= (unsigned long long)@P@_bad(bits);
        }
      for (l = 0; l < L; ++l)
        if (!stop[l] && bad[l]) stop[l] = 2;
    }
    for (l = 0; l < L; ++l) {
      lg[l] = act[l] && (k[l] % decim[l] == 0 || stop[l]);
      need |= lg[l];
    }
    if (need) {
      @P@_log(a_log, r_log);
      for (l = 0; l < L; ++l)
        if (lg[l]) {
          double *dst = logp[l] + rows[l] * NLOG;
          for (j = 0; j < NLOG; ++j) dst[j] = w->LG[j * L + l];
          ++rows[l];
        }
    }
    for (l = 0; l < L; ++l) {
      if (!act[l]) continue;
      if (stop[l] || k[l] >= n[l]) {
        why[l] = stop[l]; state[l] = 3; change = 1;
        for (j = 0; j < NX; ++j) xf[l][j] = w->X[j * L + l];
        continue;
      }
      for (j = 0; j < NX; ++j) w->X[j * L + l] = w->XN[j * L + l];
      ++k[l];
      if (k[l] == k0[l] + n_w[l] && k[l] < n[l]) { state[l] = 2; change = 1; }
    }
    if (change) return 0;
  }
}
"""


def emit_batched_run(step: ca.Function, env: ca.Function, log: ca.Function, prefix: str,
                     lanes: int, env_offsets: tuple[int, int]) -> str:
    """C of ``<prefix>_advance`` (module docstring) for the closed loop's ``step(X, r0, rh,
    r1, n, p, h) -> (X_next, k1)``, ``env(X, p)`` and ``log(X, r, n, p)``; the envelope
    limits are ``p[env_offsets[0] + i]`` (low) and ``p[env_offsets[1] + i]`` (high)."""
    L = check_lanes(lanes)
    parts, used = [], set()
    for f, name in ((env, f"{prefix}_env"), (step, f"{prefix}_step"), (log, f"{prefix}_log")):
        body, u = batched_statements(f, L)
        used |= u
        parts += ["static __attribute__((noinline)) " + line if line.startswith("void ")
                  else line for line in batched_function(f, name, body)]
    subs = {"L": L, "NX": step.nnz_in(0), "NR": step.nnz_in(1), "NN": step.nnz_in(4),
            "NP": step.nnz_in(5), "NE": env.nnz_out(0), "NLOG": log.nnz_out(0),
            "IP_LO": env_offsets[0], "IP_HI": env_offsets[1], "P": prefix}
    driver = _DRIVER
    for k, v in subs.items():
        driver = driver.replace(f"@{k}@", str(v))
    return "\n".join([f"/* {prefix}: the closed-loop run on {L} lanes (vfa.codegen.batched_run) */",
                      *batched_helpers(L, used), *parts, driver])


def batched_loop_source(step, env, log, lanes: int, env_offsets, kind: str) -> tuple[str, str]:
    """``(prefix, C text)`` of a batched loop; the prefix names the content (sha256 of the
    text with the compiler flags), so equal loops share one library."""
    text = emit_batched_run(step, env, log, "vfa_blk", lanes, env_offsets)
    flags = " ".join(toolchain.CFLAGS + toolchain.sim_cflags() + batched_cflags(lanes))
    digest = hashlib.sha256((flags + "\n" + text).encode()).hexdigest()[:12]
    prefix = f"vfa_bl_{kind}_{lanes}_{digest}"
    return prefix, f"/* cflags: {flags} */\n" + text.replace("vfa_blk", prefix)


def batched_cflags(lanes: int) -> tuple[str, ...]:
    """Flags added for ``lanes``: AVX-512 (``-march=x86-64-v4``) for 8 or more lanes when the
    CPU has it, else only ``-Wno-psabi``; nothing for fewer lanes (no FMA contraction in
    any: ``-ffp-contract=off``)."""
    if check_lanes(lanes) < 8:
        return ()
    if toolchain.sim_cflags() and AVX512_FLAGS <= toolchain._cpu_flags():
        return ("-march=x86-64-v4",)
    return ("-Wno-psabi",)  # vectors wider than the registers: passed in memory, as GCC says


class BatchedLoop:
    """The compiled batched loop of a closed loop (``lanes`` lanes, :func:`emit_batched_run`),
    built in ``build_dir/<prefix>/`` unless current there (``build=False``: refuse to compile).

    Attributes ``X``, ``P`` (``(n, lanes)`` views of the work struct: column ``l`` is lane
    ``l``), ``H``, and the per-lane arrays ``k, k0, n_w, n, decim, state, why, rows`` are the
    arguments of :meth:`advance`; ``set_pointers(l, r, noise, log, x_final)`` sets lane
    ``l``'s tables and output buffers (the caller keeps them alive).
    """

    def __init__(self, step, env, log, env_offsets, build_dir, lanes: int, kind: str = "cl",
                 build: bool = True):
        self.lanes = L = check_lanes(lanes)
        self.prefix, text = batched_loop_source(step, env, log, L, env_offsets, kind)
        d = Path(build_dir) / self.prefix
        src, lib = d / f"{self.prefix}.c", d / f"lib{self.prefix}.so"
        if not (lib.exists() and src.exists() and src.read_text() == text):
            if not build:
                raise FileNotFoundError(f"batched loop library {lib} is not built")
            d.mkdir(parents=True, exist_ok=True)
            src.write_text(text)
            objs = toolchain.compile_objects([src], d, extra=toolchain.sim_cflags()
                                             + batched_cflags(L))
            toolchain.link_shared(objs, lib)
        self.path = lib
        self._lib = ctypes.CDLL(str(lib))
        self._adv = getattr(self._lib, f"{self.prefix}_advance")
        self._adv.restype = ctypes.c_int
        size = getattr(self._lib, f"{self.prefix}_work_size")
        size.restype = ctypes.c_longlong
        self.nx, self.nr, self.nn = step.nnz_in(0), step.nnz_in(1), step.nnz_in(4)
        self.np_, self.nlog = step.nnz_in(5), log.nnz_out(0)
        self._work = np.zeros(int(size()) // 8 + 1)
        self.X = self._work[:self.nx * L].reshape(self.nx, L)
        off = 3 * self.nx * L + 3 * (self.nr * L + 1) + self.nn * L + 1
        self.P = self._work[off:off + self.np_ * L].reshape(self.np_, L)
        self.H = self._work[off + self.np_ * L:off + self.np_ * L + L]
        i8 = np.int64
        self.k, self.k0, self.n_w = np.zeros(L, i8), np.zeros(L, i8), np.zeros(L, i8)
        self.n, self.decim, self.rows = np.zeros(L, i8), np.ones(L, i8), np.zeros(L, i8)
        self.state, self.why = np.zeros(L, np.intc), np.zeros(L, np.intc)
        self._ptr = {name: np.zeros(L, np.uintp) for name in ("r", "nz", "log", "xf")}
        self._dummy = np.zeros(max(self.nn, 1) + 2 * self.nr + self.nx + 1)

    def set_pointers(self, lane: int, r: np.ndarray, noise: np.ndarray, log: np.ndarray,
                     x_final: np.ndarray) -> None:
        """Lane ``lane``'s input tables (C-contiguous float64) and output buffers."""
        for name, a in (("r", r), ("nz", noise), ("log", log), ("xf", x_final)):
            if a.dtype != np.float64 or not a.flags.c_contiguous:
                raise ValueError(f"lane {lane}: {name} must be C-contiguous float64")
            self._ptr[name][lane] = a.ctypes.data if a.size else self._dummy.ctypes.data

    def advance(self) -> None:
        """Run until a running lane stops or needs its next window (module docstring)."""
        if np.any((self.state == NEEDS_WINDOW) | (self.state == STOPPED)):
            raise ValueError("every lane must be RUNNING or IDLE before advance() (give a "
                             "waiting lane its window, a stopped one its next run or IDLE)")
        if any(self._ptr[k][lane] == 0 for k in self._ptr for lane in range(self.lanes)
               if self.state[lane] == RUNNING):
            raise ValueError("a running lane has no tables")
        c = ctypes.c_void_p
        self._adv(c(self._work.ctypes.data), *(c(a.ctypes.data) for a in (
            self.k, self.k0, self.n_w, self.n, self.decim, self.state, self.why, self.rows,
            self._ptr["r"], self._ptr["nz"], self._ptr["log"], self._ptr["xf"])))
