"""Regenerate ``sim/RESULTS.md``: the thesis outcome table, full-length runs, seed 1.

``python -m vfa.sim.reproduce [--out DIR] [--t-final T] [--cases fig5-1b,...]
[--tables PATH] [--no-snapshot] [--no-half-step] [--no-sweep]`` runs every (scenario,
controller) pair the thesis reports on, compares "success" with the thesis' statement and
writes the markdown tables: the thesis cases, the injected stress family
(``*-injected``, not the thesis' setup), the snapshot margins at t = 0, mid-run and the end
against nominal of fig5-1b rd2 (Fig. 5-3) and fig6-1b rd3 (Fig. 6-5), the spectrum of
delta_a of every fig6-1b run (Fig. 6-3) and the Fig. 6-7 sweep with and without sigma. The
file's header names the machine, the date of the runs and the code version
(:mod:`vfa.sim.generated_header`). Every run is repeated at ``dt / 2`` (column "dt/2"): a
label that changes with the step is a numerical artefact, not a result. Full runs take
minutes; CI tests use short runs.

Examples
--------
>>> [k for k, _ in CASES][:3]
['fig4-5a', 'fig4-5b', 'fig4-5c']
"""

from __future__ import annotations

import argparse
import json
import time
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
from vfa.controller.plants.plant import to_jsonable
from vfa.controller.runtime import KINDS
from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.analysis.robustness_results import keep_section as keep_robustness
from vfa.sim.analysis.snapshot import snapshot_margins
from vfa.sim.analysis.spectrum import band_rms, uniform_prefix
from vfa.sim.analysis.sweep import run_sweep
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.output import write_run
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.loop.stepsize import auto_dt, closed_loop_step_limit
from vfa.sim.scenarios.scenario import load_scenario

from .campaign.payoff_results import keep_section
from .generated_header import code_label, header, machine, today

__all__ = ["CASES", "INJECTED_CASES", "SNAPSHOTS", "SPECTRUM", "reproduce", "to_markdown",
           "main"]

#: (scenario, controllers) of the acceptance table.
CASES = (
    ("fig4-5a", ("baseline", "rd1")),
    ("fig4-5b", ("baseline", "rd1")),
    ("fig4-5c", ("rd1",)),
    ("fig5-1a", ("baseline", "rd1", "rd2")),
    ("fig5-1b", ("baseline", "rd1", "rd2")),
    ("fig5-1c", ("baseline", "rd1", "rd2")),
    ("fig6-1a", ("baseline", "rd1", "rd3")),
    ("fig6-1b", ("baseline", "rd1", "rd2", "rd3")),   # rd2: the comparison of Fig. 6-3
    ("fig6-1c", ("baseline", "rd1", "rd3")),
)
#: The stress family (injected Lambda*, Theta_p* on the nonlinear model; not the thesis').
INJECTED_CASES = tuple((f"{n}-injected", tuple(k for k in ks if (n, k) != ("fig6-1b", "rd2")))
                       for n, ks in CASES if n.startswith(("fig5", "fig6")))
#: (scenario, controller) -> thesis figure of its frozen-parameter snapshots.
SNAPSHOTS = {("fig5-1b", "rd2"): "5-3", ("fig6-1b", "rd3"): "6-5"}
#: Fig. 6-3: the spectrum of delta_a of every run of this scenario, in these bands (Hz):
#: below the command steps' prefilter corner (~0.08 Hz: following the commands), up to the
#: thesis' 5 Hz, above.
SPECTRUM = ("fig6-1b", "delta_a", (0.0, 0.1, 5.0, float("inf")))


def _three_snapshots(res: Any, ctrl: Any) -> list[Any]:
    """Nominal, ``t = 0``, mid-run and end-of-run snapshots (Fig. 6-5)."""
    i_mid = res.t.size // 2
    return snapshot_margins(res.scenario, ctrl, {
        "t=0": res.xc0, f"t={res.t[i_mid]:g}": res.xc[i_mid],
        f"t={res.t_end:g}": res.xc_final}, plant=res.plant)


def sweep_rows(backend: str = "compiled") -> list[dict[str, Any]]:
    """The Fig. 6-7 sweep (``fig6-6``'s ``[sweep]``: frequencies x sigma in {0, 0.001}) of
    rd3: per point the MMSTD of eta and delta_a (10 s window) and the outcome."""
    sc = load_scenario("fig6-6")
    pts = run_sweep(sc, lambda sigma: build_controller(sc, "rd3", sigma=sigma),
                    backend=backend)
    return [{"omega": p.frequency_rad_s, "sigma": p.sigma, "diverged": p.diverged,
             "mmstd_eta_deg": p.mmstd_eta_deg, "mmstd_delta_a_deg": p.mmstd_delta_a_deg}
            for p in pts]


def spectrum_row(res: Any) -> dict[str, Any]:
    """Fig. 6-3 for one run: the RMS of the aileron deflection delta_a (deg) carried by each
    band of :data:`SPECTRUM` over the logged run (a run that stopped: its uniformly logged
    part).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> t = np.arange(0.0, 100.0, 0.05)
    >>> d = np.radians(np.c_[0 * t, 2.0 * np.sin(2 * np.pi * 1.0 * t)])
    >>> res = SimpleNamespace(t=t, delta=d, plant=SimpleNamespace(u_names=("u_e", "u_a")))
    >>> [round(v, 6) for v in spectrum_row(res)["rms_deg"]]
    [0.0, 1.414214, 0.0]
    """
    _, signal, edges = SPECTRUM
    j = list(res.plant.u_names).index("u_a")
    t, x = uniform_prefix(res.t, np.degrees(res.delta[:, j]))
    return {"signal": signal, "bands_hz": list(edges), "t_logged": float(t[-1] - t[0]),
            "rms_deg": [band_rms(t, x, lo, hi) for lo, hi in pairwise(edges)]}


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
              snapshot: bool = True, max_steps: float = 2.0e6,
              decide_horizon: float = 60.0,
              kinds: list[str] | None = None,
              json_path: Path | None = None,
              backend: str = "compiled", half_step: bool = True) -> list[dict[str, Any]]:
    """Run the cases; return one row per run (and write trajectories under ``out``).

    ``backend="compiled"`` runs every case through the generated C loop (the same Functions
    as the Python backend).
    """
    rows = []
    host, date, code = machine(), today(), code_label()
    for name, run_kinds in CASES + INJECTED_CASES:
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
                                   "thesis": expected.get(kind), "measured": date,
                                   "machine": host, "code": code}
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
                if half_step:
                    half = compute_metrics(simulate(run_sc, ctrl, backend=backend, plant=plant,
                                                    dt=run_sc.dt / 2, check_dt=False))
                    row["half_step"] = {k: half[k] for k in ("success", "diverged_time",
                                                             "settled_error")}
                if snapshot and (name, kind) in SNAPSHOTS and not res.diverged:
                    row["snapshot"] = [s.summary() for s in _three_snapshots(res, ctrl)]
                if name == SPECTRUM[0]:
                    row["spectrum"] = spectrum_row(res)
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


def _half_cell(r: dict[str, Any]) -> str:
    """The dt/2 column: does the label survive halving the step?"""
    h = r.get("half_step")
    if not h:
        return "-"
    if h["success"] == r.get("success"):
        return "same"
    lab = "undecided" if h["success"] is None else ("success" if h["success"] else "fails")
    at = f" (diverged {h['diverged_time']:.1f} s)" if h.get("diverged_time") else ""
    return f"**{lab}**{at}"


def _case_table(rows: list[dict[str, Any]]) -> list[str]:
    lines = ["| scenario | controller | thesis | ours | agree | diverged | settled error "
             "(eta deg, A_z ft/s^2) | gamma | simulated (s) | dt (s) | dt/2 | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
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
            f"{div} | {_fmt_se(r.get('settled_error'))} | "
            f"{'-' if r.get('gamma') is None else format(r['gamma'], 'g')} | "
            f"{r.get('t_end') or 0:g} | {r.get('dt') or 0:.3g} | {_half_cell(r)} | "
            f"{r.get('wall_s', 0):.0f} |")
    return lines


def to_markdown(rows: list[dict[str, Any]], sweep: list[dict[str, Any]] | None = None,
                code: str | None = None) -> str:
    """The RESULTS.md tables, under a header naming the machine(s), date(s) and code
    version(s) of the runs (the rows' ``measured``, ``machine`` and ``code``; ``code``
    overrides the last).

    Examples
    --------
    >>> m = {"cpu": "CPU X", "cores": 2, "load": 1.0, "python": "3.11.7"}
    >>> row = {"scenario": "fig4-5a", "controller": "rd1", "thesis": True, "success": True,
    ...        "diverged": False, "settled_error": {"Az": 5.7e-05}, "gamma": 1000.0,
    ...        "t_end": 210.0, "dt": 0.005, "wall_s": 1.2, "measured": "2026-01-02",
    ...        "machine": m}
    >>> text = to_markdown([row], code="v1")
    >>> print(text.splitlines()[2][:88])
    Generated by `make reproduce` (do not edit by hand). Measured 2026-01-02 (UTC) on CPU X,
    >>> print(text.splitlines()[-1])
    | fig4-5a | rd1 | success | success | yes | no | Az 5.7e-05 | 1000 | 210 | 0.005 | - | 1 |
    """
    thesis = [r for r in rows if not r["scenario"].endswith("-injected")]
    injected = [r for r in rows if r["scenario"].endswith("-injected")]
    lines = [
        header("Simulator results: thesis outcomes (seed 1)", "make reproduce",
               measured=[r["measured"] for r in rows if r.get("measured")],
               machines=[r["machine"] for r in rows if r.get("machine")],
               code=code or ", ".join(dict.fromkeys(r["code"] for r in rows if r.get("code")))
               or None),
        "",
        "success = not "
        "diverged and every settled error (mean |z - z_cmd| over the last 10 s of each "
        "command segment) <= 5 % of the smallest command step (eta 1 deg, A_z 0.5 or 1 "
        "ft/s^2). The rules behind every quantity (LQR weights, adaptation gain, command "
        "profile, gains scheduled on measured eta, rd3 as Theorem 6.2 states it) are in "
        "sim/README.md \"Rules\"; they were fixed before these labels were looked at. "
        "Chapters 5-6: the nonlinear model plus the actuator anomaly, no injected "
        "uncertainty. Column dt/2: the same run at half the step (a label that changes is "
        "a step-size artefact). Nonlinear cases on the compiled backend. Discussion: "
        "sim/NOTES.md.",
        "",
        *_case_table(thesis),
    ]
    notes = [r for r in rows if "note" in r]
    if notes:
        lines += ["", "Runs shortened by the step budget (stiff closed loops):", ""]
        lines += [f"- {r['scenario']} {r['controller']}: {r['note']}" for r in notes]
    if injected:
        lines += ["", "## Stress family: injected Lambda*, Theta_p* (not the thesis' setup)", "",
                  "The Lambda*, Theta_p* printed after (5.31)/(6.89) added on top of the "
                  "nonlinear model (the text says the linearization at etadot0 = 0.2 deg/s "
                  "*can be approximated* with them; they are ~35 % of ||A_p|| and leave an "
                  "almost undamped short period; the thesis' scenarios are run without "
                  "them). Same rules, same profile.", "", *_case_table(injected)]
    for r in (r for r in rows if "snapshot" in r):
        fig = SNAPSHOTS.get((r["scenario"], r["controller"]), "?")
        lines += ["", f"## Snapshot margins, {r['scenario']} {r['controller']} (Fig. {fig})", "",
                  "| snapshot | stable | max Re(eig) (1/s) | GM (dB) | PM (deg) | r_S | r_T |",
                  "|---|---|---|---|---|---|---|"]
        for s in r["snapshot"]:
            lines.append(f"| {s['label']} | {s['stable']} | {s['max_real_eig']:.2g} | "
                         f"[{s['gm_db'][0]:.1f}, "
                         f"{s['gm_db'][1]:.1f}] | {s['pm_deg']:.1f} | {s['r_S']:.3f} | "
                         f"{s['r_T']:.3f} |")
    spectra = [r for r in rows if "spectrum" in r]
    if spectra:
        sp = spectra[0]["spectrum"]
        e = sp["bands_hz"]
        bands = [f">= {lo:g} Hz" if hi is None or hi == float("inf") else f"{lo:g}-{hi:g} Hz"
                 for lo, hi in pairwise(e)]   # an open top is None after a JSON dump
        lines += ["", f"## Spectrum of {sp['signal']}, {spectra[0]['scenario']} (Fig. 6-3)", "",
                  f"RMS (deg) of the {sp['signal']} deflection carried by each band (Parseval on "
                  "the logged run, mean removed; a run that stopped: its logged part). Below "
                  "0.1 Hz: following the filtered command steps. The thesis: rd3 needs more "
                  "effort than rd2 below 5 Hz.", "",
                  "| controller | logged (s) | " + " | ".join(bands) + " |",
                  "|---|---|" + "---|" * len(bands)]
        for r in spectra:
            s = r["spectrum"]
            lines.append(f"| {r['controller']} | {s['t_logged']:g} | "
                         + " | ".join(f"{v:.3g}" for v in s["rms_deg"]) + " |")
    if sweep:
        lines += ["", "## Fig. 6-7 sweep: rd3 on fig6-6, MMSTD (10 s window)", "",
                  "| omega (rad/s) | sigma | diverged | MMSTD eta (deg) | MMSTD delta_a (deg) |",
                  "|---|---|---|---|---|"]
        for p in sweep:
            lines.append(f"| {p['omega']:g} | {p['sigma']:g} | {p['diverged']} | "
                         f"{p['mmstd_eta_deg']:.3g} | {p['mmstd_delta_a_deg']:.3g} |")
    return "\n".join(lines) + "\n"


def _table_order(row: dict[str, Any]) -> tuple[int, int]:
    """Where a row stands in the tables: the order of :data:`CASES` (scenario, then
    controller), unknown ones last.

    Examples
    --------
    >>> rows = [{"scenario": "fig6-1b", "controller": "rd3"},
    ...         {"scenario": "fig6-1b", "controller": "rd2"}, {"scenario": "fig4-5a",
    ...         "controller": "rd1"}]
    >>> [(r["scenario"], r["controller"]) for r in sorted(rows, key=_table_order)]
    [('fig4-5a', 'rd1'), ('fig6-1b', 'rd2'), ('fig6-1b', 'rd3')]
    """
    for i, (name, kinds) in enumerate(CASES + INJECTED_CASES):
        if name == row["scenario"]:
            k = row["controller"]
            return i, kinds.index(k) if k in kinds else len(kinds)
    return len(CASES + INJECTED_CASES), 0


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(prog="python -m vfa.sim.reproduce")
    ap.add_argument("--out", default=None, help="write each run's metrics/trajectory here")
    ap.add_argument("--results", default=str(Path(__file__).with_name("RESULTS.md")))
    ap.add_argument("--t-final", type=float, default=None)
    ap.add_argument("--cases", default=None, help="comma-separated scenario names")
    ap.add_argument("--tables", default=None, help="gain-schedule tables.json")
    ap.add_argument("--no-snapshot", action="store_true")
    ap.add_argument("--no-half-step", action="store_true",
                    help="skip the dt/2 repetition of every run")
    ap.add_argument("--no-sweep", action="store_true", help="skip the Fig. 6-7 sweep")
    ap.add_argument("--max-steps", type=float, default=2.0e6,
                    help="RK4 step budget per run; longer runs are cut to --decide-horizon")
    ap.add_argument("--decide-horizon", type=float, default=60.0)
    ap.add_argument("--json", default=None, help="also dump the rows as JSON here")
    ap.add_argument("--kinds", default=None, help="comma-separated controllers to run")
    ap.add_argument("--backend", default="compiled", choices=("python", "compiled"),
                    help="backend of the nonlinear cases (chapter 4 always runs in Python)")
    ap.add_argument("--merge", nargs="*", default=None,
                    help="only merge these JSON row dumps into --results (no runs); a later "
                         "dump's (scenario, controller) row replaces an earlier one")
    ap.add_argument("--sweep-json", default=None,
                    help="the Fig. 6-7 sweep rows: written here by a run, read by --merge")
    a = ap.parse_args(argv)
    if a.merge is not None:
        merged = {(r["scenario"], r["controller"]): r
                  for f in a.merge for r in json.loads(Path(f).read_text())}
        rows = sorted(merged.values(), key=_table_order)
        sweep = json.loads(Path(a.sweep_json).read_text()) if a.sweep_json else None
        _write_results(Path(a.results), to_markdown(rows, sweep))
        print(f"wrote {a.results}")
        return 0
    rows = reproduce(Path(a.out) if a.out else None, a.t_final,
                     a.cases.split(",") if a.cases else None, a.tables, not a.no_snapshot,
                     a.max_steps, a.decide_horizon, a.kinds.split(",") if a.kinds else None,
                     Path(a.json) if a.json else None, a.backend, not a.no_half_step)
    sweep = None if a.no_sweep else sweep_rows(a.backend)
    if sweep is not None and a.sweep_json:
        Path(a.sweep_json).write_text(json.dumps(sweep, indent=1))
    _write_results(Path(a.results), to_markdown(rows, sweep))
    print(f"wrote {a.results}")
    return 0


def _write_results(path: Path, text: str) -> None:
    """Write the results file, keeping its generated payoff section
    (``vfa.sim.campaign.payoff_results``) and robustness section
    (``vfa.sim.analysis.robustness_results``)."""
    old = path.read_text() if path.is_file() else ""
    path.write_text(keep_robustness(old, keep_section(old, text)))


if __name__ == "__main__":
    raise SystemExit(main())
