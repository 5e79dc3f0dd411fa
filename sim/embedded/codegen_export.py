"""``vfa codegen --fmu OUT.fmu`` and ``vfa codegen --target T``: the controller as an FMU
and as a flight-processor build (``vfa.codegen.fmu``, ``vfa.codegen.cross``).

The law is the design record's (``--design D.json [--controller KIND]``, step ``--step``,
default 0.005 s) or the scenario's gain-table law (``--scenario``, default fig6-1b;
``--controller``, default rd3; ``--tables``; step = the scenario's ``dt``). A law with
exponential tuner groups (rd3 with normalised tuners) is known to fly as a sampled-data
controller only up to :data:`vfa.codegen.held_step.H_FLIES` (2 ms): a larger ``--step`` is
refused, and a larger default step is replaced by it, named in the FMU's description and
in the printed line (so ``vfa codegen --fmu OUT.fmu``, fig6-1b rd3, exports at 2 ms;
:func:`vfa.codegen.held_step.sampled_step`). The VFA signal
units (:data:`SIGNAL_UNITS`) are written into the modelDescription.

Examples
--------
>>> SIGNAL_UNITS["Az"]
'ft/s2'
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from vfa.codegen.cross import TARGETS, cross_build
from vfa.codegen.fmu import export_fmu
from vfa.codegen.held_step import H_FLIES, check_sampled_law, sampled_step
from vfa.codegen.precision import PRECISIONS
from vfa.controller.design.designs import load_design
from vfa.controller.runtime import make_controller
from vfa.model.provenance import code_version, content_hash, write_json_atomic
from vfa.sim.loop.controllers import CONTROLLER_KINDS, build_controller
from vfa.sim.scenarios.scenario import load_scenario

__all__ = ["add_arguments", "wants_export", "run_export", "SIGNAL_UNITS"]

#: Units of the VFA's controller signals (rad, rad/s, ft/s^2) for the FMU.
SIGNAL_UNITS: dict[str, str] = {"q": "rad/s", "eta": "rad", "Az": "ft/s2", "u_e": "rad",
                                "u_a": "rad", "delta_e": "rad", "delta_a": "rad"}


def add_arguments(c: argparse.ArgumentParser) -> None:
    """Add ``--fmu``, ``--fmi``, ``--target``, ``--precision``, ``--step`` to ``vfa
    codegen``."""
    c.add_argument("--fmu", default=None, help="write a co-simulation FMU (OUT.fmu)")
    c.add_argument("--fmi", type=int, default=2, choices=(2, 3), help="FMI version of --fmu")
    c.add_argument("--target", default=None, choices=sorted(TARGETS),
                   help="cross-compile the flight controller (zig cc) into --out")
    c.add_argument("--precision", default="double", choices=sorted(PRECISIONS),
                   help="controller arithmetic of --fmu / --target")
    c.add_argument("--step", type=float, default=None,
                   help="controller step = FMU communication step (s); default: the "
                        "scenario's dt, 0.005 for --design; for rd3 with normalised tuners "
                        "at most and by default 0.002 (vfa.codegen.held_step)")
    c.add_argument("--allow-unstable-sampled", action="store_true",
                   help="build --fmu / --target for a law with exponential tuner groups (rd3 "
                        "with mu > 0) at a --step above the largest step at which it is "
                        "known to fly as a sampled-data controller (vfa.codegen.held_step)")


def wants_export(args: argparse.Namespace) -> bool:
    """True when ``vfa codegen`` is asked for an FMU or a cross build."""
    if (args.precision != "double" or args.step is not None) and not (args.fmu or args.target):
        raise ValueError("--precision and --step apply to --fmu or --target (the ctypes "
                         "library of vfa codegen is double precision)")
    return bool(args.fmu or args.target)


def _law_and_step(args: argparse.Namespace):
    if args.design:
        record = load_design(args.design)
        own = getattr(record, "kind", None) or getattr(record, "name", None)
        kind = args.controller or (own if own in CONTROLLER_KINDS else "baseline")
        law = make_controller(kind, record)
        return law, args.step or sampled_step(law, 0.005), None
    sc = load_scenario(args.scenario)
    law = build_controller(sc, args.controller or "rd3", tables=args.tables)
    return law, args.step or sampled_step(law, sc.dt), sc


def run_export(args: argparse.Namespace) -> int:
    """Write the FMU and/or the cross build of ``vfa codegen`` (module docstring)."""
    if args.fmu and not str(args.fmu).endswith(".fmu"):
        raise ValueError(f"--fmu must name a .fmu file, got {args.fmu}")
    law, h, sc = _law_and_step(args)
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"--step must be > 0, got {h}")
    if not args.allow_unstable_sampled:
        check_sampled_law(law, h)
    dt = sc.dt if sc is not None else 0.005
    why = (f"; step {h:g} s, not the {'scenario' if sc else 'default'}'s {dt:g} s: the "
           f"largest step at which it is known to fly sampled is {H_FLIES:g} s "
           "(vfa.codegen.held_step)") if args.step is None and h != dt else ""
    if args.fmu:
        path = export_fmu(law, args.fmu, fmi=args.fmi, h=h, units=SIGNAL_UNITS,
                          precision=args.precision,
                          stop_time=sc.t_final if sc is not None else None,
                          description=f"vfa {law.name} controller ({args.precision} "
                                      f"precision){why}")
        print(f"codegen fmu: {path} (FMI {args.fmi}.0 co-simulation, {law.name}, step {h} s, "
              f"{args.precision}; y = {', '.join(law.y_names)}, u = {', '.join(law.u_names)})"
              f"{why}")
    if args.target:
        out = Path(args.out)
        rep = cross_build(law, args.target, out, args.precision)
        doc = {"config": {"law": law.name, "target": args.target, "precision": args.precision,
                          "design": args.design, "scenario": sc.name if sc else None,
                          "tables": args.tables, "step": h},
               "code_version": code_version("vfa.sim"), "report": rep}
        doc["content_hash"] = content_hash(doc["report"])
        path = write_json_atomic(out / f"{args.target}-{args.precision}" / "report.json", doc)
        b = rep["bytes"]
        print(f"codegen {args.target} ({args.precision}): .text {b['.text']} .rodata "
              f"{b['.rodata']} .data {b['.data']} .bss {b['.bss']} bytes, stack "
              f"{rep['stack_bytes']} bytes, heap calls {rep['heap_calls'] or 'none'}, mutable"
              f" statics {rep['mutable_statics'] or 'none'}; {path}")
        print(json.dumps({"clean": rep["clean"], "external_calls": rep["external_calls"]}))
    return 0
