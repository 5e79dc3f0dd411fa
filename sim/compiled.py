"""``run_compiled``: the compiled closed-loop backend of ``vfa sim --backend compiled``.

The run is the same as :func:`vfa.sim.simulate.simulate` (same scenario overrides, reference
trim, commands at the RK4 stage times, per-step noise table drawn from the same seed, same
envelope check and logging rule) but the whole loop runs in the generated C library; the
Python side only prepares the input tables and unpacks the log into the simulator's
:class:`~vfa.sim.simulate.SimResult`, so every consumer of the Python backend (metrics,
plots, CLI output) works unchanged.

Examples
--------
>>> from vfa.sim.scenario import load_scenario  # doctest: +SKIP
>>> res = run_compiled(load_scenario("fig6-1b"), controller, t_final=60.0)  # doctest: +SKIP
>>> res.extra["backend"]  # doctest: +SKIP
'compiled'
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from .build import BuiltLibrary, build_controller_library
from .symbolic_controllers import from_runtime
from .symbolic_plant import ENVELOPE_LIMITS, plant_model, plant_parameters
from .wrapper import CompiledClosedLoop

#: Default build directory of the cached libraries.
DEFAULT_BUILD_DIR = Path("build") / "codegen"

#: One CompiledClosedLoop (work struct + log buffer) per library, per thread: concurrent
#: runs (threads of a Dask worker, a thread pool) never share scratch memory.
_LOOPS = threading.local()


def _loop_for(lib: BuiltLibrary) -> CompiledClosedLoop:
    """This thread's closed-loop instance of ``lib`` (created on first use)."""
    cache = getattr(_LOOPS, "by_library", None)
    if cache is None:
        cache = _LOOPS.by_library = {}
    key = (str(lib.shared), lib.closed_loop_prefix)
    if key not in cache:
        cache[key] = CompiledClosedLoop(lib.shared, lib.closed_loop_prefix)
    return cache[key]


def envelope_values() -> list[float]:
    """The simulator's envelope limits in the order of ``ENVELOPE_LIMITS``."""
    from vfa.sim.plant import ENVELOPE

    vals = {"alpha_max": ENVELOPE["alpha"], "eta_max": ENVELOPE["eta"], "q_max": ENVELOPE["q"],
            "V_min": ENVELOPE["V"][0], "V_max": ENVELOPE["V"][1]}
    return [float(vals[k]) for k in ENVELOPE_LIMITS]


def prepare_library(scenario, controller, build_dir: str | Path | None = None) -> BuiltLibrary:
    """Build (or reuse) the library of ``controller`` for the scenario's plant structure."""
    ctrl = from_runtime(controller)
    return build_controller_library(ctrl, plant_model(scenario), build_dir or DEFAULT_BUILD_DIR)


def stage_signals(sc, plant, pm, n_steps: int, h: float) -> np.ndarray:
    """Exogenous signals at the RK4 stage times, rows ``2k -> t_k``, ``2k+1 -> t_k + h/2``."""
    from vfa.sim.disturbances import disturbances_from_spec
    from vfa.sim.reference import CommandSignal

    dist = disturbances_from_spec(sc.noise, sc.sine, sc.gusts, plant.m, plant.output_is_angle,
                                  plant.disturbance_names)
    cmd = CommandSignal.from_spec(sc.commands, sc.tracked, sc.plant.eta0_deg)
    lay = pm.exo_layout
    r = np.zeros((2 * n_steps + 1, lay.size))
    t_grid = np.arange(n_steps + 1) * h
    t_half = t_grid[:-1] + 0.5 * h
    r[0::2, lay.slice("z_cmd")] = cmd(t_grid).reshape(n_steps + 1, -1)
    if n_steps:
        r[1::2, lay.slice("z_cmd")] = cmd(t_half).reshape(n_steps, -1)
    t_stage = np.empty(2 * n_steps + 1)
    t_stage[0::2], t_stage[1::2] = t_grid, t_half
    if dist.has_sine:
        s = np.sin(dist.omega * t_stage)
        r[:, lay.slice("sine_in")] = s[:, None] * dist.sine_input
        r[:, lay.slice("sine_out")] = s[:, None] * dist.sine_output
    if dist.gusts:
        buf = np.zeros(dist.n_d)
        gs = lay.slice("gust")
        for j, t in enumerate(t_stage):
            r[j, gs] = dist.gust(float(t), buf)
    return r, dist, cmd


def run_compiled(scenario, controller: Any, *, plant=None, t_final: float | None = None,
                 dt: float | None = None, seed: int | None = None,
                 log_dt: float | None = None, build_dir: str | Path | None = None,
                 x0=None):
    """Run the scenario's closed loop with the compiled ``controller``.

    Parameters
    ----------
    scenario : vfa.sim.scenario.Scenario
        Nonlinear-plant scenario.
    controller : vfa.controller.runtime controller
        The Python reference controller (from ``make_controller``); its kind, gain schedule
        and options are compiled into C (cached), its ``adaptive_parameters`` maps the
        logged controller states to the logged parameters.
    plant : vfa.sim.plant.SimPlant, optional
        Prebuilt simulator plant (metadata of the result record).
    t_final, dt, seed, log_dt : optional
        Overrides, as in :func:`vfa.sim.simulate.simulate`.
    build_dir : path, optional
        Cache directory of the generated libraries (default ``build/codegen``).
    x0 : array, optional
        Initial closed-loop state ``[plant states; controller states]`` (default: the
        simulator's reference trim and the controller's initial state).

    Returns
    -------
    vfa.sim.simulate.SimResult
        Same record as the Python backend; ``extra`` holds ``backend``, library path and
        build key.
    """
    from vfa.model import build_model
    from vfa.sim.plant import build_plant, reference_trim
    from vfa.sim.simulate import SimResult, apply_overrides, envelope_violation

    sc = apply_overrides(scenario, t_final, dt, seed, log_dt)
    pm = plant_model(sc)
    lib = prepare_library(sc, controller, build_dir)
    sim_plant = plant if plant is not None else build_plant(sc)
    tp = lin = None
    if sc.plant.kind == "nonlinear":
        tp, lin = reference_trim(build_model(sc.plant.variant), sc.plant.eta0_deg,
                                 sc.plant.etadot0_deg_s)
    h = sc.dt
    n_steps = int(round(sc.t_final / h))
    every = int(round(sc.log_dt / h))
    r, dist, cmd = stage_signals(sc, sim_plant, pm, n_steps, h)
    w_in, w_out = dist.noise_table(n_steps + 1, sc.seed)
    nz = pm.noise_layout
    noise = np.zeros((n_steps + 1, nz.size))
    noise[:, nz.slice("noise_in")] = w_in
    noise[:, nz.slice("noise_out")] = w_out
    p = plant_parameters(pm, sc, tp, lin, envelope_values())
    xc0 = np.asarray(controller.initial_state(), dtype=float).ravel()
    if x0 is None:
        x0 = np.concatenate([np.asarray(sim_plant.x0, dtype=float), xc0])

    loop = _loop_for(lib)
    c0, t0 = time.process_time(), time.perf_counter()
    out = loop.run(x0, p, r, noise, h, n_steps, every)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    res = to_sim_result(sc, controller, sim_plant, pm, lib, out, h, every, cmd, wall,
                        SimResult, envelope_violation, x0=x0)
    res.extra["cpu_time"] = cpu
    return res


def to_sim_result(sc, controller, sim_plant, pm, lib, out, h, every, cmd, wall, SimResult,
                  envelope_violation, x0):
    """Unpack the C log (and the initial / final joint states) into the simulator's
    result record."""
    log, n_logged, k_end, why = out["log"], out["n_logged"], out["k_end"], out["why"]
    rows = log[:n_logged]
    lay = _log_layout(lib)
    sig = {name: rows[:, sl] for name, sl in lay.items()}
    n_x = sim_plant.n_x
    X = sig["X"]
    k_rows = np.arange(n_logged) * every
    if why and n_logged and k_end % every != 0:
        k_rows[-1] = k_end
    t = k_rows * h
    xc = X[:, n_x:]
    params = np.array([np.asarray(controller.adaptive_parameters(row), dtype=float).ravel()
                       for row in xc]).reshape(n_logged, -1)
    m = pm.m
    xa0 = pm.state_layout.slice("xa").start
    diverged = bool(why)
    reason = ""
    if why == 1:
        reason = envelope_violation(sig["env"][-1])
    elif why == 2:
        reason = "non-finite closed-loop state"
    return SimResult(
        scenario=sc, controller_name=str(getattr(controller, "name", "?")), plant=sim_plant,
        t=t, x=X[:, :n_x].copy(), u=sig["u"].copy(), y=sig["y"].copy(), z=sig["z"].copy(),
        z_cmd=r_cmd(cmd, t), z_cmd_raw=cmd.raw(t).reshape(n_logged, -1), params=params,
        delta=X[:, xa0:xa0 + m].copy(), delta_rate=sig["delta_rate"].copy(),
        surf=sig["surf"].copy(), diverged=diverged, reason=reason,
        t_diverged=float(k_end * h) if diverged else None, wall_time=wall,
        n_steps=int(k_end), dt=h, seed=sc.seed,
        xc0=np.asarray(x0, dtype=float).ravel()[n_x:].copy(),
        x_final=np.asarray(out["x_final"][:n_x], dtype=float).copy(),
        xc_final=np.asarray(out["x_final"][n_x:], dtype=float).copy(),
        extra={"backend": "compiled", "library": str(lib.shared),
               "build_key": lib.manifest["key"], "sched": sig["sched"][:, 0].copy()},
    )


def r_cmd(cmd, t: np.ndarray) -> np.ndarray:
    """Shaped commands at the logged times (as the simulator logs them)."""
    return np.asarray(cmd(t)).reshape(t.size, -1)


def _log_layout(lib: BuiltLibrary) -> dict[str, slice]:
    return {name: slice(start, stop) for name, _shape, start, stop in lib.manifest["layout"]["log"]}
