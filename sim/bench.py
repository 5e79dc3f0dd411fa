"""``make bench``: run every layer's benchmark in one process and print the figures.

Each layer may provide ``bench.py`` with ``run() -> list[tuple[str, float, str]]``
(name, value, unit). Ratios (compiled vs Python reference) are reported by the layers
that own both backends, measured in the same run.
"""

from __future__ import annotations

import importlib

BENCH_MODULES = ("vfa.model.bench", "vfa.controller.bench",
                 "vfa.sim.benchmarks", "vfa.sim.campaign.bench")


def main() -> None:
    """Run all available layer benchmarks and print one line per figure."""
    for name in BENCH_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            print(f"[bench] {name}: not available")
            continue
        print(f"[bench] {name}")
        for label, value, unit in module.run():
            print(f"  {label:<60s} {value:12.4g} {unit}")


if __name__ == "__main__":
    main()
