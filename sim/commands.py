"""``vfa sim``, ``vfa codegen``, ``vfa demo``, ``vfa sweep``: the simulator's sub-commands
(registered by ``sim/cli.py``).

``vfa sim SCENARIO --controller KIND [--backend python|compiled] [--design D.json]
[--t-final T] [--seed N] [--dt DT] [--tables PATH] [--plot] [--snapshot] [--out DIR]``
writes ``DIR/metrics.json`` and ``DIR/trajectory.npz`` (and PNG figures with ``--plot``);
on a terminal it shows the simulated time and rate on stderr (:mod:`vfa.sim.loop.progress`).

``vfa codegen --out DIR [--design D.json [--controller KIND]]``: the compiled libraries of
the scenario's controllers with their closed loops and ``controller_demo``, or (with
``--design``) the controller-only library of a design record for embedding; with
``--fmu OUT.fmu [--fmi 2|3]`` / ``--target T`` the FMU / flight-processor build
(:mod:`vfa.sim.embedded.codegen_export`).

``vfa demo --out DIR``: trim grid -> gain tables -> Fig. 6-1b (baseline vs rd3) with plots.

``vfa sweep [SCENARIO] [--controller rd3] [--backend compiled] --out DIR``: the Fig. 6-7
sinusoidal-disturbance sweep (``vfa.sim.analysis.sweep``): ``DIR/sweep.json`` and ``DIR/mmstd.png``.

Examples
--------
>>> import argparse
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers(dest="command")
>>> register(sub)
>>> p.parse_args(["sim", "fig4-5a", "--controller", "rd1", "--out", "o"]).controller
'rd1'
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from vfa.codegen.build import build_library
from vfa.codegen.held_step import check_sampled_law
from vfa.codegen.precision import check_single_law
from vfa.controller.design.designs import load_design
from vfa.controller.runtime import make_controller
from vfa.model.provenance import code_version, content_hash, write_json_atomic
from vfa.sim.analysis.delay_margin import with_input_delay
from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.analysis.snapshot import snapshots_of_run
from vfa.sim.analysis.sweep import run_sweep, sweep_grid
from vfa.sim.embedded import codegen_export
from vfa.sim.embedded.c_demo import build_c_demo
from vfa.sim.loop.clairvoyant import CLAIRVOYANT, clairvoyant_step
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.compiled import loop_library
from vfa.sim.loop.controllers import CONTROLLER_KINDS, THESIS_KINDS, build_controller, build_design
from vfa.sim.loop.ideal_reference import ideal_parameters
from vfa.sim.loop.output import atomic_write, write_run
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.progress import terminal_progress
from vfa.sim.loop.sampled import simulate_sampled
from vfa.sim.loop.simulate import simulate
from vfa.sim.loop.stepsize import StepSizeError, auto_dt, closed_loop_step_limit, step_size_message
from vfa.sim.scenarios.scenario import load_scenario

from .jsbsim.scenario import is_jsbsim_scenario

__all__ = ["register", "run_sim", "run_codegen", "run_demo", "run_sweep_cmd"]


def register(subparsers: Any) -> None:
    """Add ``sim`` and ``demo`` to the ``vfa`` dispatcher."""
    p = subparsers.add_parser(
        "sim", help="simulate a scenario in closed loop",
        description="Closed-loop simulation of a scenario (name of a shipped scenario or path "
                    "to a TOML file) with one controller; writes metrics.json and "
                    "trajectory.npz.")
    p.add_argument("scenario", help="scenario name (e.g. fig6-1b) or path to a .toml file")
    p.add_argument("--controller", required=True, choices=CONTROLLER_KINDS)
    p.add_argument("--ideal", action="store_true",
                   help="the law at its ideal parameters with adaptation off (gamma = 0), where "
                        "its matching conditions hold on the true plant (rd1; else an error "
                        "naming the failing condition)")
    p.add_argument("--backend", default="python", choices=("python", "compiled"))
    p.add_argument("--precision", default=None, choices=("double", "single"),
                   help="fly the generated controller library in this precision as a "
                        "sampled-data controller (inputs held over each step) against the "
                        "double-precision plant (vfa.sim.loop.sampled; needs --backend compiled)")
    p.add_argument("--allow-unvalidated-single", action="store_true",
                   help="allow --precision single for laws with exponential tuner groups "
                        "(rd3), refused by default")
    p.add_argument("--allow-unstable-sampled", action="store_true",
                   help="allow --precision for laws with exponential tuner groups (rd3 with "
                        "mu > 0) at a dt above the largest step at which they are known to "
                        "fly as sampled-data controllers (2 ms; vfa.codegen.held_step)")
    p.add_argument("--t-final", type=float, default=None, help="override t_final (s)")
    p.add_argument("--seed", type=int, default=None, help="override the noise seed")
    p.add_argument("--dt", default=None,
                   help="override the RK4 step (s), or 'auto' (0.8 x the RK4 stability limit "
                        "of the closed loop at t = 0)")
    p.add_argument("--tables", default=None, help="gain-schedule tables.json (vfa tables)")
    p.add_argument("--design", default=None,
                   help="design record D.json (vfa design) to use instead of the scenario's")
    p.add_argument("--sigma", type=float, default=None, help="sigma-modification (6.92)")
    p.add_argument("--gamma", type=float, default=None,
                   help="adaptation gain (every Gamma = gamma I); default: the scenario's")
    p.add_argument("--input-delay", type=float, default=None,
                   help="pure delay (s) between the command and the plant, whole steps dt "
                        "(sets [plant] input_delay)")
    p.add_argument("--plot", action="store_true", help="write PNG figures")
    p.add_argument("--snapshot", action="store_true",
                   help="add snapshot return-difference margins (t = 0, end) to metrics.json")
    p.add_argument("--no-dt-check", action="store_true",
                   help="run even when dt exceeds the RK4 limit of the closed loop at t = 0")
    p.add_argument("--build-dir", default="build/codegen",
                   help="cache of the generated libraries (--backend compiled)")
    p.add_argument("--out", default=None,
                   help="output directory (default out/<scenario>-<controller>)")
    p.set_defaults(func=run_sim)

    d = subparsers.add_parser(
        "demo", help="trim grid -> tables -> codegen -> compiled Fig. 6-1b (baseline vs rd3) "
        "-> plots")
    d.add_argument("--out", required=True, help="output directory")
    d.add_argument("--t-final", type=float, default=None,
                   help="simulated time (s); default 600 (the thesis' case)")
    d.add_argument("--backend", default="compiled", choices=("python", "compiled"),
                   help="closed-loop backend (default: generated C)")
    d.add_argument("--build-dir", default="build/codegen", help="codegen cache")
    d.add_argument("--quick", action="store_true", help="coarse trim grid (3 points)")
    d.set_defaults(func=run_demo)

    w = subparsers.add_parser(
        "sweep", help="Fig. 6-7: MMSTD of eta and delta_a against the disturbance frequency",
        description="Run the scenario once per (sine frequency, sigma) of its [sweep] table "
                    "(default fig6-6: 13 frequencies x sigma 0 / 0.001); writes sweep.json "
                    "and mmstd.png.")
    w.add_argument("scenario", nargs="?", default="fig6-6",
                   help="scenario with a [sweep] table (default fig6-6)")
    w.add_argument("--controller", default="rd3", choices=CONTROLLER_KINDS)
    w.add_argument("--backend", default="compiled", choices=("python", "compiled"))
    w.add_argument("--t-final", type=float, default=None, help="override t_final (s)")
    w.add_argument("--frequencies", default=None, help="comma-separated rad/s (override)")
    w.add_argument("--sigmas", default=None, help="comma-separated sigma values (override)")
    w.add_argument("--build-dir", default="build/codegen", help="codegen cache")
    w.add_argument("--out", required=True, help="output directory")
    w.set_defaults(func=run_sweep_cmd)

    c = subparsers.add_parser(
        "codegen", help="generate + compile the C controllers, closed loops and demo",
        description="Generate CasADi C for the scenario's controllers and closed loops (or, "
                    "with --design, a controller-only library of a design record), compile "
                    "it with gcc into shared/static libraries (cached by content hash), "
                    "check the embedded rules, and build the standalone demo.")
    c.add_argument("--out", default="build/codegen", help="build directory")
    c.add_argument("--design", default=None,
                   help="design record D.json: build only its controller library")
    c.add_argument("--controller", default=None, choices=CONTROLLER_KINDS,
                   help="law of the --design library (default: the record's kind)")
    c.add_argument("--tables", default=None, help="gain-schedule tables.json (vfa tables)")
    c.add_argument("--scenario", default="fig6-1b",
                   help="scenario whose plant and controllers are compiled")
    c.add_argument("--controllers", default=",".join(THESIS_KINDS),
                   help="comma-separated controller kinds")
    c.add_argument("--demo", default="rd3", help="controller kind of controller_demo")
    c.add_argument("--force", action="store_true", help="rebuild even when cached")
    codegen_export.add_arguments(c)
    c.set_defaults(func=run_codegen)


def _law(sc, args, opts):
    """The law of ``vfa sim``: from ``--design D.json`` (verified), else the scenario's (the
    compiled backend caches a schedule designed from the model in ``--build-dir``)."""
    design = load_design(args.design) if getattr(args, "design", None) else None
    cache = args.build_dir if getattr(args, "backend", None) == "compiled" else None
    return build_controller(sc, args.controller, tables=args.tables, design=design,
                            cache_dir=cache, **opts)


def run_sim(args: argparse.Namespace) -> int:
    """Implementation of ``vfa sim``."""
    precision = getattr(args, "precision", None)
    if precision is not None and args.backend != "compiled":
        raise ValueError("--precision flies the generated controller library: it needs "
                         "--backend compiled")
    if args.out is None:
        args.out = str(Path("out") / f"{Path(args.scenario).stem}-{args.controller}")
    if is_jsbsim_scenario(args.scenario):        # [plant] kind = "jsbsim" (vfa.sim.jsbsim)
        from .jsbsim.output import run_jsbsim_sim  # its loop and FDM: only for this plant

        return run_jsbsim_sim(args)
    # the compiled backend keeps its caches (validated scenario file, designed schedule) in
    # --build-dir: a run that finds them imports neither pydantic nor scipy
    cache = args.build_dir if args.backend == "compiled" else None
    sc = load_scenario(args.scenario, cache_dir=cache)
    changes = {k: v for k, v in (("t_final", args.t_final), ("seed", args.seed))
               if v is not None}
    if args.dt is not None and args.dt != "auto":
        dt = float(args.dt)
        changes["dt"] = dt
        changes["log_dt"] = max(1, round(sc.log_dt / dt)) * dt
    if changes:
        sc = sc.replace(**changes)
    if getattr(args, "input_delay", None) is not None:
        sc = with_input_delay(sc, args.input_delay)
    opts = {k: v for k, v in (("sigma", args.sigma), ("gamma", args.gamma)) if v is not None}
    plant = build_plant(sc)
    ideal = None
    if getattr(args, "ideal", False):  # the law at its ideal parameters, adaptation off
        design = (load_design(args.design) if args.design
                  else build_design(sc, args.controller, tables=args.tables))
        ideal = ideal_parameters(sc, args.controller, design)
        if ideal["failed"]:
            raise ValueError(f"--ideal: {ideal['failed']}")
        opts.update(gamma=0.0, **ideal["initial"])
    law = _law(sc, args, opts)
    if precision is not None and not args.allow_unstable_sampled:
        check_sampled_law(law, sc.dt)  # before any build (vfa.codegen.held_step)
    limit = closed_loop_step_limit(sc, law, plant)
    if args.dt == "auto":
        sc = sc.replace(dt=auto_dt(limit, sc.log_dt))
        limit = {**limit, "dt": sc.dt, "dt_over_limit": sc.dt / limit["rk4_dt_max"]}
    elif args.dt is None and args.controller == CLAIRVOYANT:  # its own step (clairvoyant.py)
        sc = clairvoyant_step(sc, limit)
        limit = {**limit, "dt": sc.dt, "dt_over_limit": sc.dt / limit["rk4_dt_max"]}
    if limit["dt_over_limit"] > 1.0 and not args.no_dt_check:
        raise StepSizeError(step_size_message(limit))
    if precision is not None:
        check_single_law(law, precision, args.allow_unvalidated_single)
        res = simulate_sampled(sc, law, precision=precision, plant=plant,
                               build_dir=args.build_dir,
                               allow_unvalidated=args.allow_unvalidated_single,
                               allow_unstable=True)
        progress = None
    else:
        progress = terminal_progress(f"{sc.name} {law.name} ({args.backend})")
        res = simulate(sc, law, backend=args.backend, plant=plant, build_dir=args.build_dir,
                       check_dt=False,  # checked above (--no-dt-check may skip it)
                       progress=progress)
    if progress is not None:
        progress.finish(res.t_end, sc.t_final)
    metrics = compute_metrics(res)
    metrics["step_limit"] = limit
    metrics["rules"] = dict(law.options.get("rules", {}))  # which rule set each parameter
    if ideal is not None:
        metrics["ideal"] = ideal
    if args.snapshot:
        metrics["snapshot"] = [s.summary() for s in snapshots_of_run(res, law)]
    out = Path(args.out)
    extra = {"backend": args.backend, "tables": args.tables, "design": args.design,
             "controller_options": opts, "precision": precision}
    paths = write_run(res, metrics, out, extra_meta=extra)
    if args.plot:
        from vfa.sim.figures.plots import (
            plot_run,  # matplotlib only when a figure is drawn (issue 17)
        )

        plot_run([res], out)
    summary = {k: metrics[k] for k in ("scenario", "controller", "diverged", "success",
                                       "settled_error")}
    print(json.dumps(summary))
    print(f"wrote {paths['metrics']} and {paths['trajectory']}")
    return 0


def run_codegen(args: argparse.Namespace) -> int:
    """Implementation of ``vfa codegen`` (see :func:`register`)."""
    out = Path(args.out)
    if codegen_export.wants_export(args):  # --fmu / --target
        return codegen_export.run_export(args)
    if args.design:
        return _codegen_design(args, out)
    sc = load_scenario(args.scenario)
    kinds = [k.strip() for k in args.controllers.split(",") if k.strip()]
    unknown = [k for k in kinds if k not in CONTROLLER_KINDS]
    if unknown:
        raise ValueError(f"unknown controller kind(s) {unknown}; choose from "
                         f"{list(CONTROLLER_KINDS)}")
    plant = build_plant(sc)
    built, laws = {}, {}
    for kind in kinds:
        law = build_controller(sc, kind, tables=args.tables)
        lib = loop_library(closed_loop(plant.model, law, cache_dir=out), out, force=args.force)
        built[kind], laws[kind] = lib, law
        m = lib.manifest
        print(f"codegen {kind}: {lib.directory} (n_xc = {m['controller_sizes']['NXC']}, "
              f"closed-loop step {m['n_instructions']['closed_loop']['step']} instructions)")
    demo_kind = args.demo if args.demo in built else next(iter(built))
    exe = build_c_demo(sc, laws[demo_kind], out, build_dir=out)
    print(f"codegen demo: {exe} ({demo_kind} on {sc.name})")
    index = {"scenario": sc.name, "tables": args.tables,
             "demo": {"kind": demo_kind, "path": str(exe)},
             "libraries": {k: _lib_entry(v) for k, v in built.items()}}
    atomic_write(out / "index.json",
                 lambda p: p.write_text(json.dumps(index, indent=1, sort_keys=True)))
    return 0


def _lib_entry(lib) -> dict:
    return {"directory": str(lib.directory), "shared": str(lib.shared),
            "static": str(lib.static), "include": str(lib.include), "key": lib.key}


def _codegen_design(args: argparse.Namespace, out: Path) -> int:
    """``vfa codegen --design D.json``: the controller-only library of a design record."""
    record = load_design(args.design)
    own = getattr(record, "kind", None) or getattr(record, "name", None)  # RdDesign: name
    kind = args.controller or (own if own in CONTROLLER_KINDS else "baseline")
    if kind not in CONTROLLER_KINDS:
        raise ValueError(f"unknown controller kind {kind!r}; choose from {list(CONTROLLER_KINDS)}")
    law = make_controller(kind, record)
    lib = build_library(kind, law, None, out, force=args.force)
    print(f"codegen {kind}: {lib.directory} (controller only, n_xc = {law.n_xc}; header "
          f"{lib.include / ('vfa_' + kind + '.h')}, y = {', '.join(law.y_names)}, "
          f"u = {', '.join(law.u_names)})")
    return 0


def run_demo(args: argparse.Namespace) -> int:
    """Implementation of ``vfa demo`` (see :mod:`vfa.sim.demo`)."""
    from .demo import demo  # imports matplotlib (plots): only for this command

    demo(Path(args.out), t_final=args.t_final, quick=args.quick, backend=args.backend,
         build_dir=args.build_dir)
    return 0


def _floats(text: str | None, what: str) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--{what} must be comma-separated numbers, got {text!r}") from None


def run_sweep_cmd(args: argparse.Namespace) -> int:
    """Implementation of ``vfa sweep``."""
    sc = load_scenario(args.scenario)
    if args.t_final is not None:
        sc = sc.replace(t_final=args.t_final)
    if not sc.sweep and args.frequencies is None:
        raise ValueError(f"scenario {sc.name!r} has no [sweep] table; pass --frequencies")
    freqs, sigmas, _ = sweep_grid(sc, _floats(args.frequencies, "frequencies"),
                                  _floats(args.sigmas, "sigmas"))
    design = build_design(sc, args.controller)
    n = len(freqs) * len(sigmas)
    print(f"[sweep] {sc.name}, {args.controller}, {n} runs of {sc.t_final:g} s "
          f"({args.backend} backend)", file=sys.stderr)
    t0 = time.perf_counter()
    pts = run_sweep(sc, lambda s: build_controller(sc, args.controller, design=design,
                                                   **({"sigma": s} if s else {})),
                    frequencies=freqs, sigmas=sigmas, backend=args.backend,
                    build_dir=args.build_dir)
    wall = time.perf_counter() - t0
    rows = [{k: (None if isinstance(v, float) and not np.isfinite(v) else v)
             for k, v in dataclasses.asdict(p).items()} for p in pts]
    config = {"scenario": sc.to_dict(), "controller": args.controller,
              "backend": args.backend, "frequencies": freqs, "sigmas": sigmas}
    doc = {"meta": {"config": config, "code_version": dict(code_version("vfa.sim")),
                    "content_hash": content_hash(rows)},
           "points": rows, "wall_time_s": wall}
    out = Path(args.out)
    write_json_atomic(out / "sweep.json", doc)
    from vfa.sim.figures.plots import plot_sweep

    plot_sweep(pts, out / "mmstd.png", title=f"{sc.name}: {args.controller}, MMSTD (Fig. 6-7)")
    left = sum(p.diverged for p in pts)
    print(f"wrote {out / 'sweep.json'} and {out / 'mmstd.png'} ({len(pts)} runs in "
          f"{wall:.1f} s; {left} left the envelope)")
    return 0
