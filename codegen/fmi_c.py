"""The FMI 2.0 / 3.0 co-simulation C interface around a generated controller step.

One idea: the hand-written C of a controller FMU (``@M@`` = model identifier) - the
instance (controller state, held inputs, outputs, start values of the parameters), the
FMI state machine (instantiated -> initialization -> step mode -> terminated; any error
-> only reset / free), value-reference dispatch, the fixed-step ``doStep`` (whole
multiples of the controller's step, inputs held; :mod:`vfa.codegen.held_step`) and the
error path: a non-finite input or parameter is refused with ``fmi2Error`` / ``fmi3Error``
and a logged message naming the variable, a non-finite controller state with the time.
Every FMI function the standard's headers declare (``fmpy``'s ``c-code`` directory) is
defined; those a co-simulation controller does not provide are generated from the headers'
prototypes (:func:`unsupported_stubs`) and return an error with a logged message.

The instance memory comes from the environment's allocator (FMI 2 ``allocateMemory``) or
``calloc`` (FMI 3 has no allocator callback); the controller code itself stays
allocation-free and stateless (:mod:`vfa.codegen.c_templates`).

Examples
--------
>>> proto = "typedef fmi3Status fmi3GetClockTYPE(fmi3Instance instance, size_t n);"
>>> print(unsupported_stubs(proto, 3, implemented=()).strip().splitlines()[0])
fmi3Status fmi3GetClock(fmi3Instance instance, size_t n) {
"""

from __future__ import annotations

import re
from collections.abc import Iterable

__all__ = ["CORE_C", "FMI2_C", "FMI3_C", "INCLUDES", "INST_ENV", "IMPLEMENTED", "unsupported_stubs"]

#: FMI functions the templates define (everything else is a generated stub).
IMPLEMENTED: dict[int, frozenset[str]] = {
    2: frozenset({"fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging",
                  "fmi2Instantiate", "fmi2FreeInstance", "fmi2SetupExperiment",
                  "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                  "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2SetReal",
                  "fmi2GetInteger", "fmi2SetInteger", "fmi2GetBoolean", "fmi2SetBoolean",
                  "fmi2GetString", "fmi2SetString", "fmi2DoStep", "fmi2CancelStep",
                  "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
                  "fmi2GetBooleanStatus", "fmi2GetStringStatus"}),
    3: frozenset({"fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateCoSimulation",
                  "fmi3FreeInstance", "fmi3EnterInitializationMode",
                  "fmi3ExitInitializationMode", "fmi3Terminate", "fmi3Reset",
                  "fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep", "fmi3EnterStepMode",
                  "fmi3GetNumberOfVariableDependencies"}),
}

_PROTO = re.compile(r"typedef\s+([A-Za-z_][\w\s\*]*?)\s*\b(fmi[23]\w+)TYPE\s*\(([^;]*?)\)\s*;",
                    re.S)


def _named(params: str) -> str:
    """``params`` with a name given to every unnamed parameter (``fmi2Byte[]``)."""
    if params.strip() in ("", "void"):
        return params
    out = []
    for i, p in enumerate(p.strip() for p in params.split(",")):
        words = p.replace("*", " ").replace("[]", " ").split()
        if len([w for w in words if w != "const"]) == 1:
            p = p[:-2] + f" arg{i}[]" if p.endswith("[]") else f"{p} arg{i}"
        out.append(p)
    return ", ".join(out)


def unsupported_stubs(header_text: str, version: int,
                      implemented: Iterable[str] | None = None) -> str:
    """C definitions of every function prototyped in ``header_text`` (the standard's
    ``fmi<v>FunctionTypes.h``) that is not in ``implemented``: log "not supported" through
    the instance (first parameter) and return an error (NULL / empty string for the
    functions returning an instance or a string)."""
    done = IMPLEMENTED[version] if implemented is None else frozenset(implemented)
    out = []
    for ret, name, params in _PROTO.findall(header_text):
        if name in done:
            continue
        ret = " ".join(ret.split())
        params = _named(" ".join(params.split()))
        first = params.split(",")[0].strip().split()
        inst = first[-1] if first and first[0] in (f"fmi{version}Instance",
                                                   "fmi2Component") else None
        body = []
        if inst:
            body.append(f'  @M@_log((@M@_inst *){inst}, 1, "{name} is not supported by '
                        'this co-simulation FMU");')
        if ret == f"fmi{version}Status":
            body.append(f"  return fmi{version}Error;")
        elif ret.endswith("*") or ret in (f"fmi{version}Instance", "fmi2Component"):
            body.append("  return NULL;")
        elif ret == "void":
            pass
        else:
            body.append("  return 0;")
        out.append(f"{ret} {name}({params}) {{\n" + "\n".join(body) + "\n}\n")
    return "\n".join(out)


#: Version-independent part: the instance and the controller calls.
CORE_C = """\
/* @M@ - co-simulation FMU of the generated @KIND@ controller (vfa codegen), C99.
 * Value references: inputs y @VR_Y@.., zcmd @VR_Z@.., sched @VR_S@..; outputs u @VR_U@..,
 * tracking error @VR_E@..; parameters (initial controller parameters) @VR_P@..;
 * constants (adaptation gains, sigma, step) @VR_C@.. (modelDescription.xml names them). */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <stdarg.h>
#include "@M@_cg.h"

#define @M@_NXC @NXC@
#define @M@_NY @NY@
#define @M@_NZ @NZ@
#define @M@_NS @NS@
#define @M@_NU @NU@
#define @M@_NIN (@NY@ + @NZ@ + @NS@)
#define @M@_NOUT (@NU@ + @NZ@)
#define @M@_NPAR @NPAR@
#define @M@_NCONST @NCONST@
#define @M@_VR_IN @VR_Y@
#define @M@_VR_OUT @VR_U@
#define @M@_VR_PAR @VR_P@
#define @M@_VR_CONST @VR_C@
#define @M@_TOKEN "@TOKEN@"
#define @M@_H @H@   /* the controller step (s); the step function gets it as casadi_real */
#define @M@_FOH @FOH@ /* 1: the step extrapolates y from the previous step (first-order hold) */

enum { @M@_INSTANTIATED, @M@_INIT, @M@_STEP, @M@_TERMINATED, @M@_ERROR };

static const casadi_real @M@_xc0[@NXC1@] = {@XC0@};
static const int @M@_par_index[@NPAR1@] = {@PAR_INDEX@};      /* xc entry of each parameter */
static const double @M@_const[@NCONST1@] = {@CONSTS@};
static const int @M@_z_in_y[@NZ1@] = {@Z_IN_Y@};               /* y entry of each tracked output */
static const char *const @M@_in_names[@NIN1@] = {@IN_NAMES@};
static const char *const @M@_par_names[@NPAR1@] = {@PAR_NAMES@};

typedef struct {
  @INST_ENV@
  char name[64];
  int mode;
  int logging;
  int dirty;                      /* outputs must be recomputed */
  double time;
  casadi_real xc[@NXC1@];         /* controller state */
  casadi_real xn[@NXC1@];
  casadi_real xstart[@NXC1@];     /* initial state with the parameters' values */
  casadi_real in[@NIN@];          /* y, zcmd, sched (held over a step) */
  casadi_real u[@NU@];
  double out[@NOUT@];             /* u, tracking error */
  casadi_real h;
  const casadi_real *arg[@SZ_ARG@];
  casadi_real *res[@SZ_RES@];
  casadi_int iw[@SZ_IW@];
  casadi_real w[@SZ_W@];
} @M@_inst;

static void @M@_log(@M@_inst *m, int error, const char *fmt, ...);

static int @M@_finite(const casadi_real *v, int n) {
  int i;
  for (i = 0; i < n; ++i) {
    if (!isfinite(v[i])) return 0;
  }
  return 1;
}

static void @M@_defaults(@M@_inst *m) {
  int i;
  m->mode = @M@_INSTANTIATED;
  m->time = 0.0;
  m->dirty = 1;
  m->h = (casadi_real)@M@_H;
  memcpy(m->xstart, @M@_xc0, sizeof(m->xstart));
  memcpy(m->xc, @M@_xc0, sizeof(m->xc));
  for (i = 0; i < @M@_NIN; ++i) m->in[i] = 0;
}

/* outputs from the current state and the current inputs (direct feedthrough) */
static int @M@_outputs(@M@_inst *m) {
  int i;
  if (!m->dirty) return 0;
  m->arg[0] = m->xc; m->arg[1] = m->in; m->arg[2] = m->in + @M@_NY;
  m->arg[3] = m->in + @M@_NY + @M@_NZ; m->res[0] = m->u;
  if (@M@_out(m->arg, m->res, m->iw, m->w, 0)) {
    @M@_log(m, 1, "controller output evaluation failed at t = %.17g", m->time);
    return 1;
  }
  if (!@M@_finite(m->u, @M@_NU)) {
    @M@_log(m, 1, "controller output is not finite at t = %.17g", m->time);
    return 1;
  }
  for (i = 0; i < @M@_NU; ++i) m->out[i] = (double)m->u[i];
  for (i = 0; i < @M@_NZ; ++i)
    m->out[@M@_NU + i] = (double)(m->in[@M@_z_in_y[i]] - m->in[@M@_NY + i]);
  m->dirty = 0;
  return 0;
}

/* one controller step of length h, inputs held; state unchanged on failure */
static int @M@_step1(@M@_inst *m) {
  m->arg[0] = m->xc; m->arg[1] = m->in; m->arg[2] = m->in + @M@_NY;
  m->arg[3] = m->in + @M@_NY + @M@_NZ; m->arg[4] = &m->h; m->res[0] = m->xn;
  m->res[1] = 0; /* u: not needed here (the outputs come from @M@_out) */
  if (@M@_step(m->arg, m->res, m->iw, m->w, 0)) {
    @M@_log(m, 1, "controller step evaluation failed at t = %.17g", m->time);
    return 1;
  }
  if (!@M@_finite(m->xn, @M@_NXC)) {
    @M@_log(m, 1, "controller state is not finite after the step from t = %.17g "
            "(diverged)", m->time);
    return 1;
  }
  memcpy(m->xc, m->xn, sizeof(casadi_real) * @M@_NXC);
  m->dirty = 1;
  return 0;
}

static int @M@_do_step(@M@_inst *m, double t, double H) {
  double n;
  long k, steps;
  if (m->mode != @M@_STEP) {
    @M@_log(m, 1, "doStep called outside step mode");
    return 1;
  }
  n = floor(H / @M@_H + 0.5);
  if (!(n >= 1.0) || fabs(n * @M@_H - H) > 1e-9 * @M@_H) {
    @M@_log(m, 1, "communication step %.17g is not a whole multiple of the controller's "
            "fixed step %.17g", H, @M@_H);
    return 1;
  }
  if (fabs(t - m->time) > 1e-9 * @M@_H + 1e-12 * fabs(t)) {
    @M@_log(m, 1, "doStep at t = %.17g, but the FMU is at t = %.17g", t, m->time);
    return 1;
  }
  steps = (long)n;
  if (@M@_FOH && steps > 1) {
    @M@_log(m, 1, "communication step %.17g is %ld controller steps; this controller "
            "extrapolates y from the previous communication point (first-order hold), so "
            "the communication step must be its step %.17g", H, steps, @M@_H);
    return 1;
  }
  for (k = 0; k < steps; ++k) {
    if (@M@_step1(m)) {
      m->mode = @M@_ERROR;
      return 1;
    }
    m->time = t + (double)(k + 1) * @M@_H;
  }
  m->time = t + H;
  return 0;
}

/* status: 0 ok, 1 error */
static int @M@_get(@M@_inst *m, const unsigned int *vr, size_t n, double *v) {
  size_t i;
  for (i = 0; i < n; ++i) {
    unsigned int r = vr[i];
    if (r == 0) {
      v[i] = m->time;                       /* FMI 3 independent variable */
    } else if (r >= @M@_VR_IN && r < @M@_VR_IN + @M@_NIN) {
      v[i] = (double)m->in[r - @M@_VR_IN];
    } else if (r >= @M@_VR_OUT && r < @M@_VR_OUT + @M@_NOUT) {
      if (@M@_outputs(m)) {
        m->mode = @M@_ERROR;
        return 1;
      }
      v[i] = m->out[r - @M@_VR_OUT];
    } else if (r >= @M@_VR_PAR && r < @M@_VR_PAR + @M@_NPAR) {
      v[i] = (double)m->xstart[@M@_par_index[r - @M@_VR_PAR]];
    } else if (r >= @M@_VR_CONST && r < @M@_VR_CONST + @M@_NCONST) {
      v[i] = @M@_const[r - @M@_VR_CONST];
    } else {
      @M@_log(m, 1, "unknown value reference %u", r);
      return 1;
    }
  }
  return 0;
}

static int @M@_set(@M@_inst *m, const unsigned int *vr, size_t n, const double *v) {
  size_t i;
  for (i = 0; i < n; ++i) {
    unsigned int r = vr[i];
    if (r >= @M@_VR_IN && r < @M@_VR_IN + @M@_NIN) {
      if (!isfinite(v[i])) {
        @M@_log(m, 1, "input %s (value reference %u) is not finite (%g) at t = %.17g",
                @M@_in_names[r - @M@_VR_IN], r, v[i], m->time);
        m->mode = @M@_ERROR;
        return 1;
      }
      m->in[r - @M@_VR_IN] = (casadi_real)v[i];
      m->dirty = 1;
    } else if (r >= @M@_VR_PAR && r < @M@_VR_PAR + @M@_NPAR) {
      if (m->mode != @M@_INSTANTIATED && m->mode != @M@_INIT) {
        @M@_log(m, 1, "parameter %s (fixed) can only be set before initialization ends",
                @M@_par_names[r - @M@_VR_PAR]);
        return 1;
      }
      if (!isfinite(v[i])) {
        @M@_log(m, 1, "parameter %s (value reference %u) is not finite (%g)",
                @M@_par_names[r - @M@_VR_PAR], r, v[i]);
        m->mode = @M@_ERROR;
        return 1;
      }
      m->xstart[@M@_par_index[r - @M@_VR_PAR]] = (casadi_real)v[i];
    } else {
      @M@_log(m, 1, "value reference %u is not an input or a parameter (cannot be set)", r);
      return 1;
    }
  }
  return 0;
}

static int @M@_exit_init(@M@_inst *m) {
  if (m->mode != @M@_INIT) {
    @M@_log(m, 1, "exitInitializationMode called outside initialization mode");
    return 1;
  }
  memcpy(m->xc, m->xstart, sizeof(m->xc));
  m->dirty = 1;
  m->mode = @M@_STEP;
  return 0;
}
"""

FMI2_C = """\
static void @M@_log(@M@_inst *m, int error, const char *fmt, ...) {
  char buf[512];
  va_list ap;
  if (!m || !m->cb.logger || (!error && !m->logging)) return;
  va_start(ap, fmt);
  vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  m->cb.logger(m->cb.componentEnvironment, m->name, error ? fmi2Error : fmi2OK,
               error ? "logStatusError" : "logAll", buf);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
  if (!c) return fmi2Error;
  ((@M@_inst *)c)->logging = loggingOn ? 1 : 0;
  return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
  @M@_inst *m;
  if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
  if (!instanceName || !instanceName[0]) instanceName = "@M@";
  if (fmuType != fmi2CoSimulation || !fmuGUID || strcmp(fmuGUID, @M@_TOKEN) != 0) {
    if (functions->logger)
      functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                        "logStatusError", fmuType != fmi2CoSimulation
                        ? "this FMU is co-simulation only"
                        : "GUID does not match this binary's modelDescription");
    return NULL;
  }
  m = (@M@_inst *)functions->allocateMemory(1, sizeof(@M@_inst));
  if (!m) return NULL;
  memset(m, 0, sizeof *m);
  m->cb = *functions;
  strncpy(m->name, instanceName, sizeof m->name - 1);
  m->logging = loggingOn ? 1 : 0;
  @M@_defaults(m);
  return m;
}

void fmi2FreeInstance(fmi2Component c) {
  @M@_inst *m = (@M@_inst *)c;
  if (m) m->cb.freeMemory(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
  @M@_inst *m = (@M@_inst *)c;
  if (!m || m->mode != @M@_INSTANTIATED) return fmi2Error;
  m->time = startTime;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  @M@_inst *m = (@M@_inst *)c;
  if (!m || m->mode != @M@_INSTANTIATED) return fmi2Error;
  m->mode = @M@_INIT;
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  @M@_inst *m = (@M@_inst *)c;
  if (!m) return fmi2Error;
  return @M@_exit_init(m) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
  @M@_inst *m = (@M@_inst *)c;
  if (!m || m->mode == @M@_ERROR) return fmi2Error;
  m->mode = @M@_TERMINATED;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
  @M@_inst *m = (@M@_inst *)c;
  if (!m) return fmi2Error;
  @M@_defaults(m);
  return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
  @M@_inst *m = (@M@_inst *)c;
  if (!m || m->mode == @M@_ERROR) return fmi2Error;
  return @M@_get(m, vr, nvr, value) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
  @M@_inst *m = (@M@_inst *)c;
  if (!m || m->mode == @M@_ERROR || m->mode == @M@_TERMINATED) return fmi2Error;
  return @M@_set(m, vr, nvr, value) ? fmi2Error : fmi2OK;
}

#define @M@_NO_VARS(T, NAME, CONST)                                                   \\
  fmi2Status NAME(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,         \\
                  CONST T value[]) {                                                  \\
    if (nvr == 0) return fmi2OK;                                                      \\
    @M@_log((@M@_inst *)c, 1, #NAME ": this FMU has only Real variables");            \\
    return fmi2Error;                                                                 \\
  }
@M@_NO_VARS(fmi2Integer, fmi2GetInteger, )
@M@_NO_VARS(fmi2Integer, fmi2SetInteger, const)
@M@_NO_VARS(fmi2Boolean, fmi2GetBoolean, )
@M@_NO_VARS(fmi2Boolean, fmi2SetBoolean, const)
@M@_NO_VARS(fmi2String, fmi2GetString, )
@M@_NO_VARS(fmi2String, fmi2SetString, const)

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
  @M@_inst *m = (@M@_inst *)c;
  if (!m || m->mode == @M@_ERROR) return fmi2Error;
  return @M@_do_step(m, currentCommunicationPoint, communicationStepSize) ? fmi2Error
                                                                           : fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
  if (!c || !value) return fmi2Error;
  *value = ((@M@_inst *)c)->mode == @M@_ERROR ? fmi2Error : fmi2OK;
  return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
  if (!c || !value || s != fmi2LastSuccessfulTime) return fmi2Discard;
  *value = ((@M@_inst *)c)->time;
  return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
  return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
  if (!c || !value || s != fmi2Terminated) return fmi2Discard;
  *value = fmi2False;
  return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
  return fmi2Discard;
}
"""

FMI3_C = """\
static void @M@_log(@M@_inst *m, int error, const char *fmt, ...) {
  char buf[512];
  va_list ap;
  if (!m || !m->logger || (!error && !m->logging)) return;
  va_start(ap, fmt);
  vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  m->logger(m->env, error ? fmi3Error : fmi3OK, error ? "logStatusError" : "logAll", buf);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                               size_t nCategories, const fmi3String categories[]) {
  if (!instance) return fmi3Error;
  ((@M@_inst *)instance)->logging = loggingOn ? 1 : 0;
  return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
  @M@_inst *m;
  if (!instantiationToken || strcmp(instantiationToken, @M@_TOKEN) != 0 || eventModeUsed) {
    if (logMessage)
      logMessage(instanceEnvironment, fmi3Error, "logStatusError", eventModeUsed
                 ? "this FMU has no event mode"
                 : "instantiationToken does not match this binary's modelDescription");
    return NULL;
  }
  m = (@M@_inst *)calloc(1, sizeof(@M@_inst));
  if (!m) return NULL;
  m->env = instanceEnvironment;
  m->logger = logMessage;
  strncpy(m->name, instanceName ? instanceName : "@M@", sizeof m->name - 1);
  m->logging = loggingOn ? 1 : 0;
  @M@_defaults(m);
  return m;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
  @M@_inst *m = (@M@_inst *)instance;
  if (!m || m->mode != @M@_INSTANTIATED) return fmi3Error;
  m->time = startTime;
  m->mode = @M@_INIT;
  return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
  @M@_inst *m = (@M@_inst *)instance;
  if (!m) return fmi3Error;
  return @M@_exit_init(m) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
  @M@_inst *m = (@M@_inst *)instance;
  return m && m->mode == @M@_STEP ? fmi3OK : fmi3Error;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
  @M@_inst *m = (@M@_inst *)instance;
  if (!m || m->mode == @M@_ERROR) return fmi3Error;
  m->mode = @M@_TERMINATED;
  return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
  @M@_inst *m = (@M@_inst *)instance;
  if (!m) return fmi3Error;
  @M@_defaults(m);
  return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
  @M@_inst *m = (@M@_inst *)instance;
  if (!m || m->mode == @M@_ERROR || nValues != nValueReferences) return fmi3Error;
  return @M@_get(m, valueReferences, nValueReferences, values) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[],
                          size_t nValues) {
  @M@_inst *m = (@M@_inst *)instance;
  if (!m || m->mode == @M@_ERROR || m->mode == @M@_TERMINATED
      || nValues != nValueReferences) return fmi3Error;
  return @M@_set(m, valueReferences, nValueReferences, values) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
  @M@_log((@M@_inst *)instance, 1, "fmi3GetNumberOfVariableDependencies: dependencies are "
          "listed in modelDescription.xml");
  return fmi3Error;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
  @M@_inst *m = (@M@_inst *)instance;
  int rc;
  if (!m || m->mode == @M@_ERROR) return fmi3Error;
  rc = @M@_do_step(m, currentCommunicationPoint, communicationStepSize);
  if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
  if (terminateSimulation) *terminateSimulation = fmi3False;
  if (earlyReturn) *earlyReturn = fmi3False;
  if (lastSuccessfulTime) *lastSuccessfulTime = m->time;
  return rc ? fmi3Error : fmi3OK;
}
"""

#: Headers of each version (before :data:`CORE_C`).
INCLUDES: dict[int, str] = {
    2: '#include "fmi2Functions.h"\n',
    3: '#include <stdlib.h>\n#include "fmi3Functions.h"\n',
}

#: Instance fields holding the environment's callbacks.
INST_ENV: dict[int, str] = {
    2: "fmi2CallbackFunctions cb;",
    3: "fmi3InstanceEnvironment env;\n  fmi3LogMessageCallback logger;",
}
