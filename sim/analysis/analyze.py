"""``vfa analyze``: frequency-domain analysis and the thesis' figures of a design or of runs.

``vfa analyze design D.json [--compare D2.json ...] --out DIR``
    The design record's baseline vs its LQR (:mod:`vfa.controller.analysis.design_analysis`):
    ``fig4-2_spr_phase.png``, ``fig4-3_spr_phase_uncertain.png`` (plant with Theta*),
    ``fig4-4_loop_gain.png``, ``fig4-8_pole_zero.png``, ``fig4-9_gang_of_six.png``.
``vfa analyze snapshot RUN_DIR [--at T ...] --out DIR``
    Frozen-parameter snapshots of a ``vfa sim`` run at nominal, t = 0, each ``--at`` and the
    end (:mod:`vfa.sim.analysis.snapshot_analysis`; the run is replayed for its controller states):
    ``fig4-6b|5-3|6-5_<run>_snapshots.png``, ``fig6-4_<run>_vz.png``, the parameter norms with
    the instants marked ``fig4-6a|5-2|6-2_<run>_parameters.png``.
``vfa analyze run RUN_DIR [RUN_DIR ...] [--signal delta_a] --out DIR``
    The runs overlaid: ``<scenario>_tracking.png``, ``<scenario>_surfaces.png``, parameter
    norms per run, ``fig6-3_<scenario>_spectrum_<signal>.png`` (Fig. 6-3: the spectrum).
``vfa analyze sweep SWEEP_DIR|sweep.json --out DIR``
    ``fig6-7_mmstd.png`` from ``vfa sweep``'s ``sweep.json``.

Every mode writes ``DIR/analysis.json``: the numbers behind its figures (``design``:
``margins`` {gm_db, pm_deg, ...} at the plant input and per transfer of the gang of six
``omega``, ``sigma_max``, ``sigma_min``; ``snapshot``: the same per snapshot plus its poles)
and the list of figures.

Examples
--------
>>> import argparse
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers(dest="command"); register(sub)
>>> a = p.parse_args(["analyze", "snapshot", "run", "--at", "300", "--out", "o"])
>>> a.mode, a.at
('snapshot', [300.0])
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vfa.controller.analysis.design_analysis import analyze_design
from vfa.controller.design.designs import load_design
from vfa.controller.plants.plant import to_jsonable
from vfa.model.provenance import code_version, write_json_atomic
from vfa.sim.analysis.robustness import add_delay_margin_parser
from vfa.sim.analysis.snapshot_analysis import run_snapshots
from vfa.sim.analysis.spectrum import amplitude_spectrum, uniform_prefix
from vfa.sim.analysis.sweep import SweepPoint
from vfa.sim.figures.figure_style import Figure, figure_stem, plt, save, thesis_figure
from vfa.sim.figures.frequency_figures import (
    gang_of_six_figure,
    loop_gain_figure,
    pole_zero_figure,
    snapshots_figure,
    spr_phase_figure,
    vz_figure,
)
from vfa.sim.figures.plots import plot_surfaces, plot_tracking
from vfa.sim.figures.run_figures import (
    parameters_figure,
    run_signal,
    spectrum_figure,
    sweep_figure,
)
from vfa.sim.loop.replay import RunRecord, load_run, run_law
from vfa.sim.loop.simulate import law_layout

__all__ = ["register", "analyze_design_cmd", "analyze_snapshot_cmd", "analyze_run_cmd",
           "analyze_sweep_cmd"]


def register(subparsers: Any) -> None:
    """Add ``analyze`` (modes design, snapshot, run, sweep) to the ``vfa`` dispatcher."""
    p = subparsers.add_parser("analyze", help="frequency-domain analysis and thesis figures",
                              description=__doc__.split("\n\n")[1])
    modes = p.add_subparsers(dest="mode", metavar="MODE")
    modes.required = True
    d = modes.add_parser("design", help="margins, gang of six, SPR phase, poles/zeros of D.json")
    d.add_argument("design", help="design record of `vfa design`")
    d.add_argument("--compare", action="append", default=[], metavar="D2.json",
                   help="another design of the same plant to overlay (e.g. obltr), repeatable")
    d.add_argument("--out", required=True, help="output directory")
    d.set_defaults(func=analyze_design_cmd)
    s = modes.add_parser("snapshot", help="frozen-parameter snapshots of a run directory")
    s.add_argument("run", help="run directory of `vfa sim`")
    s.add_argument("--at", type=float, action="append", default=[], metavar="T",
                   help="snapshot instant (s), repeatable; t = 0 and the end are always taken")
    s.add_argument("--build-dir", default="build/codegen", help="codegen cache (compiled runs)")
    s.add_argument("--out", required=True, help="output directory")
    s.set_defaults(func=analyze_snapshot_cmd)
    r = modes.add_parser("run", help="tracking, surfaces, parameters, spectrum of runs")
    r.add_argument("runs", nargs="+", help="run directories of `vfa sim` (same scenario)")
    r.add_argument("--signal", default=None,
                   help="signal of the spectrum (Fig. 6-3): delta_e, delta_a, an input or a "
                        "measurement name (default delta_a, else the first input)")
    r.add_argument("--out", required=True, help="output directory")
    r.set_defaults(func=analyze_run_cmd)
    add_delay_margin_parser(modes)  # vfa.sim.analysis.robustness
    w = modes.add_parser("sweep", help="Fig. 6-7 from the sweep.json of `vfa sweep`")
    w.add_argument("sweep", help="sweep.json or the directory holding it")
    w.add_argument("--out", required=True, help="output directory")
    w.set_defaults(func=analyze_sweep_cmd)


def _write(out: Path, mode: str, source: Any, figures: list[Path], body: dict) -> Path:
    doc = {"mode": mode, "source": source, "figures": [p.name for p in figures],
           **to_jsonable(body), "meta": {"code_version": dict(code_version("vfa.sim"))}}
    path = write_json_atomic(out / "analysis.json", doc)
    print(f"wrote {path} and {len(figures)} figures: {', '.join(p.name for p in figures)}")
    return path


def _build_then_save(figures: list[tuple[Callable[[], Figure], Path]]) -> list[Path]:
    """Build every figure first, then write them: a figure that fails to build leaves no
    file behind (the built ones are closed and the error propagates)."""
    built: list[tuple[Figure, Path]] = []
    try:
        for make, path in figures:
            built.append((make(), path))
    except BaseException:
        for fig, _ in built:
            plt.close(fig)
        raise
    return [save(fig, path) for fig, path in built]


def analyze_design_cmd(args: argparse.Namespace) -> int:
    """Implementation of ``vfa analyze design`` (everything is computed before the first
    file is written: a failure writes nothing)."""
    record = load_design(args.design)
    a = analyze_design(record, compare=tuple(load_design(c) for c in args.compare))
    out = Path(args.out)
    todo: list[tuple[Callable[[], Figure], Path]] = [
        (lambda: loop_gain_figure(a), out / "fig4-4_loop_gain.png"),
        (lambda: gang_of_six_figure(a), out / "fig4-9_gang_of_six.png")]
    if a.pole_zero:
        todo += [(lambda: spr_phase_figure(a), out / "fig4-2_spr_phase.png"),
                 (lambda: pole_zero_figure(a), out / "fig4-8_pole_zero.png")]
    if any(c.label.endswith("uncertain") for c in a.spr):
        todo.append((lambda: spr_phase_figure(a, uncertain=True),
                     out / "fig4-3_spr_phase_uncertain.png"))
    body = a.to_dict()
    figs = _build_then_save(todo)
    _write(out, "design", {"design": args.design, "compare": args.compare}, figs, body)
    return 0


def _run_what(run: RunRecord) -> str:
    return f"{run.result.scenario.name}, {run.meta['controller']}"


def analyze_snapshot_cmd(args: argparse.Namespace) -> int:
    """Implementation of ``vfa analyze snapshot``."""
    run = load_run(args.run)
    law = run_law(run)
    snaps = run_snapshots(run, law, at=args.at, build_dir=args.build_dir)
    out, sc = Path(args.out), run.result.scenario
    stem = f"{sc.name}_{law.name}"
    figs = [save(snapshots_figure(snaps, thesis_figure(sc.figure, "snapshots"), _run_what(run)),
                 out / f"{figure_stem(thesis_figure(sc.figure, 'snapshots'), stem)}"
                       "_snapshots.png")]
    if any(s.vz is not None for s in snaps):
        figs.append(save(vz_figure(snaps, _run_what(run)),
                         out / f"{figure_stem(thesis_figure(sc.figure, 'vz'), stem)}_vz.png"))
    res = run.result
    res.extra["law_layout"] = law_layout(law)
    if res.params.size and res.params.shape[1]:
        times = [s.t for s in snaps if s.t is not None]
        name = figure_stem(thesis_figure(sc.figure, "parameters"), stem)
        figs.append(save(parameters_figure([res], instants=times), out / f"{name}_parameters.png"))
    _write(out, "snapshot", {"run": args.run, "at": args.at}, figs,
           {"scenario": sc.name, "controller": law.name,
            "snapshots": [s.to_dict() for s in snaps]})
    return 0


def analyze_run_cmd(args: argparse.Namespace) -> int:
    """Implementation of ``vfa analyze run``."""
    runs = [load_run(d) for d in args.runs]
    names = {r.result.scenario.name for r in runs}
    if len(names) > 1:
        raise ValueError(f"runs of different scenarios {sorted(names)}: overlay only runs of "
                         "one scenario")
    for r in runs:
        r.result.extra["law_layout"] = law_layout(run_law(r))
    res = [r.result for r in runs]
    if len({x.controller_name for x in res}) < len(res):  # same law twice: name the runs
        res = [dataclasses.replace(x, controller_name=f"{x.controller_name} [{r.directory.name}]")
               for x, r in zip(res, runs, strict=True)]
    out, sc = Path(args.out), res[0].scenario
    signal = args.signal or ("delta_a" if "u_a" in res[0].plant.u_names else
                             res[0].plant.u_names[0])
    figs = [plot_tracking(res, out / f"{sc.name}_tracking.png"),
            plot_surfaces(res, out / f"{sc.name}_surfaces.png")]
    adaptive = [r for r in res if r.params.size and r.params.shape[1]]
    if adaptive:
        name = figure_stem(thesis_figure(sc.figure, "parameters"), sc.name)
        figs.append(save(parameters_figure(adaptive), out / f"{name}_parameters.png"))
    name = figure_stem(thesis_figure(sc.figure, "spectrum"), f"{sc.name}_spectrum_{signal}")
    figs.append(save(spectrum_figure(res, signal), out / f"{name}.png"))
    spectra = {}
    for r, rec in zip(res, runs, strict=True):
        f, amp = amplitude_spectrum(*uniform_prefix(r.t, run_signal(r, signal)[0]))
        spectra[rec.directory.name] = {"controller": r.controller_name, "f_hz": f,
                                       "amplitude": amp}
    _write(out, "run", {"runs": args.runs}, figs,
           {"scenario": sc.name, "metrics": {r.directory.name: r.metrics for r in runs},
            "spectrum": {"signal": signal, "runs": spectra}})
    return 0


def _sweep_points(path: Path) -> list[SweepPoint]:
    path = path / "sweep.json" if path.is_dir() else path
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found (written by `vfa sweep`)")
    doc = json.loads(path.read_text())
    nan = float("nan")
    return [SweepPoint(**{k: (nan if v is None and k.startswith("mmstd") else v)
                          for k, v in row.items()}) for row in doc["points"]]


def analyze_sweep_cmd(args: argparse.Namespace) -> int:
    """Implementation of ``vfa analyze sweep``."""
    pts = _sweep_points(Path(args.sweep))
    out = Path(args.out)
    figs = [save(sweep_figure(pts), out / "fig6-7_mmstd.png")]
    _write(out, "sweep", {"sweep": args.sweep}, figs,
           {"points": [vars(p) for p in pts]})
    return 0
