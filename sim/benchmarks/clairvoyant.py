"""What the clairvoyant reference costs a campaign: CPU time per sample with and without it.

:func:`measure` runs the first ``runs`` samples of a campaign spec (default
``campaigns/actuators.toml``, compiled backend, short ``t_final``) in this process through the
campaign's own path (:func:`vfa.sim.campaign.adapter.prepare_backend` once, then
:func:`vfa.sim.campaign.adapter.run` per sample and controller) and times every run in CPU
seconds of this process *and its children* (the C compiler runs as a child), so a library
compiled during a run is counted. The clairvoyant's first sample carries the one build of
its library (per loop structure, :mod:`vfa.sim.loop.clairvoyant`); it is counted as a run like
every other. Samples ``1 .. runs`` are timed: sample 0's designs are made by
``prepare_backend`` (``prepare_s``, with the libraries).

The figure of issue 25 is the ratio of the campaign's CPU time per sample with the
clairvoyant to that without it (the other controllers of the spec), both from the same run
of this benchmark; ``run()`` gives the ``make bench`` rows (``sim/bench.py``).

Examples
--------
>>> r = measure(runs=2, t_final=20.0)  # doctest: +SKIP
>>> r["ratio"] < 2.0  # doctest: +SKIP
True
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
from dataclasses import replace
from typing import Any

from vfa.sim.campaign import adapter
from vfa.sim.campaign.spec import load_spec
from vfa.sim.loop.clairvoyant import CLAIRVOYANT

__all__ = ["cpu_seconds", "measure", "run"]

#: The BLAS thread variables ``vfa`` sets to 1 (:mod:`vfa.sim.cli`).
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
#: The benchmark's default size (``make bench``): samples and simulated seconds per run.
RUNS, T_FINAL = 6, 230.0


def cpu_seconds() -> float:
    """User + system CPU seconds of this process and its waited-for children."""
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def measure(spec_path: str = "campaigns/actuators.toml", runs: int = RUNS,
            t_final: float = T_FINAL, backend: str = "compiled") -> dict[str, Any]:
    """CPU seconds of every (sample, controller) run of the spec's samples ``1 .. runs``;
    ``{"per_run": {controller: [s, ...]}, "prepare_s", "with_s", "without_s", "ratio"}``
    (``with_s`` / ``without_s``: CPU seconds per sample of all controllers / of all but the
    clairvoyant; ``ratio = with_s / without_s``)."""
    spec = load_spec(spec_path).with_overrides(runs=runs + 1, t_final=t_final,
                                               backend=backend)
    if CLAIRVOYANT not in spec.controllers:
        spec = replace(spec, controllers=(*spec.controllers, CLAIRVOYANT))
    c0 = cpu_seconds()
    prep = adapter.prepare_backend(spec)
    prepare_s = cpu_seconds() - c0
    per_run: dict[str, list[float]] = {c: [] for c in spec.controllers}
    for i in range(1, runs + 1):
        params = spec.parameters_of(i)
        for c in spec.controllers:
            t0 = cpu_seconds()
            adapter.run(spec.scenario, params, c, prep.backend, prep.context)
            per_run[c].append(cpu_seconds() - t0)
    total = {c: sum(v) for c, v in per_run.items()}
    without = sum(v for c, v in total.items() if c != CLAIRVOYANT) / runs
    with_ = sum(total.values()) / runs
    return {"spec": spec.name, "runs": runs, "t_final": t_final, "backend": prep.backend,
            "per_run": per_run, "prepare_s": prepare_s, "with_s": with_, "without_s": without,
            "ratio": with_ / without}


def run() -> list[tuple[str, float, str]]:
    """``make bench`` rows: the ratio and the figures it is made of, measured in a child
    process with single-threaded BLAS, as ``vfa campaign`` and its workers run
    (:mod:`vfa.sim.cli`; the design's small matrices only pay synchronisation for threads)."""
    env = {**os.environ, **dict.fromkeys(BLAS_THREADS, "1")}
    out = subprocess.run([sys.executable, "-m", __name__], env=env, check=True,
                         capture_output=True, text=True).stdout
    r = json.loads(out)
    tag = f"{r['spec']}, {r['runs']} samples x {r['t_final']:g} s, {r['backend']}"
    med = {c: statistics.median(v) for c, v in r["per_run"].items()}
    rows = [(f"clairvoyant: campaign CPU per sample with / without it ({tag})", r["ratio"],
             "x"),
            ("clairvoyant: campaign CPU per sample without it", r["without_s"], "s"),
            ("clairvoyant: campaign CPU per sample with it", r["with_s"], "s")]
    rows += [(f"clairvoyant: median CPU per run, {c}", v, "s") for c, v in med.items()]
    return rows


if __name__ == "__main__":
    res = measure(runs=int(os.environ.get("VFA_BENCH_RUNS", RUNS)),
                  t_final=float(os.environ.get("VFA_BENCH_T_FINAL", T_FINAL)))
    print(json.dumps(res, indent=1))
