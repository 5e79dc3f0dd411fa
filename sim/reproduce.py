"""Regenerate ``sim/RESULTS.md``: the thesis outcome table, full-length runs, seed 1.

``python -m vfa.sim.reproduce [--out DIR] [--t-final T] [--cases fig5-1b,...]
[--tables PATH] [--no-snapshot]`` runs every (scenario, controller) pair the thesis reports
on, compares "success" with the thesis' statement and writes the markdown table (plus the
Fig. 6-1b snapshot margins). Full runs take minutes; CI tests use short runs.

Examples
--------
>>> [k for k, _ in CASES][:3]
['fig4-5a', 'fig4-5b', 'fig4-5c']
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from vfa.controller.plant import to_jsonable
from vfa.controller.runtime import KINDS

from .controllers import build_controller
from .metrics import compute_metrics
from .output import write_run
from .plant import build_plant
from .scenario import load_scenario
from .simulate import simulate
from .snapshot import snapshots_of_run
from .stepsize import auto_dt, closed_loop_step_limit

__all__ = ["CASES", "reproduce", "main"]

#: (scenario, controllers) of the acceptance table.
CASES = (
    ("fig4-5a", ("baseline", "rd1")),
    ("fig4-5b", ("baseline", "rd1")),
    ("fig4-5c", ("rd1",)),
    ("fig5-1a", ("baseline", "rd1", "rd2")),
    ("fig5-1b", ("baseline", "rd1", "rd2")),
    ("fig5-1c", ("baseline", "rd1", "rd2")),
    ("fig6-1a", ("baseline", "rd1", "rd3")),
    ("fig6-1b", ("baseline", "rd1", "rd3")),
    ("fig6-1c", ("baseline", "rd1", "rd3")),
)


def _gamma_of(law: Any) -> float | None:
    """The adaptation gain the built law runs with (its first Gamma = gamma I)."""
    fields = KINDS[law.kind].gamma_fields
    return float(getattr(law.config, fields[0])) if fields else None


def _fmt_se(se: dict | None) -> str:
    if not se:
        return "-"
    return ", ".join(f"{k} {v:.3g}" for k, v in se.items())


def reproduce(out: Path | None = None, t_final: float | None = None,
              cases: list[str] | None = None, tables: str | None = None,
              snapshot: bool = True, max_steps: float = 4.0e5,
              decide_horizon: float = 60.0,
              kinds: list[str] | None = None,
              json_path: Path | None = None,
              backend: str = "compiled") -> list[dict[str, Any]]:
    """Run the cases; return one row per run (and write trajectories under ``out``).

    ``backend="compiled"`` runs every case through the generated C loop (the same Functions
    as the Python backend).
    """
    rows = []
    for name, run_kinds in CASES:
        if cases and name not in cases:
            continue
        sc = load_scenario(name)
        if t_final is not None:
            sc = sc.replace(t_final=t_final)
        plant = build_plant(sc)
        expected = sc.thesis_outcome
        for kind in run_kinds:
            if kinds and kind not in kinds:
                continue
            t0 = time.perf_counter()
            row: dict[str, Any] = {"scenario": name, "controller": kind,
                                   "thesis": expected.get(kind)}
            try:
                ctrl = build_controller(sc, kind, tables=tables)
                limit = closed_loop_step_limit(sc, ctrl, plant)
                run_sc = sc
                if limit["dt_over_limit"] > 1.0:
                    run_sc = sc.replace(dt=auto_dt(limit, sc.log_dt))
                n_steps = run_sc.t_final / run_sc.dt
                row["dt"] = run_sc.dt
                row["rk4_dt_max"] = limit["rk4_dt_max"]
                if n_steps > max_steps:
                    horizon = min(decide_horizon, max_steps * run_sc.dt)
                    row["note"] = (f"full run needs dt <= {limit['rk4_dt_max']:.2g} s "
                                   f"({n_steps:.2g} steps > budget {max_steps:.2g}); ran "
                                   f"{horizon:g} s only: a divergence decides 'fails', "
                                   "otherwise undecided")
                    run_sc = run_sc.replace(t_final=max(horizon, run_sc.dt))
                res = simulate(run_sc, ctrl, backend=backend, plant=plant)
                row["backend"] = backend
                row["gamma"] = _gamma_of(ctrl)
                met = compute_metrics(res)
                if "note" in row and not res.diverged:
                    met["success"] = None
                row.update({k: met[k] for k in ("success", "diverged", "diverged_reason",
                                                "diverged_time", "settled_error",
                                                "step_size", "max_abs_parameter", "t_end")})
                if snapshot and name == "fig6-1b" and kind == "rd3" and not res.diverged:
                    row["snapshot"] = [s.summary() for s in snapshots_of_run(res, ctrl)]
                if out is not None:
                    write_run(res, met, Path(out) / f"{name}_{kind}")
            except (RuntimeError, ValueError) as exc:
                row.update({"success": None, "error": str(exc)})
            row["wall_s"] = time.perf_counter() - t0
            row["t_final"] = sc.t_final
            rows.append(row)
            if json_path is not None:  # progressive dump: a long campaign keeps its rows
                Path(json_path).write_text(json.dumps(to_jsonable(rows), indent=1))
            print(json.dumps({k: row.get(k) for k in ("scenario", "controller", "thesis",
                                                      "success", "diverged_reason",
                                                      "settled_error", "wall_s")}),
                  flush=True)
    return rows


def to_markdown(rows: list[dict[str, Any]]) -> str:
    """The RESULTS.md table."""
    lines = [
        "# Simulator results: thesis outcomes (seed 1)",
        "",
        "Generated by `python -m vfa.sim.reproduce` (do not edit by hand). success = not "
        "diverged and every settled error (mean |z - z_cmd| over the last 10 s of each "
        "command segment) <= 5 % of the smallest command step (eta 1 deg, A_z 0.5 or 1 "
        "ft/s^2). Adaptation gains: every Gamma = gamma I, gamma per scenario "
        "(`[controller] gamma`, `gamma_rd2`, `gamma_rd3`; column gamma; sensitivity in "
        "sim/NOTES.md); nonlinear cases on the compiled backend; designs as built by "
        "`vfa.controller.tables.design_point` at the "
        "reference trim eta0 = 10 deg (fixed gains, no schedule) unless `--tables` is given. "
        "Discussion of the disagreements: sim/NOTES.md.",
        "",
        "| scenario | controller | thesis | ours | agree | diverged | settled error "
        "(eta deg, A_z ft/s^2) | gamma | simulated (s) | dt (s) | wall (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        th = r.get("thesis")
        ours = r.get("success")
        agree = "-" if th is None or ours is None else ("yes" if th == ours else "**NO**")
        div = (f"{r.get('diverged_reason')} at {r.get('diverged_time'):.1f} s"
               if r.get("diverged") else ("error: " + r["error"] if "error" in r else "no"))
        div = div.replace("|", "\\|")
        lines.append(
            f"| {r['scenario']} | {r['controller']} | "
            f"{'-' if th is None else ('success' if th else 'fails')} | "
            f"{'undecided' if ours is None else ('success' if ours else 'fails')} | {agree} | "
            f"{div} | "
            f"{_fmt_se(r.get('settled_error'))} | "
            f"{'-' if r.get('gamma') is None else format(r['gamma'], 'g')} | "
            f"{r.get('t_end') or 0:g} | "
            f"{r.get('dt') or 0:.3g} | {r.get('wall_s', 0):.0f} |")
    notes = [r for r in rows if "note" in r]
    if notes:
        lines += ["", "Runs shortened by the step budget (stiff closed loops):", ""]
        lines += [f"- {r['scenario']} {r['controller']}: {r['note']}" for r in notes]
    snaps = [r for r in rows if "snapshot" in r]
    for r in snaps:
        lines += ["", f"## Snapshot margins, {r['scenario']} {r['controller']}", "",
                  "| snapshot | stable | GM (dB) | PM (deg) | r_S | r_T |",
                  "|---|---|---|---|---|---|"]
        for s in r["snapshot"]:
            lines.append(f"| {s['label']} | {s['stable']} | [{s['gm_db'][0]:.1f}, "
                         f"{s['gm_db'][1]:.1f}] | {s['pm_deg']:.1f} | {s['r_S']:.3f} | "
                         f"{s['r_T']:.3f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(prog="python -m vfa.sim.reproduce")
    ap.add_argument("--out", default=None, help="write each run's metrics/trajectory here")
    ap.add_argument("--results", default=str(Path(__file__).with_name("RESULTS.md")))
    ap.add_argument("--t-final", type=float, default=None)
    ap.add_argument("--cases", default=None, help="comma-separated scenario names")
    ap.add_argument("--tables", default=None, help="gain-schedule tables.json")
    ap.add_argument("--no-snapshot", action="store_true")
    ap.add_argument("--max-steps", type=float, default=4.0e5,
                    help="RK4 step budget per run; longer runs are cut to --decide-horizon")
    ap.add_argument("--decide-horizon", type=float, default=60.0)
    ap.add_argument("--json", default=None, help="also dump the rows as JSON here")
    ap.add_argument("--kinds", default=None, help="comma-separated controllers to run")
    ap.add_argument("--backend", default="compiled", choices=("python", "compiled"),
                    help="backend of the nonlinear cases (chapter 4 always runs in Python)")
    ap.add_argument("--merge", nargs="*", default=None,
                    help="only merge these JSON row dumps into --results (no runs)")
    a = ap.parse_args(argv)
    if a.merge is not None:
        rows = [r for f in a.merge for r in json.loads(Path(f).read_text())]
        order = {n: i for i, (n, _) in enumerate(CASES)}
        rows.sort(key=lambda r: order.get(r["scenario"], 99))
        Path(a.results).write_text(to_markdown(rows))
        print(f"wrote {a.results}")
        return 0
    rows = reproduce(Path(a.out) if a.out else None, a.t_final,
                     a.cases.split(",") if a.cases else None, a.tables, not a.no_snapshot,
                     a.max_steps, a.decide_horizon, a.kinds.split(",") if a.kinds else None,
                     Path(a.json) if a.json else None, a.backend)
    Path(a.results).write_text(to_markdown(rows))
    print(f"wrote {a.results}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
