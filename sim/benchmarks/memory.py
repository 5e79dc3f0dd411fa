"""Peak memory of a long small-step run (``make bench`` row; issue 24, 3.8).

A run's memory is bounded by what it logs, not by its number of steps: the backends read
their input tables a window at a time (:meth:`vfa.sim.loop.run_inputs.RunInputs.windows`). The
benchmark runs, each in a fresh interpreter, the 2990 s run (the thesis' chapter-5 length)
of the linear (4.43) plant (``fig4-5a``, nominal: the baseline tracks) with the baseline
law at ``dt = 1.17e-5 s`` (the step of a default rd4 design with its -1.2e5 rad/s observer
pole): 2.56e8 steps, logged every 4274 steps (0.05 s, 59,800 rows); and the same run for
1 s (the interpreter, libraries and the build: the floor). It reports the peak resident
set size (``ru_maxrss``) of both, the steps and log rows, and the CPU time of the long run.
The linear plant keeps the 2.56e8 steps to a few minutes; what the memory depends on (input
windows, log rows) is the same for any plant.

``python -m vfa.sim.benchmarks.memory [--t-final 2990] [--dt 1.17e-5] [--scenario fig4-5a]
[--controller baseline]`` runs one case in this process and prints its JSON line.

Examples
--------
>>> LONG_RUN["t_final"], LONG_RUN["dt"]
(2990.0, 1.17e-05)
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

__all__ = ["LONG_RUN", "measure", "run"]

#: The case of the benchmark row.
LONG_RUN = {"scenario": "fig4-5a", "controller": "baseline", "t_final": 2990.0,
            "dt": 1.17e-5}


def measure(scenario: str, controller: str, t_final: float, dt: float,
            log_dt: float | None = None, build_dir: str | None = None) -> dict:
    """Run one case on the compiled backend in this process; its steps, log rows, CPU
    time and this process's peak RSS (MB) (``log_dt`` None: the scenario's, a whole number
    of steps)."""
    from vfa.sim.loop.controllers import build_controller
    from vfa.sim.loop.simulate import simulate
    from vfa.sim.scenarios.scenario import load_scenario

    sc = load_scenario(scenario)
    law = build_controller(sc, controller)
    c0 = time.process_time()
    res = simulate(sc, law, backend="compiled", t_final=t_final, dt=dt, log_dt=log_dt,
                   build_dir=build_dir)
    cpu = time.process_time() - c0
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {"n_steps": int(res.n_steps), "log_rows": int(res.t.size), "cpu_s": cpu,
            "diverged": bool(res.diverged), "peak_rss_mb": peak_mb}


def _in_subprocess(**case) -> dict:
    args = [sys.executable, "-m", "vfa.sim.benchmarks.memory"]
    for k, v in case.items():
        args += [f"--{k.replace('_', '-')}", str(v)]
    out = subprocess.run(args, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def run() -> list[tuple[str, float, str]]:
    """The benchmark rows (module docstring)."""
    long = _in_subprocess(**LONG_RUN)
    floor = _in_subprocess(**{**LONG_RUN, "t_final": 1.0})
    tag = (f"{LONG_RUN['scenario']} {LONG_RUN['controller']} {LONG_RUN['t_final']:g} s at "
           f"dt {LONG_RUN['dt']:g} s")
    return [(f"memory: {tag}: steps", float(long["n_steps"]), "steps"),
            (f"memory: {tag}: log rows", float(long["log_rows"]), "rows"),
            (f"memory: {tag}: peak RSS", long["peak_rss_mb"], "MB"),
            ("memory: same case, 1 s (floor): peak RSS", floor["peak_rss_mb"], "MB"),
            (f"memory: {tag}: CPU", long["cpu_s"], "s")]


def main(argv: list[str] | None = None) -> None:
    """Run one case (module docstring) and print its JSON line."""
    ap = argparse.ArgumentParser(prog="python -m vfa.sim.benchmarks.memory")
    ap.add_argument("--scenario", default=LONG_RUN["scenario"])
    ap.add_argument("--controller", default=LONG_RUN["controller"])
    ap.add_argument("--t-final", type=float, default=LONG_RUN["t_final"])
    ap.add_argument("--dt", type=float, default=LONG_RUN["dt"])
    ap.add_argument("--log-dt", type=float, default=None)
    a = ap.parse_args(argv)
    print(json.dumps(measure(a.scenario, a.controller, a.t_final, a.dt, a.log_dt)))


if __name__ == "__main__":
    main()
