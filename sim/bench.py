"""``make bench``: run every layer's benchmark in one process and print the figures.

Each layer may provide ``bench.py`` with ``run() -> list[tuple[str, float, str]]``
(name, value, unit). Every figure that is a speed comes with a ratio against a baseline
measured in the same run (the machine is shared: absolute times vary run to run, ratios
much less). The campaign benchmark (40-run probes with 1 and 2 workers and the 1000-run
rd3 campaign, ~10 min or more) runs only with ``--campaign`` (``python -m vfa.sim.bench
--campaign``; the Makefile's ``bench`` target runs without it); then the N-panel scaling
table (``vfa.sim.flex.bench``, default sizes); the rest ~5 minutes here.
"""

from __future__ import annotations

import argparse
import importlib
import time

from .flex import bench as flex_bench

BENCH_MODULES = ("vfa.model.bench", "vfa.controller.bench", "vfa.sim.benchmarks",
                 "vfa.sim.memory_bench")
#: Behind ``--campaign``.
CAMPAIGN_MODULES = ("vfa.sim.campaign.bench",)


def main(argv: list[str] | None = None) -> None:
    """Run the layer benchmarks and print one line per figure (``--campaign``: also the
    campaign benchmark)."""
    ap = argparse.ArgumentParser(prog="python -m vfa.sim.bench")
    ap.add_argument("--campaign", action="store_true",
                    help="also the campaign benchmark (1000 rd3 runs of 600 s, long)")
    ap.add_argument("--no-flex", action="store_true",
                    help="skip the N-panel scaling table (vfa.sim.flex.bench, ~2 min)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    names = BENCH_MODULES + (CAMPAIGN_MODULES if args.campaign else ())
    for name in names:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            print(f"[bench] {name}: not available")
            continue
        print(f"[bench] {name}")
        for label, value, unit in module.run():
            print(f"  {label:<60s} {value:12.4g} {unit}", flush=True)
    if not args.no_flex:  # issue 16: N -> states and the time of every workflow stage
        print("[bench] vfa.sim.flex.bench (default sizes; --full: python -m vfa.sim.flex.bench)")
        flex_bench.main([])
    print(f"[bench] total wall time {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
