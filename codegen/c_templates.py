"""Hand-written C around the CasADi-generated functions (templates, ``@P@`` = unit prefix).

Two kinds of unit are generated (see :mod:`vfa.codegen.generate`):

* a **controller** unit ``vfa_<kind>``: the continuous right-hand side of the controller
  ``(xc, y, z_cmd, sched) -> (xc_dot, u)`` and its step with the inputs held (the compiled
  simulator's scheme, :mod:`vfa.codegen.held_step`), for embedding in another program, an
  FMU or a flight processor (double or single precision);
* a **closed-loop** unit ``vfa_cl_<kind>``: one RK4 step of plant + controller and the
  logged signals, plus a driver loop that runs a whole simulation without returning to the
  caller between steps, with decimated logging.

Both follow the same embedded rules: no heap allocation, no mutable static or global data
(every piece of state and scratch memory is owned by the caller: a ``*_work`` struct of
fixed size, reentrant, thread-safe per instance), C99, and non-finite inputs are rejected
with an error code (:data:`ERROR_CODES`) instead of propagating.

Examples
--------
>>> render("int @P@_init(double *xc);", P="vfa_rd3")
'int vfa_rd3_init(double *xc);'
>>> "vfa_rd3_ctrl_step" in render(CONTROLLER_API_C, **dict.fromkeys(PLACEHOLDERS, 1), P="vfa_rd3")
True
"""

from __future__ import annotations

import re

#: Return codes of every hand-written entry point (also in ``vfa_status.h``).
ERROR_CODES: dict[str, int] = {
    "VFA_OK": 0,
    "VFA_ERR_NONFINITE_INPUT": 1,
    "VFA_ERR_NONFINITE_STATE": 2,
    "VFA_ERR_ARGUMENT": 3,
    "VFA_ERR_EVAL": 4,
}


#: Placeholders of the controller templates (besides ``P``).
PLACEHOLDERS: tuple[str, ...] = ("KIND", "TABLES_HASH", "Y_NAMES", "Z_NAMES", "S_NAMES",
                                 "U_NAMES", "NXC", "NXC_LAW", "NXC1", "NY", "NZ", "NS", "NU",
                                 "NXC0", "XC0", "REAL",
                                 "SZ_ARG", "SZ_RES", "SZ_IW", "SZ_W")


def render(template: str, **subs: object) -> str:
    """Replace every ``@KEY@`` in ``template`` by ``str(subs[KEY])``."""
    out = template
    for key, val in subs.items():
        out = out.replace(f"@{key}@", str(val))
    left = sorted(set(re.findall(r"@([A-Z0-9_]+)@", out)))
    if left:
        raise ValueError(f"unsubstituted template placeholder(s) {left} left in generated C")
    return out


STATUS_H = """\
/* vfa_status.h - return codes shared by every generated vfa library (C99). */
#ifndef VFA_STATUS_H
#define VFA_STATUS_H
#define VFA_OK 0                  /* success */
#define VFA_ERR_NONFINITE_INPUT 1 /* a NaN or Inf was passed in (state, input, parameter) */
#define VFA_ERR_NONFINITE_STATE 2 /* the integration produced a NaN or Inf (diverged) */
#define VFA_ERR_ARGUMENT 3        /* a NULL pointer or an invalid size / step */
#define VFA_ERR_EVAL 4            /* a generated CasADi function reported failure */
#endif
"""

CONTROLLER_H = """\
/* @P@.h - generated @KIND@ controller (vfa codegen), C99, casadi_real = @REAL@.
 *
 * Controller: (xc, y, z_cmd, sched) -> (xc_dot, u), gain-scheduled in sched (eta, rad),
 * the gain tables are compiled in as constants (table hash @TABLES_HASH@).
 *
 *   xc    [@P@_NXC]    controller state (caller-owned): the law's @P@_NXC_LAW states, then
 *                      for a law with tuner groups (first-order hold of y) the previous
 *                      sample y_{k-1} (@P@_NY) and a flag (0 until the first step)
 *   y     [@P@_NY]     measurements, in order: @Y_NAMES@
 *   zcmd  [@P@_NZ]     tracking commands, in order: @Z_NAMES@
 *   sched [@P@_NS]     scheduling variable(s): @S_NAMES@
 *   u     [@P@_NU]     actuator commands, in order: @U_NAMES@
 *
 * No heap, no mutable static data: each instance is one xc array plus one @P@_work
 * struct; distinct instances may run concurrently in different threads.
 * Every function returns a VFA_* status code (vfa_status.h).
 */
#ifndef @P@_H
#define @P@_H
#include "vfa_status.h"
#include "@P@_cg.h"

#define @P@_NXC @NXC@
#define @P@_NXC_LAW @NXC_LAW@
#define @P@_NY @NY@
#define @P@_NZ @NZ@
#define @P@_NS @NS@
#define @P@_NU @NU@

/* Scratch memory of one controller instance (fixed size, caller-owned, no init needed). */
typedef struct {
  const casadi_real *arg[@SZ_ARG@];
  casadi_real *res[@SZ_RES@];
  casadi_int iw[@SZ_IW@];
  casadi_real w[@SZ_W@];
  casadi_real xn[@NXC1@];
} @P@_work;

/* sizeof(@P@_work), for callers that allocate the work struct as raw memory. */
unsigned long @P@_work_size(void);

/* Write the initial controller state (@NXC@ values) into xc. */
int @P@_init(casadi_real *xc);

/* Continuous right-hand side of the law: xc_dot = f(xc, y, zcmd, sched), u = g(xc, y, zcmd,
 * sched); xc and xc_dot hold the law's @P@_NXC_LAW states (the first entries of the state). */
int @P@_ctrl_rhs(const casadi_real *xc, const casadi_real *y, const casadi_real *zcmd,
                 const casadi_real *sched, casadi_real *xc_dot, casadi_real *u, @P@_work *wk);

/* One step of length h, the compiled simulator's scheme: held components (e.g. rd3's tuner
 * time scales) sampled at the step start, then exponential RK4 on the exponential groups
 * (rd3's tuners) with y extrapolated from y_{k-1} (first-order hold; zcmd, sched held),
 * classical RK4 with y, zcmd, sched held otherwise (vfa.codegen.held_step).
 * u is the control at the start of the step (apply it now); xc is advanced in place.
 * On error xc is left unchanged. */
int @P@_ctrl_step(casadi_real *xc, const casadi_real *y, const casadi_real *zcmd,
                  const casadi_real *sched, casadi_real h, casadi_real *u, @P@_work *wk);
#endif
"""

CONTROLLER_API_C = """\
/* @P@_api.c - caller-owned-memory wrappers around the generated @P@ functions. */
#include <math.h>
#include <string.h>
#include "@P@.h"

static const casadi_real @P@_xc0[@NXC0@] = {@XC0@};

static int @P@_finite(const casadi_real *v, int n) {
  int i;
  for (i = 0; i < n; ++i) {
    if (!isfinite(v[i])) return 0;
  }
  return 1;
}

unsigned long @P@_work_size(void) { return (unsigned long)sizeof(@P@_work); }

int @P@_init(casadi_real *xc) {
  if (!xc) return VFA_ERR_ARGUMENT;
  memcpy(xc, @P@_xc0, sizeof(casadi_real) * @NXC@);
  return VFA_OK;
}

static int @P@_check(const casadi_real *xc, int nxc, const casadi_real *y,
                     const casadi_real *zcmd, const casadi_real *sched, const void *wk) {
  if (!xc || !y || !zcmd || !sched || !wk) return VFA_ERR_ARGUMENT;
  if (!@P@_finite(xc, nxc) || !@P@_finite(y, @NY@) || !@P@_finite(zcmd, @NZ@)
      || !@P@_finite(sched, @NS@)) return VFA_ERR_NONFINITE_INPUT;
  return VFA_OK;
}

int @P@_ctrl_rhs(const casadi_real *xc, const casadi_real *y, const casadi_real *zcmd,
                 const casadi_real *sched, casadi_real *xc_dot, casadi_real *u, @P@_work *wk) {
  int rc = @P@_check(xc, @NXC_LAW@, y, zcmd, sched, wk);
  if (rc) return rc;
  if (!xc_dot || !u) return VFA_ERR_ARGUMENT;
  wk->arg[0] = xc; wk->arg[1] = y; wk->arg[2] = zcmd; wk->arg[3] = sched;
  wk->res[0] = xc_dot; wk->res[1] = u;
  if (@P@_rhs(wk->arg, wk->res, wk->iw, wk->w, 0)) return VFA_ERR_EVAL;
  if (!@P@_finite(xc_dot, @NXC_LAW@) || !@P@_finite(u, @NU@)) return VFA_ERR_NONFINITE_STATE;
  return VFA_OK;
}

int @P@_ctrl_step(casadi_real *xc, const casadi_real *y, const casadi_real *zcmd,
                  const casadi_real *sched, casadi_real h, casadi_real *u, @P@_work *wk) {
  int rc = @P@_check(xc, @NXC@, y, zcmd, sched, wk);
  if (rc) return rc;
  if (!u) return VFA_ERR_ARGUMENT;
  if (!isfinite(h) || h < 0) return VFA_ERR_NONFINITE_INPUT;
  wk->arg[0] = xc; wk->arg[1] = y; wk->arg[2] = zcmd; wk->arg[3] = sched; wk->arg[4] = &h;
  wk->res[0] = wk->xn; wk->res[1] = u;
  if (@P@_step(wk->arg, wk->res, wk->iw, wk->w, 0)) return VFA_ERR_EVAL;
  if (!@P@_finite(wk->xn, @NXC@) || !@P@_finite(u, @NU@)) return VFA_ERR_NONFINITE_STATE;
  memcpy(xc, wk->xn, sizeof(casadi_real) * @NXC@);
  return VFA_OK;
}
"""

CLOSED_LOOP_H = """\
/* @P@.h - generated closed loop (plant + actuators + @KIND@ controller),
 * fixed-step RK4, C99. Vector layouts are listed in @P@_layout.json.
 *
 *   X     [@P@_NX]   closed-loop state = [model states, actuator states, controller states]
 *   r     [@P@_NR]   exogenous signals sampled at the RK4 stage times t_k, t_k + h/2,
 *                    t_{k+1}: row 2k = t_k, row 2k+1 = t_k + h/2 ((2 n_steps + 1) rows)
 *   noise [@P@_NN]   samples held over each step ((n_steps + 1) rows, row k for step k)
 *   p     [@P@_NP]   run parameters (reference trim, uncertainty, actuator constants,
 *                    envelope limits, ...)
 *   log   [@P@_NLOG] signals logged every `decim` steps and at divergence
 *
 * Divergence (a simulation outcome, not an error): before each step the state is checked
 * for finiteness and the envelope quantities (@P@_env) against their limits in p, and the
 * closed-loop derivative for finiteness; the run then stops with *why != 0.
 * No heap, no mutable static data: one @P@_work struct per concurrent run.
 */
#ifndef @P@_H
#define @P@_H
#include "vfa_status.h"
#include "@P@_cg.h"

#define @P@_NX @NX@
#define @P@_NR @NR@
#define @P@_NN @NN@
#define @P@_NP @NP@
#define @P@_NLOG @NLOG@
/* why the run stopped */
#define VFA_RUN_COMPLETED 0
#define VFA_RUN_ENVELOPE 1   /* plant state left the envelope (or is non-finite) */
#define VFA_RUN_NONFINITE 2  /* closed-loop state or derivative non-finite */

typedef struct {
  const casadi_real *arg[@SZ_ARG@];
  casadi_real *res[@SZ_RES@];
  casadi_int iw[@SZ_IW@];
  casadi_real w[@SZ_W@];
  casadi_real x[@NX@];
  casadi_real xn[@NX@];
  casadi_real k1[@NX@];
  casadi_real env[@NENV1@];
  casadi_real zero[@NZERO@];
} @P@_work;

/* sizeof(@P@_work), for callers that allocate the work struct as raw memory. */
unsigned long @P@_work_size(void);

/* Rows the log must hold for n_steps and decim: rows at k = 0, decim, ... plus one row
 * for the step at which a diverging run stops. */
long @P@_log_capacity(long n_steps, long decim);

/* Run up to n_steps RK4 steps of length h from x0 (t_k = t_0 + k h).
 *   r        (2 n_steps + 1) x @P@_NR stage samples of the exogenous signals
 *   noise    (n_steps + 1) x @P@_NN samples (may be NULL if @P@_NN == 0)
 *   x_final  receives the state at the last step reached
 *   log      @P@_log_capacity(n_steps, decim) x @P@_NLOG rows (may be NULL)
 *   n_logged receives the number of log rows written
 *   k_end    receives the last step index reached (n_steps when completed)
 *   why      receives VFA_RUN_COMPLETED / VFA_RUN_ENVELOPE / VFA_RUN_NONFINITE
 * Returns VFA_OK (also for a diverged run) or an error code (bad or non-finite input). */
int @P@_run(const casadi_real *x0, const casadi_real *p, const casadi_real *r,
            const casadi_real *noise, casadi_real h, long n_steps, long decim,
            casadi_real *x_final, casadi_real *log, long *n_logged, long *k_end, int *why,
            @P@_work *wk);
#endif
"""

CLOSED_LOOP_DRIVER_C = """\
/* @P@_driver.c - the closed-loop simulation loop around the generated RK4 step. */
#include <math.h>
#include <string.h>
#include "@P@.h"

/* the envelope: @P@_env(X, p) gives @NENV@ quantities, each must lie in
 * [p[@IP_ENV_LO@ + i], p[@IP_ENV_HI@ + i]] */
#define @P@_NENV @NENV@
#define @P@_IP_ENV_LO @IP_ENV_LO@
#define @P@_IP_ENV_HI @IP_ENV_HI@

/* 1 if every v[i] is finite (isfinite() element by element): a branch-free scan of the
 * exponent bits (all ones: inf or NaN) that gcc vectorizes - 610 doubles per rd3 step. */
typedef char @P@_real_is_binary64[sizeof(casadi_real) == 8 ? 1 : -1];
static int @P@_finite(const casadi_real *v, long n) {
  const unsigned long long exponent = 0x7ff0000000000000ULL;
  unsigned long long bad = 0, bits;
  long i;
  for (i = 0; i < n; ++i) {
    memcpy(&bits, &v[i], sizeof bits);
    bad |= (unsigned long long)((bits & exponent) == exponent);
  }
  return bad == 0;
}

unsigned long @P@_work_size(void) { return (unsigned long)sizeof(@P@_work); }

long @P@_log_capacity(long n_steps, long decim) {
  if (n_steps < 0 || decim < 1) return 0;
  return n_steps / decim + 2;
}

/* 1 if the plant state is outside the envelope (or not finite), -1 on evaluation error */
static int @P@_outside(@P@_work *wk, const casadi_real *x, const casadi_real *p) {
  long i;
  if (@P@_NENV == 0) return 0;
  wk->arg[0] = x; wk->arg[1] = p; wk->res[0] = wk->env;
  if (@P@_env(wk->arg, wk->res, wk->iw, wk->w, 0)) return -1;
  for (i = 0; i < @P@_NENV; ++i) {
    casadi_real v = wk->env[i];
    if (!isfinite(v) || !(p[@P@_IP_ENV_LO + i] <= v && v <= p[@P@_IP_ENV_HI + i])) return 1;
  }
  return 0;
}

int @P@_run(const casadi_real *x0, const casadi_real *p, const casadi_real *r,
            const casadi_real *noise, casadi_real h, long n_steps, long decim,
            casadi_real *x_final, casadi_real *log, long *n_logged, long *k_end, int *why,
            @P@_work *wk) {
  long k, row = 0;
  if (!x0 || !p || !r || !x_final || !n_logged || !k_end || !why || !wk)
    return VFA_ERR_ARGUMENT;
  if ((@P@_NN > 0 && !noise) || n_steps < 0 || decim < 1) return VFA_ERR_ARGUMENT;
  *n_logged = 0; *k_end = 0; *why = VFA_RUN_COMPLETED;
  if (!isfinite(h) || h <= 0) return VFA_ERR_NONFINITE_INPUT;
  if (!@P@_finite(x0, @NX@) || !@P@_finite(p, @NP@)
      || !@P@_finite(r, (2 * n_steps + 1) * (long)@P@_NR)
      || (@P@_NN > 0 && !@P@_finite(noise, (n_steps + 1) * (long)@P@_NN)))
    return VFA_ERR_NONFINITE_INPUT;
  memset(wk->zero, 0, sizeof(wk->zero));
  memcpy(wk->x, x0, sizeof(casadi_real) * @NX@);
  for (k = 0; ; ++k) {
    const casadi_real *rk = r + 2 * k * (long)@P@_NR;
    const casadi_real *nk = @P@_NN > 0 ? noise + k * (long)@P@_NN : wk->zero;
    int out = @P@_outside(wk, wk->x, p);
    int stop = out ? VFA_RUN_ENVELOPE : VFA_RUN_COMPLETED;
    if (out < 0) return VFA_ERR_EVAL;
    if (!stop) {
      if (k < n_steps) {
        wk->arg[0] = wk->x; wk->arg[1] = rk; wk->arg[2] = rk + @P@_NR;
        wk->arg[3] = rk + 2 * @P@_NR; wk->arg[4] = nk; wk->arg[5] = p; wk->arg[6] = &h;
        wk->res[0] = wk->xn; wk->res[1] = wk->k1;
        if (@P@_step(wk->arg, wk->res, wk->iw, wk->w, 0)) return VFA_ERR_EVAL;
      } else {
        wk->arg[0] = wk->x; wk->arg[1] = rk; wk->arg[2] = nk; wk->arg[3] = p;
        wk->res[0] = wk->k1;
        if (@P@_rhs(wk->arg, wk->res, wk->iw, wk->w, 0)) return VFA_ERR_EVAL;
      }
      if (!@P@_finite(wk->k1, @NX@) || !@P@_finite(wk->x, @NX@)) stop = VFA_RUN_NONFINITE;
    }
    if (log && (k % decim == 0 || stop)) {
      wk->arg[0] = wk->x; wk->arg[1] = rk; wk->arg[2] = nk; wk->arg[3] = p;
      wk->res[0] = log + row * (long)@P@_NLOG;
      if (@P@_log(wk->arg, wk->res, wk->iw, wk->w, 0)) return VFA_ERR_EVAL;
      ++row;
    }
    if (stop || k >= n_steps) {
      *why = stop;
      break;
    }
    memcpy(wk->x, wk->xn, sizeof(casadi_real) * @NX@);
  }
  memcpy(x_final, wk->x, sizeof(casadi_real) * @NX@);
  *n_logged = row;
  *k_end = k;
  return VFA_OK;
}
"""
