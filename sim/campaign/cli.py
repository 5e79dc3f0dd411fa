"""``vfa campaign SPEC --out DIR``: run or resume a Monte Carlo campaign.

Examples
--------
>>> import argparse
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers()
>>> register(sub)
>>> a = p.parse_args(["campaign", "campaigns/actuators.toml", "--out", "o", "--runs", "4"])
>>> a.runs, a.workers, a.scheduler
(4, None, None)
"""

from __future__ import annotations

import argparse
import sys

from vfa.sim.scenarios.schema_option import SchemaAction

__all__ = ["main", "register"]


def _spec_schema() -> str:
    from .spec_schema import spec_json_schema  # pydantic only for --schema

    return spec_json_schema()


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``campaign`` sub-command."""
    p = subparsers.add_parser(
        "campaign",
        help="Monte Carlo robustness campaign on dask.distributed",
        description=(
            "Run (or resume) a Monte Carlo campaign: every controller of the spec simulates "
            "every sampled run. Results: DIR/runs.parquet, DIR/runs.csv, DIR/summary.json, "
            "plots; DIR/journal.jsonl makes an interrupted campaign resumable (rerun the "
            "same command, or add --resume). Exit status: 0 finished, 2 refused (bad spec, "
            "directory of another campaign), 3 stalled (--stall-timeout), 130 interrupted."
        ),
    )
    p.add_argument("--schema", action=SchemaAction, schema=_spec_schema,
                   help="print the JSON schema of a campaign spec and exit")
    p.add_argument("spec", help="campaign spec TOML (e.g. campaigns/actuators.toml)")
    p.add_argument("--out", required=True, help="results directory")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the embedded LocalCluster (default: one per core)")
    p.add_argument("--scheduler", default=None,
                   help="address of an existing Dask scheduler (tcp://host:8786) instead")
    p.add_argument("--runs", type=int, default=None, help="number of samples (overrides spec)")
    p.add_argument("--t-final", type=float, default=None, dest="t_final",
                   help="simulated time per run [s] (overrides spec)")
    p.add_argument("--backend", choices=("compiled", "python"), default=None,
                   help="simulation backend (overrides spec; default compiled)")
    p.add_argument("--timeout", type=float, default=None,
                   help="per-run wall-clock limit [s] (overrides spec)")
    p.add_argument("--max-attempts", type=int, default=None, dest="max_attempts",
                   help="attempts per run for infrastructure failures (error, timeout, "
                        "worker_died), counted across resumes (overrides spec; default 3)")
    p.add_argument("--allow-code-change", action="store_true", dest="allow_code_change",
                   help="resume a campaign although the vfa code changed since it started "
                        "(earlier runs are kept as they are); without it such a resume is "
                        "refused")
    p.add_argument("--stall-timeout", type=float, default=None, dest="stall_timeout",
                   help="stop when no run has finished for this many seconds while runs are "
                        "in flight (frozen or lost workers); the runs in flight are named and "
                        "the journal keeps every finished run (default: 2 x --timeout + 60; with "
                        "--batch k > 1: 4 k x --timeout + 60, the bound of a batch's task)")
    p.add_argument("--resume", action="store_true",
                   help="continue the campaign already in --out (refused if there is none); "
                        "rerunning the same command without it resumes too")
    p.add_argument("--batch", type=int, default=None,
                   help="runs per worker task, advanced together in the lane-batched "
                        "compiled loop (records identical to --batch 1, one run per task; "
                        "default: 2 x the lane width, 16 with AVX-512, else 8)")
    p.add_argument("--no-plots", action="store_true", help="skip the plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--runner", default=None, help=argparse.SUPPRESS)  # tests: module:function
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    """Run the campaign described by ``args`` and print where the results are."""
    from .execute import DEFAULT_RUNNER, run_campaign
    from .spec import load_spec

    spec = load_spec(args.spec).with_overrides(
        runs=args.runs, t_final=args.t_final, backend=args.backend, timeout=args.timeout,
        max_attempts=getattr(args, "max_attempts", None))
    batch = args.batch
    if batch is None:
        from .batching import DEFAULT_BATCH as batch
    try:
        out = run_campaign(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                           progress=not args.quiet, runner=args.runner or DEFAULT_RUNNER,
                           write_plots=not args.no_plots,
                           allow_code_change=getattr(args, "allow_code_change", False),
                           stall_timeout=args.stall_timeout, resume=args.resume,
                           batch=batch)
    except KeyboardInterrupt:  # before the runs started or while writing the results
        print(f"vfa campaign: interrupted (Ctrl-C); every finished run is in "
              f"{args.out}/journal.jsonl; rerun the same command to resume", file=sys.stderr)
        return 130
    if out.stalled:
        return 3
    if out.interrupted:
        return 130
    print(f"campaign {spec.name}: {out.n_total} runs ({out.n_new} new, {out.n_skipped} "
          f"skipped) in {out.wall_time:.1f} s, backend {out.backend}; wrote "
          f"{', '.join(out.files)} in {out.out_dir}", file=sys.stdout)
    return 0
