"""The standalone C example ``controller_demo``: a closed-loop scenario run without Python.

:func:`write_demo` writes ``demo_scenario.h`` (the scenario's numbers as ``static const``
data: initial state, run parameters, shaped step commands, sinusoid, gusts, time grid) and
``controller_demo.c`` (a plain C99 ``main`` that evaluates the commands in closed form at
the RK4 stage times, runs the generated closed loop ``vfa_cl_<kind>_run`` in segments with
stack-allocated buffers, and prints a summary), and links it against the static archive.

The demo covers noise-free scenarios (white noise comes from NumPy's generator, which the C
program does not reproduce); commands, sinusoids and gusts are evaluated in C with the
formulas of ``vfa.sim.reference`` / ``vfa.sim.disturbances``.

Examples
--------
>>> exe = write_demo(lib, scenario, controller, "build/codegen")  # doctest: +SKIP
>>> subprocess.run([exe], capture_output=True, text=True).stdout  # doctest: +SKIP
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import c_templates as T
from . import toolchain
from .build import BuiltLibrary

DEMO_C = r"""/* controller_demo.c - closed-loop run of the generated @KIND@ controller on the VFA,
 * scenario @SCENARIO@ (numbers in demo_scenario.h). Plain C99, no heap, no Python.
 * Build: gcc -std=c99 -O2 -I<src> controller_demo.c libvfa_@KIND@.a -lm
 * Output: one "key value" line per summary figure. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include "@CLP@.h"
#include "demo_scenario.h"

#define SEG (200L * DEMO_DECIM) /* steps per call of the driver */

/* shaped step command of channel j at time t (vfa.sim.reference) */
static double command(int j, double t) {
  double v = demo_cmd_initial[j];
  int k;
  for (k = 0; k < demo_cmd_count[j]; ++k) {
    double tk = demo_cmd_time[j][k], dk = demo_cmd_jump[j][k];
    if (t >= tk) v += DEMO_CMD_TAU > 0 ? dk * (1.0 - exp(-(t - tk) / DEMO_CMD_TAU)) : dk;
  }
  return v;
}

/* exogenous signals at time t: [z_cmd, sine_in, sine_out, gust] */
static void exogenous(double t, double *row) {
  int j;
  double s = sin(DEMO_SINE_OMEGA * t);
  memset(row, 0, sizeof(double) * @CLP@_NR);
  for (j = 0; j < DEMO_N_CMD; ++j) row[DEMO_R_ZCMD + j] = command(j, t);
  for (j = 0; j < DEMO_N_SIN; ++j) row[DEMO_R_SINE_IN + j] = demo_sine_in[j] * s;
  for (j = 0; j < DEMO_N_SOUT; ++j) row[DEMO_R_SINE_OUT + j] = demo_sine_out[j] * s;
  for (j = 0; j < DEMO_N_GUST; ++j) {
    double t0 = demo_gust[j][1], dur = demo_gust[j][2], amp = demo_gust[j][3];
    if (t0 <= t && t <= t0 + dur)
      row[DEMO_R_GUST + (int)demo_gust[j][0]] +=
          0.5 * amp * (1.0 - cos(2.0 * M_PI_DEMO * (t - t0) / dur));
  }
}

int main(void) {
  double r[(2 * SEG + 1) * @CLP@_NR];
  double noise[(SEG + 1) * (@CLP@_NN > 0 ? @CLP@_NN : 1)];
  double logbuf[(SEG / DEMO_DECIM + 2) * @CLP@_NLOG];
  @CLP@_work wk;
  double x[@CLP@_NX], xf[@CLP@_NX];
  double e_eta_max = 0.0, e_az_max = 0.0, e_eta_sq = 0.0, e_az_sq = 0.0, u_max = 0.0;
  long k0 = 0, n_rows = 0, n_logged, k_end, i;
  int why = VFA_RUN_COMPLETED, rc;
  clock_t c0 = clock();
  memcpy(x, demo_x0, sizeof(x));
  memset(noise, 0, sizeof(noise));
  while (k0 < DEMO_N_STEPS) {
    long n = DEMO_N_STEPS - k0 < SEG ? DEMO_N_STEPS - k0 : SEG;
    long j;
    for (j = 0; j <= 2 * n; ++j) {
      double t = (j % 2 == 0) ? (double)(k0 + j / 2) * DEMO_H
                              : (double)(k0 + j / 2) * DEMO_H + 0.5 * DEMO_H;
      exogenous(t, r + j * @CLP@_NR);
    }
    rc = @CLP@_run(x, demo_p, r, noise, DEMO_H, n, DEMO_DECIM, xf, logbuf, &n_logged, &k_end,
                   &why, &wk);
    if (rc != VFA_OK) {
      printf("error %d\n", rc);
      return 1;
    }
    for (i = (k0 == 0 ? 0 : 1); i < n_logged; ++i) {
      const double *row = logbuf + i * @CLP@_NLOG;
      double t = (double)(k0 + i * DEMO_DECIM) * DEMO_H;
      double e_eta = row[DEMO_LOG_Z] - command(0, t);
      double e_az = row[DEMO_LOG_Z + 1] - command(1, t);
      if (fabs(e_eta) > e_eta_max) e_eta_max = fabs(e_eta);
      if (fabs(e_az) > e_az_max) e_az_max = fabs(e_az);
      e_eta_sq += e_eta * e_eta;
      e_az_sq += e_az * e_az;
      if (fabs(row[DEMO_LOG_U]) > u_max) u_max = fabs(row[DEMO_LOG_U]);
      if (fabs(row[DEMO_LOG_U + 1]) > u_max) u_max = fabs(row[DEMO_LOG_U + 1]);
      ++n_rows;
    }
    memcpy(x, xf, sizeof(x));
    k0 += k_end;
    if (why != VFA_RUN_COMPLETED) break;
  }
  printf("scenario @SCENARIO@\n");
  printf("controller @KIND@\n");
  printf("steps %ld\n", k0);
  printf("t_end %.17g\n", (double)k0 * DEMO_H);
  printf("diverged %d\n", why != VFA_RUN_COMPLETED);
  printf("eta_deg %.17g\n", x[DEMO_IX_ETA] * 180.0 / M_PI_DEMO);
  printf("max_abs_error_eta_deg %.17g\n", e_eta_max * 180.0 / M_PI_DEMO);
  printf("rms_error_eta_deg %.17g\n", sqrt(e_eta_sq / (n_rows ? n_rows : 1)) * 180.0 / M_PI_DEMO);
  printf("max_abs_error_az %.17g\n", e_az_max);
  printf("rms_error_az %.17g\n", sqrt(e_az_sq / (n_rows ? n_rows : 1)));
  printf("max_abs_u_deg %.17g\n", u_max * 180.0 / M_PI_DEMO);
  for (i = 0; i < @CLP@_NX; ++i) printf("x_final[%ld] %.17g\n", i, x[i]);
  printf("cpu_seconds %.6f\n", (double)(clock() - c0) / CLOCKS_PER_SEC);
  return 0;
}
"""


def _arr(v) -> str:
    a = np.asarray(v, dtype=float).ravel()
    return "{" + (", ".join(repr(float(x)) for x in a) if a.size else "0.0") + "}"


def scenario_header(sc, pm, cmd, dist, x0: np.ndarray, p: np.ndarray, lib: BuiltLibrary,
                    log_layout: dict) -> str:
    """The scenario's numbers as C constants (``demo_scenario.h``)."""
    h = sc.dt
    n_steps = int(round(sc.t_final / h))
    every = int(round(sc.log_dt / h))
    kmax = max(max((len(t) for t in cmd.times), default=0), 1)
    times = [list(t) + [0.0] * (kmax - len(t)) for t in cmd.times]
    jumps = [list(j) + [0.0] * (kmax - len(j)) for j in cmd.jumps]
    exo = pm.exo_layout
    gusts = [list(g) for g in dist.gusts] or [[0.0, 0.0, 1.0, 0.0]]
    from vfa.model import STATE_NAMES

    lines = [
        "/* demo_scenario.h - generated by vfa codegen from scenario "
        f"{sc.name!r} (do not edit). */",
        "#ifndef DEMO_SCENARIO_H", "#define DEMO_SCENARIO_H",
        f"#define M_PI_DEMO {math.pi!r}",
        f"#define DEMO_H {h!r}", f"#define DEMO_N_STEPS {n_steps}L",
        f"#define DEMO_DECIM {every}L", f"#define DEMO_CMD_TAU {cmd.tau!r}",
        f"#define DEMO_N_CMD {len(cmd.channels)}", f"#define DEMO_CMD_MAX {kmax}",
        f"#define DEMO_SINE_OMEGA {dist.omega!r}",
        f"#define DEMO_N_SIN {dist.sine_input.size}",
        f"#define DEMO_N_SOUT {dist.sine_output.size}",
        f"#define DEMO_N_GUST {len(dist.gusts)}",
        f"#define DEMO_R_ZCMD {exo.slice('z_cmd').start}",
        f"#define DEMO_R_SINE_IN {exo.slice('sine_in').start}",
        f"#define DEMO_R_SINE_OUT {exo.slice('sine_out').start}",
        f"#define DEMO_R_GUST {exo.slice('gust').start}",
        f"#define DEMO_LOG_X {log_layout['X'].start}",
        f"#define DEMO_LOG_Z {log_layout['z'].start}",
        f"#define DEMO_LOG_U {log_layout['u'].start}",
        f"#define DEMO_IX_ETA {STATE_NAMES.index('eta')}",
        f"static const double demo_x0[{x0.size}] = {_arr(x0)};",
        f"static const double demo_p[{p.size}] = {_arr(p)};",
        f"static const double demo_cmd_initial[{len(cmd.channels)}] = {_arr(cmd.initial)};",
        f"static const int demo_cmd_count[{len(cmd.channels)}] = "
        "{" + ", ".join(str(len(t)) for t in cmd.times) + "};",
        f"static const double demo_cmd_time[{len(cmd.channels)}][{kmax}] = "
        "{" + ", ".join(_arr(t) for t in times) + "};",
        f"static const double demo_cmd_jump[{len(cmd.channels)}][{kmax}] = "
        "{" + ", ".join(_arr(j) for j in jumps) + "};",
        f"static const double demo_sine_in[{max(dist.sine_input.size, 1)}] = "
        f"{_arr(dist.sine_input)};",
        f"static const double demo_sine_out[{max(dist.sine_output.size, 1)}] = "
        f"{_arr(dist.sine_output)};",
        f"static const double demo_gust[{len(gusts)}][4] = "
        "{" + ", ".join(_arr(g) for g in gusts) + "};",
        "#endif", "",
    ]
    return "\n".join(lines)


def write_demo(lib: BuiltLibrary, sc, controller, out: str | Path) -> Path:
    """Write and build ``<out>/controller_demo`` for scenario ``sc`` and the library's kind.

    Raises
    ------
    ValueError
        If the scenario has white noise (not reproducible in C).
    """
    from vfa.model import build_model
    from vfa.sim.plant import build_plant, reference_trim

    from .run import envelope_values, stage_signals
    from .symbolic_plant import plant_model, plant_parameters

    if sc.plant.kind != "nonlinear":
        raise ValueError(f"the C demo runs the nonlinear plant; {sc.name!r} has plant kind "
                         f"{sc.plant.kind!r}")
    if sc.noise.input_std or sc.noise.output_std:
        raise ValueError(f"the C demo runs noise-free scenarios only; {sc.name!r} has white "
                         "noise (NumPy's generator is not reproduced in C)")
    out = Path(out)
    pm = plant_model(sc)
    plant = build_plant(sc)
    tp, lin = reference_trim(build_model(sc.plant.variant), sc.plant.eta0_deg,
                             sc.plant.etadot0_deg_s)
    _, dist, cmd = stage_signals(sc, plant, pm, 0, sc.dt)
    p = plant_parameters(pm, sc, tp, lin, envelope_values())
    x0 = np.concatenate([plant.x0, np.asarray(controller.initial_state(), dtype=float)])
    log_layout = {n: slice(a, b) for n, _s, a, b in lib.manifest["layout"]["log"]}
    demo_dir = out / "demo"
    demo_dir.mkdir(parents=True, exist_ok=True)
    (demo_dir / "demo_scenario.h").write_text(
        scenario_header(sc, pm, cmd, dist, x0, p, lib, log_layout))
    src = T.render(DEMO_C, KIND=lib.kind, CLP=lib.closed_loop_prefix, SCENARIO=sc.name)
    (demo_dir / "controller_demo.c").write_text(src)
    exe = out / "controller_demo"
    tmp = out / ".controller_demo.tmp"
    toolchain.link_executable([demo_dir / "controller_demo.c"], [lib.static], tmp,
                              include_dirs=[lib.include, demo_dir])
    tmp.rename(exe)
    return exe
