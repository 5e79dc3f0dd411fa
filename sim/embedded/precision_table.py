"""The single- vs double-precision table of codegen/README.md, measured in closed loop.

One idea: ``python -m vfa.sim.embedded.precision_table`` flies each case's controller library as a
sampled-data controller (:func:`vfa.sim.loop.sampled.simulate_sampled`) in double and in single
precision against the double-precision plant, next to the simulator's own compiled run, and
writes the table (tracking metrics, success label, largest surface-command difference)
between the ``<!-- precision-table -->`` markers of codegen/README.md under a header naming
the command, machine, date and code version (:mod:`vfa.sim.generated_header`).

Cases (:data:`CASES`): the thesis' fig6-1b rd3 and fig4-5b rd1 runs over 2990 s (fig4-5b's
shipped ``t_final`` is 210 s; 2990 s is set here). The sampled loops step at the law's
sampled-data step (:func:`vfa.codegen.held_step.sampled_step`: rd3 at 2 ms, the largest step
at which it is known to fly, with the first-order hold of ``y``; rd1 at the scenario's
``dt``), the simulator at the scenario's ``dt``; every run is logged on the common grid (the
least common multiple of the two steps). rd3 in single precision needs
``allow_unvalidated`` (its tuner groups are refused by default); that is what is measured.

Examples
--------
>>> replace_block("a\\n<!-- precision-table -->\\nold\\n<!-- /precision-table -->\\nb", "new")
'a\\n<!-- precision-table -->\\nnew\\n<!-- /precision-table -->\\nb'
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from vfa.codegen.held_step import sampled_step
from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.generated_header import code_label, header, machine, today
from vfa.sim.loop.controllers import build_controller, build_design
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.sampled import simulate_sampled
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario

__all__ = ["CASES", "measure", "table", "replace_block", "main"]

#: (scenario, controller, t_final s)
CASES: tuple[tuple[str, str, float], ...] = (("fig6-1b", "rd3", 2990.0),
                                             ("fig4-5b", "rd1", 2990.0))
README = Path(__file__).resolve().parents[2] / "codegen" / "README.md"
_BEGIN, _END = "<!-- precision-table -->", "<!-- /precision-table -->"


def _summary(res) -> dict:
    m = compute_metrics(res)
    return {"success": m["success"], "diverged": m["diverged"], "t_end": m["t_end"],
            "settled_error": m["settled_error"], "tracking_rms": m["tracking_rms"],
            "max_abs_u": float(np.abs(res.u).max())}


def measure(scenario: str, kind: str, t_final: float, build_dir: str | None = None) -> dict:
    """The runs of one case: the simulator's compiled run, the sampled-data loop with the
    double and with the single-precision library; summaries and the largest differences
    of the surface commands (on the common log grid, module docstring)."""
    sc = load_scenario(scenario).replace(t_final=t_final)
    plant = build_plant(sc)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        law = build_controller(sc, kind, design=build_design(sc, kind))
        h = sampled_step(law, sc.dt)
        log = math.lcm(round(sc.dt * 1e6), round(h * 1e6)) / 1e6
        runs = {"compiled": simulate(sc.replace(log_dt=log), law, backend="compiled",
                                     plant=plant, build_dir=build_dir)}
        for prec in ("double", "single"):
            c0 = time.process_time()
            runs[prec] = simulate_sampled(sc.replace(dt=h, log_dt=log), law, precision=prec,
                                          plant=plant, build_dir=build_dir,
                                          allow_unvalidated=True)
            runs[prec].extra["cpu_s"] = time.process_time() - c0
    n = min(r.u.shape[0] for r in runs.values())
    du = np.abs(runs["single"].u[:n] - runs["double"].u[:n])
    dc = np.abs(runs["double"].u[:n] - runs["compiled"].u[:n])
    return {"scenario": scenario, "controller": kind, "t_final": t_final, "dt": sc.dt,
            "h": h, "log_dt": log, "cpu_s": {k: runs[k].extra.get("cpu_s") for k in runs},
            "runs": {k: _summary(r) for k, r in runs.items()},
            "max_du_single_double": du.max(axis=0).tolist(),
            "t_max_du": float(runs["single"].t[int(np.argmax(du.max(axis=1)))]),
            "max_du_double_compiled": dc.max(axis=0).tolist(),
            "u_names": list(law.u_names), "measured": today(), "machine": machine(),
            "code": code_label()}


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, dict):
        return " / ".join(_fmt(x) for x in v.values())
    if isinstance(v, bool):
        return "success" if v else "fail"
    return f"{v:.6g}"


def table(rows: list[dict]) -> str:
    """The markdown block (header + table) of measured ``rows``."""
    head = header("Single vs double precision in closed loop",
                  "python -m vfa.sim.embedded.precision_table",
                  measured=[r["measured"] for r in rows],
                  machines=[r["machine"] for r in rows], code=rows[0]["code"])
    head = "##" + head  # a section of codegen/README.md: '### ...'
    out = [head, "",
           "| run | loop | label | settled error (per channel) | tracking RMS | max \\|u\\| |"
           " largest difference of the surface commands (rad) |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        name = (f"{r['scenario']} {r['controller']} ({r['t_final']:g} s, simulator dt "
                f"{r['dt']:g}, sampled h {r.get('h', r['dt']):g})")
        for loop, label in (("compiled", "simulator (compiled)"),
                            ("double", "sampled, library double"),
                            ("single", "sampled, library single")):
            s = r["runs"][loop]
            lab = "diverged" if s["diverged"] else _fmt(s["success"])
            du = {"single": "vs double: " + " / ".join(f"{v:.2g}" for v in
                                                    r["max_du_single_double"])
                  + f" (at {r['t_max_du']:g} s)",
                  "double": "vs compiled: " + " / ".join(
                      f"{v:.2g}" for v in r["max_du_double_compiled"]),
                  "compiled": ""}[loop]
            out.append(f"| {name} | {label} | {lab} | {_fmt(s['settled_error'])} | "
                       f"{_fmt(s['tracking_rms'])} | {s['max_abs_u']:.6g} | {du} |")
    return "\n".join(out)


def replace_block(text: str, block: str) -> str:
    """``text`` with the part between the precision-table markers replaced by ``block``."""
    a, b = text.index(_BEGIN), text.index(_END)
    return text[:a + len(_BEGIN)] + "\n" + block + "\n" + text[b:]


def main(argv: list[str] | None = None) -> int:
    """Measure every case, write the JSON record (``--json``) and the README block."""
    ap = argparse.ArgumentParser(prog="python -m vfa.sim.embedded.precision_table")
    ap.add_argument("--json", nargs="+", default=["build/precision_table.json"],
                    help="record written (or, with --from-json, the records read)")
    ap.add_argument("--only", default=None, help="measure only this scenario's case")
    ap.add_argument("--readme", default=str(README))
    ap.add_argument("--from-json", action="store_true",
                    help="do not run: rewrite the README block from the --json records")
    args = ap.parse_args(argv)
    if args.from_json:
        rows = [r for f in args.json for r in json.loads(Path(f).read_text())]
    else:
        cases = [c for c in CASES if args.only in (None, c[0])]
        if not cases:
            raise SystemExit(f"--only {args.only}: no such case in {[c[0] for c in CASES]}")
        rows = [measure(*c) for c in cases]
        Path(args.json[0]).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json[0]).write_text(json.dumps(rows, indent=1))
    readme = Path(args.readme)
    readme.write_text(replace_block(readme.read_text(), table(rows)))
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
