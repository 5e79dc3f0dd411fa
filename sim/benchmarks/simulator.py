"""Simulator benchmark (``make bench`` via ``sim/bench.py``): both backends, same runs.

Figures, measured in one run on fig6-1b (CPU time of this process, so other jobs on the
machine do not inflate them), per controller kind: cost per simulated second of the Python
backend (CasADi's virtual machine evaluating the closed loop's ``step``) and of the compiled
backend (the same Functions as generated C, the loop in C), their ratio, the flops and other
calls of one closed-loop RK4 step and the achieved arithmetic rate, the scalar-FMA bound of
that step (``flops / (4 flop/cycle x clock)``: two FMA pipes, every mul+add pair fused; the
clock is /proc/cpuinfo's, no boost) and the measured time over it; the 600 s fig6-1b rd3
run in C; for rd3 the lane-batched run (:func:`batched_rows`: the campaigns' lane width,
8 with AVX-512 else 4, against the single compiled run and the vector-FMA bound, same
run). Start-up of ``vfa sim fig6-1b --controller rd3 --backend compiled --t-final 1`` with
warm caches (CPU time of the child and wall time of the whole command, best of 5 alternating
with ``import numpy, casadi``, the floor of the goal :data:`STARTUP_GOAL`; bytecode caching
on) with the interpreter's own start-up, + scipy.linalg, + slycot and pydantic (what a run
with cold caches imports from outside), of scipy.optimize (off that path) and of
python-control, measured in the same run as baselines; the whole 600 s command.
:mod:`.peers`: CasADi, scipy and CVODES on the same fig6-1b rd3 loop, cost ratio and
trajectory error against ours. Speed is reported, never
asserted.

Examples
--------
>>> KINDS
('baseline', 'rd1', 'rd2', 'rd3')
"""

from __future__ import annotations

import collections
import os
import resource
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
from vfa.codegen.generate import operation_count
from vfa.sim.benchmarks.peers import peer_rows
from vfa.sim.campaign.batching import LANES as BATCH_LANES
from vfa.sim.loop.batched_loop import batched_loop, run_batched
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.compiled import DEFAULT_BUILD_DIR, loop_library
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.run_inputs import run_inputs
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario

__all__ = ["run", "KINDS", "startup_rows", "batched_rows", "clock_hz", "op_mix",
           "STARTUP_GOAL"]

KINDS = ("baseline", "rd1", "rd2", "rd3")
#: Scalar flops per cycle of the bound: 2 FMA pipes x (mul + add) (AMD Zen 3, Intel since
#: Haswell).
FLOPS_PER_CYCLE = 4.0
_OP_NAMES = {getattr(ca, k): k[3:].lower() for k in dir(ca) if k.startswith("OP_")}


def clock_hz() -> float:
    """The CPU clock ``/proc/cpuinfo`` reports (Hz; nominal, no boost), nan if unknown."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("cpu MHz"):
                return float(line.split(":")[1]) * 1e6
    except (OSError, ValueError):
        pass
    return float("nan")


def op_mix(f) -> dict[str, int]:
    """Instruction counts of an SX Function by operation (constants, inputs, outputs and
    assignments left out)."""
    skip = {"const", "input", "output", "assign", "parameter"}
    c = collections.Counter(_OP_NAMES.get(f.instruction_id(k), "?")
                            for k in range(f.n_instructions()))
    return {k: v for k, v in c.most_common() if k not in skip}


def _times(cmd: list[str], repeat: int = 3) -> tuple[float, float]:
    """``(CPU, wall)`` of the command, each the best of ``repeat`` runs; CPU is user + system
    time of the child (``RUSAGE_CHILDREN``), which other jobs on the machine do not
    inflate."""
    # as on a user's machine: bytecode cached (a sandbox may set PYTHONDONTWRITEBYTECODE,
    # which recompiles every vfa module on every start, +0.2 s)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    cpu = wall = np.inf
    for _ in range(repeat):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True, env=env)
        t = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if res.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed: {res.stderr.strip()[-200:]}")
        cpu = min(cpu, r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
        wall = min(wall, t)
    return cpu, wall


#: Start-up goal of issue 30: ``vfa sim fig6-1b --controller rd3 --backend compiled
#: --t-final 1`` within this many times ``import numpy, casadi`` (CPU).
STARTUP_GOAL = 3.0


def startup_rows() -> list[tuple[str, float, str]]:
    """Start-up of ``vfa sim`` (module docstring): CPU and wall times and their ratios,
    same run. The run is timed with warm caches (one untimed run first): the compiled
    library, the closed-loop step, the designed gain schedule and the validated scenario
    file in ``build/codegen``, as on a user's second run; the two commands of the goal's
    ratio are timed best of 5, alternating."""
    py = sys.executable
    exe = Path(py).with_name("vfa")
    vfa = [str(exe)] if exe.exists() else [py, "-m", "vfa.sim.cli"]
    with tempfile.TemporaryDirectory() as td:
        args = ["sim", "fig6-1b", "--controller", "rd3", "--backend", "compiled", "--out", td]
        run1 = [*vfa, *args, "--t-final", "1"]
        _times(run1, repeat=1)                          # warm the caches (not timed)
        t_interp = _times([py, "-c", "pass"])
        t_bare, t1 = _alternating([py, "-c", "import numpy, casadi"], run1, repeat=5)
        t_base = _times([py, "-c", "import numpy, scipy.linalg, casadi"])
        t_cold = _times([py, "-c", "import numpy, scipy.linalg, slycot, pydantic, casadi"])
        t_opt = _times([py, "-c", "import numpy, scipy.linalg, scipy.optimize, casadi"])
        t_ctrl = _times([py, "-c", "import control"])
        t_help = _times([*vfa, "--help"])
        t600 = _times([*vfa, *args, "--t-final", "600"], repeat=1)
    rows = []
    for k, clock in enumerate(("CPU", "wall")):
        rows += [
            (f"start-up {clock}: python -c pass", t_interp[k], "s"),
            (f"start-up {clock}: import numpy, casadi (floor of the start-up goal)",
             t_bare[k], "s"),
            (f"start-up {clock}: import numpy, scipy.linalg, casadi", t_base[k], "s"),
            (f"start-up {clock}: + slycot, pydantic: what vfa sim imports from outside when "
             "it designs and validates (cold caches)", t_cold[k], "s"),
            (f"start-up {clock}: import numpy, scipy.linalg, scipy.optimize, casadi (not "
             "on the vfa sim path)", t_opt[k], "s"),
            (f"start-up {clock}: import control (python-control; pulls scipy.signal, "
             "matplotlib)", t_ctrl[k], "s"),
            (f"start-up {clock}: vfa --help (every command module imported)", t_help[k], "s"),
            (f"start-up {clock}: vfa sim fig6-1b rd3 compiled --t-final 1 (warm caches)",
             t1[k], "s"),
            (f"start-up {clock}: that / import numpy+casadi (same run)", t1[k] / t_bare[k],
             "x"),
            (f"start-up {clock}: goal for that ratio", STARTUP_GOAL, "x"),
            (f"start-up {clock}: vfa sim fig6-1b rd3 compiled --t-final 600 (whole "
             "command)", t600[k], "s"),
        ]
    return rows


def _alternating(a: list[str], b: list[str], repeat: int) -> tuple[tuple[float, float], ...]:
    """:func:`_times` of ``a`` and ``b``, one run of each in turn (a load that changes during
    the measurement affects both alike), best of ``repeat`` each."""
    ta, tb = [], []
    for _ in range(repeat):
        ta.append(_times(a, repeat=1))
        tb.append(_times(b, repeat=1))
    return (tuple(min(t[k] for t in ta) for k in range(2)),
            tuple(min(t[k] for t in tb) for k in range(2)))


def batched_rows(kind: str, sc, law, cl, plant, bound: float, per_single: float, build_dir,
                 t_final: float = 60.0, n_runs: int | None = None,
                 lanes: int | None = None) -> list[tuple[str, float, str]]:
    """The lane-batched compiled run (:func:`vfa.sim.loop.batched_loop.run_batched`, the lane
    width the campaigns use) against the single compiled run (``per_single``: CPU per step
    of the same loop, same run) and the vector-FMA bound (``bound / lanes``): CPU time per
    run-step of ``n_runs`` (two per lane) ``t_final`` s runs of the scenario, noise seeds
    1, 2, ... (each run's log bitwise the single run's)."""
    lanes = lanes or BATCH_LANES
    n_runs = n_runs or 2 * lanes
    s = sc.replace(t_final=t_final)
    batched_loop(cl, lanes, build_dir)  # build outside the timing
    runs = [run_inputs(s.replace(seed=1 + i), plant, law) for i in range(n_runs)]
    c0 = time.process_time()
    outs = run_batched(cl, runs, build_dir, lanes=lanes)
    per = (time.process_time() - c0) / sum(max(o.k_end, 1) for o in outs)
    in_c = outs[0].extra["batch_cpu_in_c"] / outs[0].extra["batch_steps"]
    vbound = bound / lanes
    return [
        (f"{kind}: batched run lanes (doubles per vector register used)", float(lanes),
         "lanes"),
        (f"{kind}: batched run, CPU per run-step ({n_runs} runs x {t_final:g} s, whole loop)",
         per * 1e9, "ns"),
        (f"{kind}: batched run, of which in C (no input tables) per run-step", in_c * 1e9,
         "ns"),
        (f"{kind}: single compiled run, CPU per step (same run)", per_single * 1e9, "ns"),
        (f"{kind}: single / batched per run-step (same run)", per_single / per, "x"),
        (f"{kind}: vector-FMA bound per run-step (scalar bound / {lanes})", vbound * 1e9, "ns"),
        (f"{kind}: batched per run-step / vector-FMA bound (goal <= 2x)", per / vbound, "x"),
        (f"{kind}: batched in C per run-step / vector-FMA bound", in_c / vbound, "x"),
    ]


def _cpu(sc, law, plant, repeat: int = 1, **kw) -> tuple[float, object]:
    """Best CPU time of the integration loop over ``repeat`` runs, and the last result."""
    best, res = np.inf, None
    for _ in range(repeat):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = simulate(sc, law, plant=plant, **kw)
        best = min(best, res.extra["cpu_time"])
    return best, res


def run(kinds=KINDS, scenario: str = "fig6-1b", build_dir=None) -> list[tuple[str, float, str]]:
    """Measure the figures of the module docstring; ``(label, value, unit)`` rows."""
    build_dir = build_dir or DEFAULT_BUILD_DIR
    sc = load_scenario(scenario)
    plant = build_plant(sc)
    rows: list[tuple[str, float, str]] = []
    for kind in kinds:
        law = build_controller(sc, kind)
        cl = closed_loop(plant.model, law)
        loop_library(cl, build_dir)  # build outside the timing
        cpu_c, res_c = _cpu(sc, law, plant, 3, backend="compiled", t_final=100.0,
                            build_dir=build_dir)
        cpu_p, res_p = _cpu(sc, law, plant, t_final=10.0)
        per_c = cpu_c / max(res_c.n_steps, 1)
        per_p = cpu_p / max(res_p.n_steps, 1)
        steps_per_s = 1.0 / sc.dt
        ops = operation_count(cl.step)
        mix = op_mix(cl.step)
        bound = ops["flops"] / (FLOPS_PER_CYCLE * clock_hz())
        rows += [
            (f"{kind}: python backend CPU per simulated s", per_p * steps_per_s, "s/s"),
            (f"{kind}: compiled backend CPU per simulated s", per_c * steps_per_s, "s/s"),
            (f"{kind}: speed-up compiled / python (same run)", per_p / per_c, "x"),
            (f"{kind}: flops per closed-loop RK4 step", float(ops["flops"]), "flop"),
            (f"{kind}: other calls (libm) per step", float(ops["transcendental"]), "call"),
            (f"{kind}: time per step (C)", per_c * 1e9, "ns"),
            (f"{kind}: achieved arithmetic rate", ops["flops"] / per_c / 1e9, "GFLOP/s"),
            (f"{kind}: mul / add+sub / div per step", float(mix.get("mul", 0)),
             f"/ {mix.get('add', 0) + mix.get('sub', 0)} / {mix.get('div', 0)}"),
            (f"{kind}: scalar-FMA bound of the step ({clock_hz() / 1e9:.2f} GHz)", bound * 1e9,
             "ns"),
            (f"{kind}: time per step / scalar-FMA bound", per_c / bound, "x"),
        ]
        if res_c.diverged:
            rows.append((f"{kind}: (the compiled run left the envelope at "
                         f"{res_c.t_diverged} s)", res_c.t_diverged, "s"))
        if kind == "rd3":
            rows += batched_rows(kind, sc, law, cl, plant, bound, per_c, build_dir)
            cpu600, r600 = _cpu(sc, law, plant, backend="compiled", t_final=600.0,
                                build_dir=build_dir)
            label = "rd3: 600 s fig6-1b CPU time (C, one core)"
            if r600.diverged:
                label += f" [diverged at {r600.t_diverged} s]"
            rows.append((label, cpu600, "s"))
    rows += startup_rows()
    rows += peer_rows(scenario, "rd3", build_dir=build_dir, t_window=3.0)
    return rows
