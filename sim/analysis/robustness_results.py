"""The generated robustness section of ``sim/RESULTS.md``: delay margin and noise response.

``python -m vfa.sim.analysis.robustness_results run --out DIR`` computes one
:func:`vfa.sim.analysis.robustness.robustness_row` per (case, controller) into ``DIR/rows.jsonl``
(resumable: rows already there are kept): the thesis scenarios with labels in RESULTS.md with
their labelled controllers plus the clairvoyant, and the first samples of the two actuator
campaigns with the campaign's controllers. ``... write DIR [--results sim/RESULTS.md]``
replaces the text between :data:`BEGIN` and :data:`END` (``make reproduce`` keeps it) and
draws ``robustness.png`` next to the results file (delay margin per controller per case;
RMS surface rate vs noise scale). What was run (t_final, bracket, resolution, samples) is
in the section.

Examples
--------
>>> keep_section("old\\n" + BEGIN + "\\nS\\n" + END + "\\n", "new\\n")
'new\\n\\n<!-- robustness:begin -->\\nS\\n<!-- robustness:end -->\\n'
"""

from __future__ import annotations

import argparse
import json
import traceback
from pathlib import Path

from vfa.sim.analysis.robustness import NOISE_SCALES, robustness_row
from vfa.sim.campaign.adapter import scenario_for
from vfa.sim.campaign.spec import load_spec
from vfa.sim.generated_header import Section, code_label, machine, today
from vfa.sim.scenarios.scenario import load_scenario

__all__ = ["BEGIN", "END", "THESIS_CASES", "CAMPAIGNS", "keep_section", "section",
           "write_section", "plot"]

#: The figure, next to the results file (linked from the section).
FIGURE = "robustness.png"

BEGIN = "<!-- robustness:begin -->"
END = "<!-- robustness:end -->"

#: Thesis scenarios with labels in RESULTS.md, their labelled controllers, and the clairvoyant.
THESIS_CASES: dict[str, tuple[str, ...]] = {
    "fig4-5a": ("baseline", "rd1", "clairvoyant"),
    "fig4-5b": ("baseline", "rd1", "clairvoyant"),
    "fig4-5c": ("rd1",),
    "fig5-1a": ("baseline", "rd1", "rd2", "clairvoyant"),
    "fig5-1b": ("baseline", "rd1", "rd2", "clairvoyant"),
    "fig5-1c": ("baseline", "rd1", "rd2", "clairvoyant"),
    "fig6-1a": ("baseline", "rd1", "rd3", "clairvoyant"),
    "fig6-1b": ("baseline", "rd1", "rd3", "clairvoyant"),
    "fig6-1c": ("baseline", "rd1", "rd3", "clairvoyant"),
}
#: The campaigns whose samples are studied.
CAMPAIGNS = ("actuators.toml", "actuators_first_order.toml")


#: The robustness section of sim/RESULTS.md (:class:`vfa.sim.generated_header.Section`).
SECTION = Section(BEGIN, END)
keep_section = SECTION.keep
write_section = SECTION.write


def tasks(samples: int, only: str = "all") -> list[tuple[str, str, str, dict]]:
    """``(case label, base scenario, controller, campaign parameters)`` of the study."""
    out = []
    if only in ("all", "thesis"):
        out += [(s, s, c, {}) for s, cs in THESIS_CASES.items() for c in cs]
    if only in ("all", "campaigns"):
        camp = Path(__file__).resolve().parents[1] / "campaigns"
        for f in CAMPAIGNS:
            spec = load_spec(camp / f)
            for i in range(samples):
                params = {k: v for k, v in spec.parameters_of(i).items() if k != "t_final"}
                out += [(f"{spec.name}#{i}", spec.scenario, c, params)
                        for c in spec.controllers]
    return out


def run(out: Path, *, t_final: float, hi: float, resolution: float, samples: int,
        only: str = "all", backend: str = "compiled", build_dir=None,
        cases: tuple[str, ...] = ()) -> None:
    """Compute the missing rows into ``out/rows.jsonl`` (module docstring); ``cases``: only
    the cases whose label starts with one of these."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "rows.jsonl"
    done = set()
    if path.is_file():
        done = {(r["case"], r["controller"]) for r in map(json.loads, path.read_text()
                                                           .splitlines())}
    for case, base, kind, params in tasks(samples, only):
        if (case, kind) in done or (cases and not case.startswith(cases)):
            continue
        sc = (scenario_for(base, params) if params else load_scenario(base))
        sc = sc.replace(t_final=min(t_final, sc.t_final))
        try:
            row = robustness_row(sc, kind, hi=hi, resolution=resolution, backend=backend,
                                 build_dir=build_dir)
        except Exception as exc:  # noqa: BLE001 - recorded in the row, the study goes on
            row = {"scenario": sc.name, "controller": kind, "t_final": sc.t_final,
                   "error": f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}",
                   "trace": traceback.format_exc(limit=3)}
        row.update(case=case, params=params, hi=hi, resolution=resolution,
                   measured=today(), machine=machine(), code=code_label())
        with path.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        print(f"{case} {kind}: {_dm(row)}", flush=True)


def _dm(row: dict) -> str:
    if "error" in row:
        return f"error ({row['error'][:60]})"
    d = row["delay_margin"]
    if d["last_success"] is None:
        return "fails undelayed"
    if d["first_failure"] is None:
        return f">= {d['hi']:g}"
    return f"[{d['last_success']:.3g}, {d['first_failure']:.3g})"


def _rms(row: dict) -> str:
    if "error" in row:
        return "-"
    return " / ".join(f"{max(n['rms_deg_s']):.3g}" + ("" if n["success"] else "*")
                      for n in row["noise"]["runs"])


def _rows(out: Path) -> list[dict]:
    return [json.loads(x) for x in (out / "rows.jsonl").read_text().splitlines() if x.strip()]


def section(out: Path) -> str:
    """The section text (markers included) from ``out/rows.jsonl``."""
    rows = _rows(out)
    tf = sorted({r["t_final"] for r in rows})
    his = sorted({r["hi"] for r in rows})
    res = sorted({r["resolution"] for r in rows})
    camp: dict[str, set] = {}
    for r in rows:
        if "#" in r["case"]:
            camp.setdefault(r["case"].split("#")[0], set()).add(r["case"])
    n_camp = ", ".join(f"{c} {len(v)}" for c, v in camp.items()) or "none"
    lines = [BEGIN, "## Robustness: time-delay margin and noise response", "",
             f"Generated by `python -m vfa.sim.analysis.robustness_results` (do not edit by hand). "
             f"Measured {', '.join(sorted({r['measured'] for r in rows}))} (UTC) on "
             f"{rows[0]['machine']['cpu']}, {rows[0]['machine']['cores']} cores (load "
             f"{rows[0]['machine']['load']} at the start of the first row); code "
             f"{', '.join(sorted({r['code'] for r in rows}))}.", "",
             f"**Reduced runs**: t_final {', '.join(f'{t:g}' for t in tf)} s (the scenarios' "
             "profile is 2990 s / 210 s; the success rule judges the command segments that "
             f"fit), compiled backend. Campaign samples: {n_camp} (the first samples of each "
             "spec, its controllers). Delay margin: pure input delay "
             "(`[plant] input_delay`, whole RK4 steps) by bisection on the product's success "
             f"rule, bracket [0, {', '.join(f'{h:g}' for h in his)}] s, stopped at "
             f"{', '.join(f'{x:g}' for x in res)} s; the entry is [last success, first "
             "failure); `>= hi`: succeeds at the bracket's end; `fails undelayed`: no margin. "
             "Noise response: RMS over the run of the largest surface rate (deg/s) with the "
             "sensor noise x " + ", ".join(f"{s:g}" for s in NOISE_SCALES) + " (`*`: that "
             "run fails); base = the scenario's `[noise] output_std`, else the reference "
             "0.05 (deg on angle channels) of `vfa.sim.analysis.noise_response`. Figure: "
             f"[{FIGURE}]({FIGURE}).", "",
             "| case | controller | delay margin (s) | probes | surface-rate RMS deg/s, noise "
             "x 1 / 3 / 10 | noise base | CPU s (wall s) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        nb = "-" if "error" in r else f"{r['noise']['base']:g} ({r['noise']['source']})"
        probes = "-" if "error" in r else str(len(r["delay_margin"]["probes"]))
        lines.append(f"| {r['case']} | {r['controller']} | {_dm(r)} | {probes} | {_rms(r)} | "
                     f"{nb} | {r.get('cpu_s', 0):.0f}"
                     + (f" ({r['wall_s']:.0f})" if "wall_s" in r else "") + " |")
    lines += ["", END]
    return "\n".join(lines)


def plot(out: Path, path: Path | None = None) -> Path:
    """``path`` (default ``out/robustness.png``): delay-margin brackets per case and
    controller; RMS surface rate vs noise scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in _rows(out) if "error" not in r]
    kinds = sorted({r["controller"] for r in rows})
    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5.5))
    width = 0.8 / max(1, len(kinds))
    for j, k in enumerate(kinds):
        for r in (r for r in rows if r["controller"] == k):
            d = r["delay_margin"]
            x = cases.index(r["case"]) + (j - (len(kinds) - 1) / 2) * width
            if d["last_success"] is None:
                ax1.plot(x, 0.0, "x", color=f"C{j}")
                continue
            if d["first_failure"] is None:  # succeeds at the bracket's end
                ax1.plot(x, d["hi"], "^", color=f"C{j}")
                continue
            top = d["first_failure"] if d["first_failure"] is not None else d["hi"]
            ax1.bar(x, top - d["last_success"], width, bottom=d["last_success"],
                    color=f"C{j}", alpha=0.8, label=k if r is not None else None)
        ax1.plot([], [], "s", color=f"C{j}", label=k)
    ax1.set_xticks(range(len(cases)), cases, rotation=70, fontsize=7)
    ax1.set_ylabel("delay margin bracket (s); x: fails undelayed, ^: >= bracket end")
    ax1.set_title("time-delay margin [last success, first failure)")
    handles, labels = ax1.get_legend_handles_labels()
    uniq = dict(zip(labels, handles, strict=False))
    ax1.legend([uniq[k] for k in kinds], kinds, fontsize=8)
    for j, k in enumerate(kinds):
        for r in (r for r in rows if r["controller"] == k):
            s = [n["scale"] for n in r["noise"]["runs"]]
            v = [max(n["rms_deg_s"]) for n in r["noise"]["runs"]]
            ax2.plot(s, v, "-o", color=f"C{j}", alpha=0.5, ms=3)
        ax2.plot([], [], "-o", color=f"C{j}", label=k)
    ax2.set_xscale("log")
    ax2.set_yscale("log")
    ax2.set_xlabel("sensor noise scale")
    ax2.set_ylabel("RMS surface rate, largest input (deg/s)")
    ax2.set_title("noise response (one line per case)")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    path = out / "robustness.png" if path is None else path
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (module docstring)."""
    ap = argparse.ArgumentParser(prog="python -m vfa.sim.analysis.robustness_results")
    sub = ap.add_subparsers(dest="what", required=True)
    r = sub.add_parser("run", help="compute the rows")
    r.add_argument("--out", required=True)
    r.add_argument("--t-final", type=float, default=2990.0)
    r.add_argument("--max-delay", type=float, default=1.0)
    r.add_argument("--resolution", type=float, default=0.05)
    r.add_argument("--samples", type=int, default=50)
    r.add_argument("--only", choices=("all", "thesis", "campaigns"), default="all")
    r.add_argument("--cases", default="", help="comma-separated case-label prefixes")
    r.add_argument("--build-dir", default="build/codegen")
    w = sub.add_parser("write", help="write the section and the figure")
    w.add_argument("out")
    w.add_argument("--results", default=str(Path(__file__).resolve().parents[1] / "RESULTS.md"))
    a = ap.parse_args(argv)
    if a.what == "run":
        run(Path(a.out), t_final=a.t_final, hi=a.max_delay, resolution=a.resolution,
            samples=a.samples, only=a.only, build_dir=a.build_dir,
            cases=tuple(c for c in a.cases.split(",") if c))
    else:
        results = Path(a.results)
        write_section(results, section(Path(a.out)))
        print(f"wrote {results} and {plot(Path(a.out), results.parent / FIGURE)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
