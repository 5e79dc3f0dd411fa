"""Sources of the flight controller: the held-input step with a caller-owned-memory API.

One idea: the C a flight processor runs every ``h`` seconds - ``vfa_<kind>_fc_step(xc, y,
zcmd, sched, h, u, &wk)`` gives the control at the step start and advances the controller
state by the step the compiled simulator takes (:mod:`vfa.codegen.held_step`: the law's
held components sampled, ETDRK4 on its exponential groups, inputs held), in ``double`` or
``float`` (:mod:`vfa.codegen.precision`). Same embedded rules as the other units: no heap,
no mutable statics, non-finite input -> ``VFA_ERR_NONFINITE_INPUT`` with the state
untouched, non-finite result -> ``VFA_ERR_NONFINITE_STATE``.

Examples
--------
>>> "vfa_rd3_fc_step" in render(FLIGHT_H, P="vfa_rd3", **dict.fromkeys(_KEYS, 1))
True
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
from vfa.controller.runtime import Law
from vfa.model.sxlock import SX_LOCK

from .c_templates import render
from .generate import CG_OPTIONS, _c_array, _work_sizes, write_status_header
from .held_step import held_step_functions
from .precision import real_type, to_single

__all__ = ["FLIGHT_H", "FLIGHT_C", "write_flight_sources"]

_KEYS = ("KIND", "NXC", "NXC1", "NY", "NZ", "NS", "NU", "XC0", "SZ_ARG", "SZ_RES", "SZ_IW",
         "SZ_W", "REAL")

FLIGHT_H = """\
/* @P@.h - generated @KIND@ flight controller (vfa codegen --target), C99, @REAL@.
 * Every h seconds: u = control at the step start, xc advanced by one step with y, zcmd,
 * sched held (the compiled simulator's scheme). No heap, no mutable static data. */
#ifndef @P@_H
#define @P@_H
#include "vfa_status.h"
#include "@P@_cg.h"
#define @P@_NXC @NXC@
#define @P@_NY @NY@
#define @P@_NZ @NZ@
#define @P@_NS @NS@
#define @P@_NU @NU@
typedef struct {
  const casadi_real *arg[@SZ_ARG@];
  casadi_real *res[@SZ_RES@];
  casadi_int iw[@SZ_IW@];
  casadi_real w[@SZ_W@];
  casadi_real xn[@NXC1@];
} @P@_work;
int @P@_fc_init(casadi_real *xc);
int @P@_fc_step(casadi_real *xc, const casadi_real *y, const casadi_real *zcmd,
                const casadi_real *sched, casadi_real h, casadi_real *u, @P@_work *wk);
#endif
"""

FLIGHT_C = """\
/* @P@_fc.c - the flight controller step around the generated @P@_cg functions. */
#include <math.h>
#include <string.h>
#include "@P@.h"

static const casadi_real @P@_xc0[@NXC1@] = {@XC0@};

static int @P@_finite(const casadi_real *v, int n) {
  int i;
  for (i = 0; i < n; ++i) {
    if (!isfinite(v[i])) return 0;
  }
  return 1;
}

int @P@_fc_init(casadi_real *xc) {
  if (!xc) return VFA_ERR_ARGUMENT;
  memcpy(xc, @P@_xc0, sizeof(casadi_real) * @NXC@);
  return VFA_OK;
}

int @P@_fc_step(casadi_real *xc, const casadi_real *y, const casadi_real *zcmd,
                const casadi_real *sched, casadi_real h, casadi_real *u, @P@_work *wk) {
  if (!xc || !y || !zcmd || !sched || !u || !wk) return VFA_ERR_ARGUMENT;
  if (!@P@_finite(xc, @NXC@) || !@P@_finite(y, @NY@) || !@P@_finite(zcmd, @NZ@)
      || !@P@_finite(sched, @NS@) || !isfinite(h) || h < 0) return VFA_ERR_NONFINITE_INPUT;
  wk->arg[0] = xc; wk->arg[1] = y; wk->arg[2] = zcmd; wk->arg[3] = sched;
  wk->res[0] = u;
  if (@P@_cg_out(wk->arg, wk->res, wk->iw, wk->w, 0)) return VFA_ERR_EVAL;
  wk->arg[4] = &h; wk->res[0] = wk->xn;
  if (@P@_cg_step(wk->arg, wk->res, wk->iw, wk->w, 0)) return VFA_ERR_EVAL;
  if (!@P@_finite(wk->xn, @NXC@) || !@P@_finite(u, @NU@)) return VFA_ERR_NONFINITE_STATE;
  memcpy(xc, wk->xn, sizeof(casadi_real) * @NXC@);
  return VFA_OK;
}
"""


def write_flight_sources(law: Law, src: Path, prefix: str, precision: str = "double"
                         ) -> list[Path]:
    """Write ``vfa_status.h``, ``<prefix>_cg.c/.h``, ``<prefix>.h`` and ``<prefix>_fc.c``
    into ``src``; the C files to compile."""
    real = real_type(precision)
    src.mkdir(parents=True, exist_ok=True)
    write_status_header(src)
    with SX_LOCK:
        out, step = held_step_functions(f"{prefix}_cg", law)
        cg = ca.CodeGenerator(f"{prefix}_cg.c", {**CG_OPTIONS, "casadi_real": real})
        cg.add(out)
        cg.add(step)
        cg.generate(str(src) + "/")
    cg_c = src / f"{prefix}_cg.c"
    if precision == "single":
        cg_c.write_text(to_single(cg_c.read_text()))
    subs = {"P": prefix, "KIND": law.kind, "NXC": law.n_xc, "NXC1": max(law.n_xc, 1),
            "NY": len(law.y_names), "NZ": len(law.z_names), "NS": 1,
            "NU": len(law.u_names), "XC0": _c_array(law.xc0), "REAL": real,
            **_work_sizes([out, step])}
    (src / f"{prefix}.h").write_text(render(FLIGHT_H, **subs))
    api = src / f"{prefix}_fc.c"
    api.write_text(render(FLIGHT_C, **subs))
    return [cg_c, api]
