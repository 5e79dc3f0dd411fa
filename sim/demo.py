"""``vfa demo``: the whole tool chain on the main thesis case (Fig. 6-1b).

1. trim grid of the nonlinear model (``vfa.model.trim_grid``: the thesis' 25 points,
   eta0 = 10..12 deg step 0.5 x etadot0 = -0.2..0.2 deg/s step 0.1; the gain schedule
   interpolates in eta over the etadot0 = 0 points);
2. gain tables (``vfa.controller.tables``: rd1, rd2, rd3 designs at every grid point);
3. code generation (``vfa.codegen.prepare_library``: generated C of the scheduled
   controller and the closed loop, compiled with gcc, content-hash cached);
4. Fig. 6-1b (bumpy second-order actuators) with the baseline and the rd3 adaptive
   controller, gain-scheduled from the tables, run by the compiled closed loop
   (``backend="python"`` runs the NumPy reference instead);
5. figures (tracking, surfaces, rd3 parameters), ``summary.json`` (metrics of both runs,
   snapshot margins of rd3 at t = 0 and at the end).

Examples
--------
>>> DEMO_T_FINAL
600.0
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from vfa.controller.tables import write_tables
from vfa.model import build_model, trim_grid, write_trim_grid
from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.analysis.snapshot import snapshots_of_run
from vfa.sim.figures.plots import plot_run
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.compiled import loop_library
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.output import atomic_write, write_run
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.loop.stepsize import auto_dt, closed_loop_step_limit
from vfa.sim.scenarios.scenario import load_scenario

__all__ = ["demo", "DEMO_T_FINAL"]

#: Default simulated time of the demo (s): the thesis' full case. dt follows the RK4 limit
#: of the closed loop (5 ms with the current designs); the compiled loop needs ~1 s for
#: 600 s, the Python reference rd3 controller ~5 min.
DEMO_T_FINAL = 600.0


def _log(msg: str) -> None:
    print(f"[demo] {msg}", file=sys.stderr, flush=True)


def demo(out: Path, t_final: float | None = None, quick: bool = False,
         backend: str = "compiled", build_dir: Path | str = "build/codegen") -> dict[str, Any]:
    """Run the demo into ``out`` and return the summary dict."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    m = build_model("thesis")
    if quick:
        _log("1/5 trim grid at eta0 = [10, 11, 12] deg, etadot0 = 0 (--quick)")
        grid = trim_grid(m, (10.0, 11.0, 12.0), (0.0,))
    else:
        _log("1/5 trim grid: the thesis' 25 points (eta0 10..12 deg x etadot0 -0.2..0.2 deg/s)")
        grid = trim_grid(m)
    grid_path = write_trim_grid(out / "trim_grid.json", m, grid)
    _log("2/5 gain tables (rd1, rd2, rd3 at every grid point)")
    tables_path = write_tables(grid_path, out, verbose=False)
    sc = load_scenario("fig6-1b")
    sc = sc.replace(t_final=DEMO_T_FINAL if t_final is None else t_final)
    plant = build_plant(sc, model=m)
    ctrls = {kind: build_controller(sc, kind, tables=tables_path, model=m)
             for kind in ("baseline", "rd3")}
    summary: dict[str, Any] = {"scenario": sc.name, "runs": {}, "backend": backend}
    if backend == "compiled":
        _log("3/5 code generation (generated C, gcc; cached by content hash)")
        summary["codegen"] = {kind: str(loop_library(closed_loop(plant.model, c),
                                                     build_dir).shared)
                              for kind, c in ctrls.items()}
    else:
        _log("3/5 code generation: not used (backend = python)")
        summary["codegen"] = None
    runs = []
    for kind, ctrl in ctrls.items():
        _log(f"4/5 fig6-1b with {kind} (t_final = {sc.t_final:g} s, {backend} backend)")
        limit = closed_loop_step_limit(sc, ctrl, plant)
        run_sc = sc.replace(dt=auto_dt(limit, sc.log_dt)) if limit["dt_over_limit"] > 1 else sc
        _log(f"    dt = {run_sc.dt:.3g} s (RK4 limit {limit['rk4_dt_max']:.3g} s, fastest "
             f"closed-loop mode |lambda| = {limit['max_abs_eig']:.4g} 1/s)")
        res = simulate(run_sc, ctrl, backend=backend, plant=plant, build_dir=build_dir)
        met = compute_metrics(res)
        write_run(res, met, out / f"fig6-1b_{kind}", extra_meta={"tables": str(tables_path)})
        runs.append(res)
        summary["runs"][kind] = {k: met[k] for k in ("diverged", "diverged_reason",
                                                     "diverged_time", "success",
                                                     "settled_error", "wall_time_s", "dt",
                                                     "t_end")}
        _log(f"    {kind}: success={met['success']} diverged={met['diverged']} "
             f"settled={met['settled_error']}")
    rd3 = runs[-1]
    if not rd3.diverged:
        summary["snapshot_rd3"] = [s.summary() for s in snapshots_of_run(rd3, ctrls["rd3"])]
    _log("5/5 figures")
    figs = plot_run(runs, out, prefix="fig6-1b")
    summary["figures"] = [str(p) for p in figs]
    summary["trim_grid"] = str(grid_path)
    summary["tables"] = str(tables_path)
    atomic_write(out / "summary.json",
                 lambda p: p.write_text(json.dumps(summary, indent=2, default=str)))
    _log(f"done: {out / 'summary.json'}")
    return summary
