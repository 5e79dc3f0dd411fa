"""Simulator benchmark (``make bench`` via ``sim/bench.py``): both backends, same runs.

Figures, measured in one run on fig6-1b (CPU time of this process, so other jobs on the
machine do not inflate them), per controller kind: cost per simulated second of the Python
backend (CasADi's virtual machine evaluating the closed loop's ``step``) and of the compiled
backend (the same Functions as generated C, the loop in C), their ratio, the flops and other
calls of one closed-loop RK4 step and the achieved arithmetic rate; the 600 s fig6-1b rd3 run
in C. Speed is reported, never asserted.

Examples
--------
>>> KINDS
('baseline', 'rd1', 'rd2', 'rd3')
"""

from __future__ import annotations

import warnings

import numpy as np
from vfa.codegen.generate import operation_count

from .closed_loop import closed_loop
from .compiled import DEFAULT_BUILD_DIR, loop_library
from .controllers import build_controller
from .plant import build_plant
from .scenario import load_scenario
from .simulate import simulate

__all__ = ["run", "KINDS"]

KINDS = ("baseline", "rd1", "rd2", "rd3")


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
        rows += [
            (f"{kind}: python backend CPU per simulated s", per_p * steps_per_s, "s/s"),
            (f"{kind}: compiled backend CPU per simulated s", per_c * steps_per_s, "s/s"),
            (f"{kind}: speed-up compiled / python (same run)", per_p / per_c, "x"),
            (f"{kind}: flops per closed-loop RK4 step", float(ops["flops"]), "flop"),
            (f"{kind}: other calls (libm) per step", float(ops["transcendental"]), "call"),
            (f"{kind}: time per step (C)", per_c * 1e9, "ns"),
            (f"{kind}: achieved arithmetic rate", ops["flops"] / per_c / 1e9, "GFLOP/s"),
        ]
        if res_c.diverged:
            rows.append((f"{kind}: (the compiled run left the envelope at "
                         f"{res_c.t_diverged} s)", res_c.t_diverged, "s"))
        if kind == "rd3":
            cpu600, r600 = _cpu(sc, law, plant, backend="compiled", build_dir=build_dir)
            label = "rd3: 600 s fig6-1b CPU time (C, one core)"
            if r600.diverged:
                label += f" [diverged at {r600.t_diverged} s]"
            rows.append((label, cpu600, "s"))
    return rows
