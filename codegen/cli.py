"""``vfa codegen``: generate, compile and check the C libraries and the standalone demo.

``vfa codegen --out build/codegen [--tables PATH] [--scenario fig6-1b]
[--controllers baseline,rd1,rd2,rd3] [--demo rd3] [--force]``

For each controller kind, the scenario's controller (``vfa.sim.controllers``: the design of
the reference trim, or the gain schedule of ``--tables``) and plant structure are turned
into ``<out>/<kind>-<key>/`` (sources, objects, ``lib*.a``, ``lib*.so``, manifest; reused
when the content hash matches); then ``<out>/controller_demo`` is built for the ``--demo``
kind and ``<out>/index.json`` lists what was built. Kinds whose run-time law is not available
are reported and skipped unless named explicitly.

Examples
--------
>>> import argparse
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers(dest="command")
>>> register(sub)
>>> p.parse_args(["codegen", "--out", "build/codegen"]).scenario
'fig6-1b'
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

KINDS: tuple[str, ...] = ("baseline", "rd1", "rd2", "rd3")


def register(subparsers: Any) -> None:
    """Add ``codegen`` to the ``vfa`` dispatcher."""
    p = subparsers.add_parser(
        "codegen", help="generate + compile the C controllers, closed loop and demo",
        description="Generate CasADi C for the controllers and the closed-loop simulation, "
                    "compile it with gcc into shared/static libraries (cached by content "
                    "hash), check the embedded rules, and build the standalone demo.")
    p.add_argument("--out", default="build/codegen", help="build directory")
    p.add_argument("--tables", default=None, help="gain-schedule tables.json (vfa tables)")
    p.add_argument("--scenario", default="fig6-1b",
                   help="scenario whose plant structure and controllers are compiled")
    p.add_argument("--controllers", default=",".join(KINDS),
                   help="comma-separated controller kinds")
    p.add_argument("--demo", default="rd3", help="controller kind of controller_demo")
    p.add_argument("--force", action="store_true", help="rebuild even when cached")
    p.set_defaults(func=run_codegen)


def run_codegen(args: argparse.Namespace) -> int:
    """Implementation of ``vfa codegen``."""
    from vfa.sim.controllers import build_controller
    from vfa.sim.scenario import load_scenario

    from .build import build_controller_library
    from .demo import write_demo
    from .symbolic_controllers import from_runtime
    from .symbolic_plant import plant_model

    sc = load_scenario(args.scenario)
    out = Path(args.out)
    kinds = [k.strip() for k in args.controllers.split(",") if k.strip()]
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        raise ValueError(f"unknown controller kind(s) {unknown}; choose from {list(KINDS)}")
    explicit = args.controllers != ",".join(KINDS)
    pm = plant_model(sc)
    built, skipped, controllers = {}, {}, {}
    for kind in kinds:
        try:
            ctrl = build_controller(sc, kind, tables=args.tables)
            sym = from_runtime(ctrl)
        except (ImportError, RuntimeError, ValueError) as exc:
            if explicit:
                raise
            skipped[kind] = str(exc).splitlines()[0]
            print(f"codegen {kind}: skipped ({skipped[kind]})")
            continue
        lib = build_controller_library(sym, pm, out, force=args.force)
        built[kind] = lib
        controllers[kind] = ctrl
        m = lib.manifest
        print(f"codegen {kind}: {lib.directory} (n_xc = {m['controller_sizes']['NXC']}, "
              f"closed-loop step {m['n_instructions']['closed_loop']['step']} instructions)")
    if not built:
        raise RuntimeError("no controller could be generated: " + json.dumps(skipped))
    demo_kind = args.demo if args.demo in built else next(iter(built))
    exe = write_demo(built[demo_kind], sc, controllers[demo_kind], out)
    print(f"codegen demo: {exe} ({demo_kind} on {sc.name})")
    index = {
        "scenario": sc.name, "tables": args.tables, "demo": {"kind": demo_kind,
                                                            "path": str(exe)},
        "libraries": {k: {"directory": str(v.directory), "shared": str(v.shared),
                          "static": str(v.static), "include": str(v.include),
                          "key": v.manifest["key"]} for k, v in built.items()},
        "skipped": skipped,
    }
    tmp = out / ".index.json.tmp"
    tmp.write_text(json.dumps(index, indent=1, sort_keys=True))
    os.replace(tmp, out / "index.json")
    return 0
