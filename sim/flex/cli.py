"""``vfa flex build`` and ``vfa flex workflow``: the N-panel aircraft from the command line.

``vfa flex build --panels N --out DIR [--airframe vulture|three-wing] [--V0 V] [--h0 H]
[--eta0-deg E]``: trim and exact linearization of the Vulture-class stand-in with ``N``
(odd, >= 3) panels (flat wing, jig preloads; 34.6 ft/s at 66,000 ft), or of the 3-wing VFA
in 3-panel form (``--airframe three-wing --panels 3``: the 3-wing model's trim rule, hinges
held at ``--eta0-deg``, 30 ft/s at 40,000 ft; symmetric part = ``vfa.model``'s 3-wing model):
``DIR/model.json`` (state/input/output names, ``A, B, C, D``, the control-rate and
-acceleration terms, the trim; :mod:`vfa.model.flex.io`).

``vfa flex workflow --panels N --out DIR [--order 80] [--method truncate|residualize]
[--no-closed-loop] [--t-final T] [--backend compiled|python] [--campaign L1,L2,...]
[--workers N] [--no-plots] [--adaptation]``: the whole workflow of thesis 4.3.2
(:mod:`.workflow`): ``DIR/timing.json``, ``DIR/summary.json``, the design record and
figures (:mod:`.output`); ``--adaptation`` adds the study of :mod:`.adaptation`
(``DIR/adaptation.json``, ``adaptation.md``, its figures).

Examples
--------
>>> import argparse
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers(dest="command")
>>> register(sub)
>>> p.parse_args(["flex", "build", "--panels", "7", "--out", "o"]).panels
7
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

__all__ = ["register"]


def _cmd_build(args: argparse.Namespace) -> int:
    from vfa.model.flex.io import write_model_json

    from .workflow import build_stage

    m, tp, lin, timing = build_stage(args.panels, args.V0, args.h0, airframe=args.airframe,
                                     eta0=math.radians(args.eta0_deg))
    path = write_model_json(Path(args.out) / "model.json", m, tp, lin)
    print(f"{m.n_x} states, {m.n_u} inputs, {len(m.sensor_names)} outputs; trim residual "
          f"{tp.residual:.2g}; build {timing['build']:.1f} s, trim {timing['trim']:.1f} s, "
          f"linearize {timing['linearize']:.1f} s; wrote {path}")
    return 0


def _cmd_workflow(args: argparse.Namespace) -> int:
    from .campaign import lambda_grid
    from .output import write_workflow
    from .workflow import WorkflowConfig, run_workflow

    opts = {"backend": args.backend}
    if args.t_final is not None:
        opts["t_final"] = float(args.t_final)
    lambdas = lambda_grid(args.campaign) if args.campaign else ()
    cfg = WorkflowConfig(n_panels=args.panels, order=args.order, method=args.method,
                         closed_loop=not args.no_closed_loop, closed_loop_options=opts,
                         campaign_lambdas=lambdas, campaign_workers=args.workers)
    res = run_workflow(cfg)
    paths = write_workflow(res, args.out, plots=not args.no_plots)
    if args.adaptation:
        from .adaptation import adaptation_study, write_study

        paths += write_study(adaptation_study(res, t_final=opts.get("t_final", 80.0),
                                              backend=args.backend, keep_results=True),
                             args.out)
    s = res.summary()
    print(json.dumps({"sizes": s["sizes"], "reduced_order": s["reduction"]["reduced_order"],
                      "outputs": s["selection"]["outputs"],
                      "certified": s["design"]["certified"],
                      "timing_s": {k: round(v, 2) for k, v in res.timing.items()}}))
    print(f"wrote {len(paths)} files to {args.out}")
    return 0


def _positive_odd(text: str) -> int:
    n = int(text)
    if n < 3 or n % 2 != 1:
        raise argparse.ArgumentTypeError(f"--panels must be an odd number >= 3, got {n}")
    return n


def register(sub) -> None:
    """Add ``vfa flex {build, workflow}`` to the dispatcher's sub-parsers."""
    p = sub.add_parser("flex", help="the N-panel (Vulture-class) aircraft and its workflow")
    fsub = p.add_subparsers(dest="flex_command", metavar="FLEX_COMMAND")
    fsub.required = True
    b = fsub.add_parser("build", help="trim + exact linearization -> DIR/model.json")
    b.add_argument("--panels", type=_positive_odd, required=True)
    b.add_argument("--airframe", choices=("vulture", "three-wing"), default="vulture",
                   help="the Vulture-class stand-in (default) or the 3-wing VFA (3 panels)")
    b.add_argument("--V0", type=float, default=None,
                   help="airspeed, ft/s (default 34.6 vulture, 30 three-wing)")
    b.add_argument("--h0", type=float, default=None,
                   help="altitude, ft (default 66000 vulture, 40000 three-wing)")
    b.add_argument("--eta0-deg", dest="eta0_deg", type=float, default=10.0,
                   help="three-wing: held dihedral, deg (default 10)")
    b.add_argument("--out", required=True)
    b.set_defaults(func=_cmd_build)
    w = fsub.add_parser("workflow", help="reduction, outputs, design, analysis, closed loop")
    w.add_argument("--panels", type=_positive_odd, required=True)
    w.add_argument("--order", type=int, default=80,
                   help="reduced order incl. the unstable part (default 80, the thesis')")
    w.add_argument("--method", choices=("truncate", "residualize"), default="truncate")
    w.add_argument("--no-closed-loop", action="store_true", help="skip stage 6")
    w.add_argument("--t-final", dest="t_final", default=None, help="closed-loop runs, s")
    w.add_argument("--backend", choices=("compiled", "python"), default="compiled")
    w.add_argument("--campaign", default=None, metavar="L1,L2,...",
                   help="Lambda* values of a Dask campaign on the uncertain case")
    w.add_argument("--workers", type=int, default=2, help="campaign Dask workers (0: none)")
    w.add_argument("--no-plots", action="store_true")
    w.add_argument("--adaptation", action="store_true",
                   help="also the adaptation study (vfa.sim.flex.adaptation): Lambda* outside "
                        "the baseline's margins, alone and with drift; baseline, clairvoyant, "
                        "rd1")
    w.add_argument("--out", required=True)
    w.set_defaults(func=_cmd_workflow)
