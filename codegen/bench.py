"""Benchmark of the compiled backend (``make bench``; not a timed test).

Figures, all measured in one run on the scenario fig6-1b (CPU time of this process, so
that other jobs on the machine do not inflate them):

* cost per simulated second of the Python backend (``vfa.sim.simulate``) and the compiled
  closed loop (``run_compiled``), per controller, and their ratio;
* the wall time of the 600 s fig6-1b rd3 run in C (one core);
* the flop count of one closed-loop RK4 step (arithmetic instructions of the generated step
  function, transcendental calls counted separately) and the achieved flop rate, i.e. how
  close the loop is to a pure arithmetic lower bound.

If a controller's loop leaves the envelope early with the scenario's step (a design whose
observer poles are too fast for RK4 at ``dt``, see ``codegen/README.md``), the per-step cost
is measured on the same loop with a step that RK4 can integrate (``dt`` from the fastest
closed-loop pole), and the 600 s figure is that cost times the scenario's step count; the
label says so.

Examples
--------
>>> rows = run()  # doctest: +SKIP
"""

from __future__ import annotations

import time
import warnings

import casadi as ca
import numpy as np

#: Arithmetic CasADi operations counted as one flop each.
_CHEAP = {ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_DIV, ca.OP_NEG, ca.OP_FABS, ca.OP_FMIN,
          ca.OP_FMAX, ca.OP_SQ, ca.OP_TWICE, ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE,
          ca.OP_NOT, ca.OP_AND, ca.OP_OR, ca.OP_IF_ELSE_ZERO, ca.OP_SIGN, ca.OP_INV}
_IGNORED = {ca.OP_CONST, ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_ASSIGN, ca.OP_PARAMETER}


def operation_count(f: ca.Function) -> dict[str, int]:
    """Flops (arithmetic) and transcendental calls (sin, atan2, sqrt, exp, pow, ...) of an
    SX function, from its instruction list."""
    flops = other = 0
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op in _IGNORED:
            continue
        if op in _CHEAP:
            flops += 1
        else:
            other += 1
    return {"flops": flops, "transcendental": other}


def _time_python(sc, ctrl, plant, t_sim: float) -> tuple[float, int]:
    from vfa.sim.simulate import simulate

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c0 = time.process_time()
        res = simulate(sc, ctrl, plant=plant, t_final=t_sim)
        cpu = time.process_time() - c0
    # the simulator's own wall time covers only its loop; use CPU time of the same span
    return min(res.wall_time, cpu), max(res.n_steps, 1)


def _time_compiled(sc, ctrl, plant, t_sim: float, build_dir) -> tuple[float, int, object]:
    from .run import run_compiled

    run_compiled(sc, ctrl, plant=plant, t_final=min(t_sim, 1.0), build_dir=build_dir)  # warm
    best, res = np.inf, None
    for _ in range(3):
        res = run_compiled(sc, ctrl, plant=plant, t_final=t_sim, build_dir=build_dir)
        best = min(best, res.extra["cpu_time"])
    return best, max(res.n_steps, 1), res


def _stable_dt(ctrl, dt: float) -> float:
    """A step RK4 can integrate for the controller's fastest observer pole."""
    M = ctrl.gains.reference
    lam = float(np.abs(np.linalg.eigvals(M.A - M.L @ M.C)).max())
    return min(dt, 1.0 / lam) if lam > 0 else dt


def run(kinds=("baseline", "rd1", "rd2", "rd3"), scenario: str = "fig6-1b",
        build_dir=None) -> list[tuple[str, float, str]]:
    """Measure the figures of the module docstring; returns ``(label, value, unit)`` rows."""
    from vfa.sim.controllers import build_controller
    from vfa.sim.plant import build_plant
    from vfa.sim.scenario import load_scenario

    from .run import DEFAULT_BUILD_DIR, prepare_library

    build_dir = build_dir or DEFAULT_BUILD_DIR
    sc0 = load_scenario(scenario)
    plant = build_plant(sc0)
    rows: list[tuple[str, float, str]] = []
    for kind in kinds:
        ctrl = build_controller(sc0, kind)
        sc, note = sc0, ""
        _, n_probe, probe = _time_compiled(sc, ctrl, plant, 2.0, build_dir)
        if probe.diverged and probe.t_diverged < 1.0:
            dt = _stable_dt(ctrl, sc.dt)
            sc = sc0.replace(dt=dt, log_dt=dt * max(1, round(sc0.log_dt / dt)))
            note = f" [dt={dt:.2g} s: loop leaves the envelope at dt={sc0.dt}]"
        steps_c = 20000
        wall_c, n_c, res_c = _time_compiled(sc, ctrl, plant, steps_c * sc.dt, build_dir)
        wall_p, n_p = _time_python(sc, ctrl, plant, min(200, n_c) * sc.dt)
        per_c, per_p = wall_c / n_c, wall_p / n_p
        steps_per_s = 1.0 / sc0.dt
        rows += [
            (f"{kind}: python backend cost per simulated s{note}", per_p * steps_per_s, "s/s"),
            (f"{kind}: compiled backend cost per simulated s{note}", per_c * steps_per_s, "s/s"),
            (f"{kind}: speed-up compiled / python", per_p / per_c, "x"),
        ]
        lib = prepare_library(sc0, ctrl, build_dir)
        from .build import envelope_offset
        from .closed_loop import closed_loop
        from .generate import ClosedLoopUnit
        from .symbolic_controllers import from_runtime
        from .symbolic_plant import plant_model

        cl = closed_loop(plant_model(sc0), from_runtime(ctrl))
        step = ClosedLoopUnit.from_rhs("b", kind, cl.rhs, cl.log, cl.env,
                                       envelope_offset(cl)).step
        ops = operation_count(step)
        rows += [
            (f"{kind}: flops per closed-loop RK4 step", float(ops["flops"]), "flop"),
            (f"{kind}: transcendental calls per step", float(ops["transcendental"]), "call"),
            (f"{kind}: time per step (C)", per_c * 1e9, "ns"),
            (f"{kind}: achieved arithmetic rate", ops["flops"] / per_c / 1e9, "GFLOP/s"),
        ]
        if kind == "rd3":
            n600 = int(round(600.0 / sc0.dt))
            if not note:
                w600, _, r600 = _time_compiled(sc0, ctrl, plant, 600.0, build_dir)
                label = "rd3: 600 s fig6-1b CPU time (C, one core)"
                if r600.diverged:
                    label += f" [diverged at {r600.t_diverged} s]"
                rows.append((label, w600, "s"))
            else:
                rows.append(("rd3: 600 s fig6-1b CPU time (C), per-step cost x "
                             f"{n600} steps{note}", per_c * n600, "s"))
        del lib
    return rows
