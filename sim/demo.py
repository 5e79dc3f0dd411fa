"""``vfa demo``: the whole tool chain on the main thesis case (Fig. 6-1b).

1. trim grid of the nonlinear model (``vfa.model.trim_grid``; eta0 = 10..12 deg step 0.5,
   etadot0 = 0, the design points the gain schedule interpolates in);
2. gain tables (``vfa.controller.tables``: rd1, rd2, rd3 designs at every grid point);
3. code generation: skipped (``vfa.codegen`` is a later issue) - reported in the summary;
4. Fig. 6-1b (bumpy second-order actuators) with the baseline and the rd3 adaptive
   controller, gain-scheduled from the tables;
5. figures (tracking, surfaces, rd3 parameters), ``summary.json`` (metrics of both runs,
   snapshot margins of rd3 at t = 0 and at the end).

Examples
--------
>>> DEMO_ETA0_DEG
(10.0, 10.5, 11.0, 11.5, 12.0)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = ["demo", "DEMO_ETA0_DEG", "DEMO_T_FINAL"]

DEMO_ETA0_DEG = (10.0, 10.5, 11.0, 11.5, 12.0)
#: Default simulated time of the demo (s): the thesis' full case. dt follows the RK4 limit
#: of the closed loop (5 ms with the current designs); the Python rd3 controller needs
#: ~20 min for 600 s - use ``--t-final`` for a shorter look.
DEMO_T_FINAL = 600.0


def _log(msg: str) -> None:
    import sys

    print(f"[demo] {msg}", file=sys.stderr, flush=True)


def demo(out: Path, t_final: float | None = None, quick: bool = False) -> dict[str, Any]:
    """Run the demo into ``out`` and return the summary dict."""
    from vfa.controller.tables import write_tables
    from vfa.model import build_model, trim_grid, write_trim_grid

    from .controllers import build_controller
    from .metrics import compute_metrics
    from .output import atomic_write, write_run
    from .plant import build_plant
    from .plots import plot_run
    from .scenario import load_scenario
    from .simulate import simulate
    from .snapshot import snapshots_of_run
    from .stepsize import auto_dt, closed_loop_step_limit

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    etas = (10.0, 11.0, 12.0) if quick else DEMO_ETA0_DEG
    _log(f"1/5 trim grid at eta0 = {list(etas)} deg, etadot0 = 0")
    m = build_model("thesis")
    grid = trim_grid(m, etas, (0.0,))
    grid_path = write_trim_grid(out / "trim_grid.json", m, grid)
    _log("2/5 gain tables (rd1, rd2, rd3 at every grid point)")
    tables_path = write_tables(grid_path, out, verbose=False)
    _log("3/5 code generation: skipped (vfa.codegen is not built yet; python backend used)")
    sc = load_scenario("fig6-1b")
    sc = sc.replace(t_final=DEMO_T_FINAL if t_final is None else t_final)
    plant = build_plant(sc, model=m)
    runs, ctrls, summary = [], {}, {"scenario": sc.name, "runs": {}, "codegen": "skipped"}
    for kind in ("baseline", "rd3"):
        _log(f"4/5 fig6-1b with {kind} (t_final = {sc.t_final:g} s)")
        ctrl = build_controller(sc, kind, tables=tables_path, model=m)
        limit = closed_loop_step_limit(sc, ctrl, plant)
        run_sc = sc.replace(dt=auto_dt(limit, sc.log_dt)) if limit["dt_over_limit"] > 1 else sc
        _log(f"    dt = {run_sc.dt:.3g} s (RK4 limit {limit['rk4_dt_max']:.3g} s, fastest "
             f"closed-loop mode |lambda| = {limit['max_abs_eig']:.4g} 1/s)")
        res = simulate(run_sc, ctrl, plant=plant)
        met = compute_metrics(res)
        write_run(res, met, out / f"fig6-1b_{kind}", extra_meta={"tables": str(tables_path)})
        runs.append(res)
        ctrls[kind] = ctrl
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
