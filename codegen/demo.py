"""The standalone C example ``controller_demo``: a closed-loop run without Python.

:func:`write_demo` writes ``controller_demo.c`` (a plain C99 ``main`` that evaluates the
commands in closed form at the RK4 stage times, runs the generated closed loop
``vfa_cl_<kind>_run`` in segments with stack-allocated buffers, and prints a summary) next
to a ``demo_scenario.h`` with the run's numbers (``static const`` data written by
``vfa.sim.embedded.c_demo``: initial state, run parameters, shaped step commands, sinusoid, gusts,
time grid), and links it against the library's static archive.

Examples
--------
>>> exe = write_demo(lib, header_text, "fig6-1b", "build/codegen")  # doctest: +SKIP
>>> subprocess.run([exe], capture_output=True, text=True).stdout  # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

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

/* shaped step command of channel j at time t (vfa.sim.scenarios.reference) */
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


def write_demo(lib: BuiltLibrary, header: str, scenario_name: str, out: str | Path) -> Path:
    """Write ``<out>/demo/`` (``demo_scenario.h`` = ``header``, ``controller_demo.c``) and
    build ``<out>/controller_demo`` against the library's static archive."""
    if lib.closed_loop_prefix is None:
        raise ValueError("the C demo needs a library with the closed loop (not controller-only)")
    out = Path(out)
    demo_dir = out / "demo"
    demo_dir.mkdir(parents=True, exist_ok=True)
    (demo_dir / "demo_scenario.h").write_text(header)
    src = T.render(DEMO_C, KIND=lib.kind, CLP=lib.closed_loop_prefix, SCENARIO=scenario_name)
    (demo_dir / "controller_demo.c").write_text(src)
    exe = out / "controller_demo"
    tmp = out / ".controller_demo.tmp"
    toolchain.link_executable([demo_dir / "controller_demo.c"], [lib.static], tmp,
                              include_dirs=[lib.include, demo_dir])
    tmp.rename(exe)
    return exe
