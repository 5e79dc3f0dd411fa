"""Closed-loop simulation: one entry point, two backends running the same Functions.

``simulate(scenario, law, backend="python" | "compiled")`` builds the closed loop of the
scenario's plant and the law (:mod:`vfa.sim.loop.closed_loop`), prepares its inputs
(:mod:`vfa.sim.loop.run_inputs`) and runs the fixed-step loop:

1. before step ``k``: the envelope quantities and the state are checked (a violation stops
   the run, "diverged", with the reason and the time);
2. ``X_{k+1}, k1 = step(X_k, r(t_k), r(t_k + h/2), r(t_{k+1}), noise_k, p, h)`` (RK4); a
   non-finite ``k1`` or state stops the run;
3. every ``log_dt`` (and at the stop) the signals ``log(X_k, r(t_k), noise_k, p)`` are
   recorded.

The Python backend runs this loop in Python around CasADi's evaluation of ``step``, ``log``,
``env``; the compiled backend runs it in generated C (``vfa.codegen``) around the same
Functions. Both return the same :class:`SimResult`.

Examples
--------
>>> from vfa.sim.scenarios.scenario import load_scenario
>>> from vfa.sim.loop.controllers import build_controller
>>> sc = load_scenario("fig4-5a").replace(t_final=1.0)
>>> res = simulate(sc, build_controller(sc, "baseline"))
>>> res.diverged, float(res.t[-1])
(False, 1.0)
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from vfa.model.fastcall import FastFunction
from vfa.sim.loop.closed_loop import ClosedLoop, closed_loop
from vfa.sim.loop.compiled import DEFAULT_BUILD_DIR, run_compiled_loop
from vfa.sim.loop.input_delay import delay_state, delay_steps, delayed_closed_loop
from vfa.sim.loop.plant import SimPlant, build_plant
from vfa.sim.loop.run_inputs import RunInputs, RunOutput, run_inputs
from vfa.sim.loop.stepsize import check_step_size
from vfa.sim.scenarios.scenario import Scenario, ScenarioError

__all__ = ["SimResult", "RunOutput", "apply_overrides", "simulate", "law_layout", "BACKENDS"]

#: The simulator backends.
BACKENDS = ("python", "compiled")


@dataclass(frozen=True, eq=False)
class SimResult:
    """A logged closed-loop run (arrays sampled every ``log_dt``).

    Attributes
    ----------
    t : ndarray (N,)
    x : ndarray (N, n_x)
        Plant state (absolute for the nonlinear plant) incl. actuator states.
    u : ndarray (N, m)
        Actuator commands from the controller (deviations from the reference trim).
    y : ndarray (N, p)
        Measurements given to the controller (with noise/disturbance).
    z, z_cmd : ndarray (N, d)
        True tracked outputs and their (shaped) commands, controller units.
    z_cmd_raw : ndarray (N, d)
        Unshaped step commands.
    params : ndarray (N, n_theta)
        Adaptive parameters (empty columns for the baseline).
    xc : ndarray (N, n_xc)
        Controller state (the law's ``layout``; e.g. rd3's held tuner time scales).
    delta, delta_rate : ndarray (N, m)
        Actuator deflections (deviation) and rates (rad, rad/s).
    surf : ndarray (N, m)
        Effective (uncertainty-mixed) absolute surface deflections (rad).
    diverged : bool
    reason : str
    t_diverged : float or None
    wall_time : float
        Seconds spent in the integration loop.
    """

    scenario: Scenario
    controller_name: str
    plant: SimPlant
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    y: np.ndarray
    z: np.ndarray
    z_cmd: np.ndarray
    z_cmd_raw: np.ndarray
    params: np.ndarray
    delta: np.ndarray
    delta_rate: np.ndarray
    surf: np.ndarray
    diverged: bool
    reason: str
    t_diverged: float | None
    wall_time: float
    n_steps: int
    dt: float
    seed: int
    xc0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x_final: np.ndarray = field(default_factory=lambda: np.zeros(0))
    xc_final: np.ndarray = field(default_factory=lambda: np.zeros(0))
    xc: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    extra: dict = field(default_factory=dict)

    @property
    def t_end(self) -> float:
        """Last simulated time."""
        return float(self.t[-1]) if self.t.size else 0.0


def apply_overrides(scenario: Scenario, t_final: float | None = None,
                    dt: float | None = None, seed: int | None = None,
                    log_dt: float | None = None) -> Scenario:
    """``scenario`` with the given run settings replaced; a new ``dt`` without ``log_dt``
    keeps the logging interval a whole number of steps (both backends use this rule)."""
    changes = {k: v for k, v in (("t_final", t_final), ("dt", dt), ("seed", seed),
                                 ("log_dt", log_dt)) if v is not None}
    for k in ("t_final", "dt", "log_dt"):
        if k in changes and not (np.isfinite(changes[k]) and changes[k] > 0):
            raise ScenarioError(f"{k} must be a positive finite number of seconds, got "
                                f"{changes[k]}")
    if "dt" in changes and "log_dt" not in changes:
        k = max(1, round(scenario.log_dt / changes["dt"]))
        changes["log_dt"] = k * changes["dt"]
    return scenario.replace(**changes) if changes else scenario


def simulate(scenario: Scenario, law: Any, *, backend: str = "python",
             plant: SimPlant | None = None, t_final: float | None = None,
             dt: float | None = None, seed: int | None = None, log_dt: float | None = None,
             x0=None, build_dir=None, check_dt: bool = True,
             progress: Callable[[float, float], None] | None = None,
             delay_capacity: int | None = None) -> SimResult:
    """Run the scenario's closed loop with ``law`` (a ``vfa.controller.runtime.Law``).

    Parameters
    ----------
    scenario : Scenario
    law : Law
    backend : {"python", "compiled"}
    plant : SimPlant, optional
        Prebuilt plant of the scenario (saves the trim when running several laws).
    t_final, dt, seed, log_dt : optional
        Override the scenario's values.
    x0 : array, optional
        Initial ``[plant; actuators; controller]`` state (default: reference trim, ``xc0``).
    build_dir : path, optional
        Cache of the generated libraries (compiled backend; default ``build/codegen``).
    check_dt : bool
        Refuse a ``dt`` beyond the RK4 stability limit of the loop's fastest stable mode at
        ``t = 0`` (:func:`vfa.sim.loop.stepsize.check_step_size`, a few ms), naming the mode and a
        ``dt`` that works; a run that cannot be stable is not started.
    progress : callable, optional
        ``progress(t, t_final)`` called every ~1 % of the run and at its end (Python
        backend; the compiled backend calls it once, at the end).
    delay_capacity : int, optional
        With the scenario's ``[plant] input_delay`` of ``D >= 1`` steps: the slots of the
        delay line (default ``D``; runs of one capacity share one compiled library,
        :mod:`vfa.sim.loop.input_delay`).

    Returns
    -------
    SimResult

    Raises
    ------
    StepSizeError
        ``dt`` exceeds the RK4 limit (with ``check_dt``).
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
    sc = apply_overrides(scenario, t_final, dt, seed, log_dt)
    p = plant if plant is not None else build_plant(sc)
    if check_dt:
        check_step_size(sc, law, p, hint="use dt <= {dt_ok} s (simulate(..., dt=...)) or "
                        "check_dt=False")
    build_dir = (build_dir or DEFAULT_BUILD_DIR) if backend == "compiled" else None
    n_delay = delay_steps(sc.plant.input_delay, sc.dt)
    inputs = run_inputs(sc, p, law, x0)
    if n_delay:
        cl = delayed_closed_loop(p.model, law, delay_capacity or n_delay, cache_dir=build_dir)
        inputs = dataclasses.replace(inputs, x0=np.concatenate([inputs.x0,
                                                                delay_state(cl, n_delay)]))
    else:
        cl = closed_loop(p.model, law, cache_dir=build_dir)
    if backend == "compiled":
        out = run_compiled_loop(cl, inputs, build_dir)
    else:
        out = run_python_loop(cl, inputs, progress)
    if progress is not None:
        progress(out.k_end * inputs.h, inputs.n_steps * inputs.h)
    return result_from_run(sc, law, p, cl, inputs, out, backend)


def run_python_loop(cl: ClosedLoop, ri: RunInputs,
                    progress: Callable[[float, float], None] | None = None) -> RunOutput:
    """The fixed-step loop of the module docstring, in Python around CasADi's evaluation
    (``progress(t, t_final)`` every ~1 % of the steps when given), over the input windows
    of :meth:`RunInputs.windows` (step ``k`` reads row ``k - k0`` of its window)."""
    step, log, env = FastFunction(cl.step), FastFunction(cl.log), FastFunction(cl.env)
    rhs = FastFunction(cl.rhs)
    lo, hi = _limits(cl, ri.p)
    x, p, h, n = ri.x0.copy(), ri.p, ri.h, ri.n_steps
    rows, why, k, done = [], 0, 0, False
    every = max(1, n // 100)
    c0, t0 = time.process_time(), time.perf_counter()
    for k0, n_w, r, noise in ri.windows():
        while True:
            if progress is not None and k % every == 0 and 0 < k < n:
                progress(k * h, n * h)
            j = k - k0
            e = env(x, p)[0]
            stop = 1 if (e.size and not (np.all(lo <= e) and np.all(e <= hi))) else 0
            if not stop:
                if k < n:
                    xn, k1 = step(x, r[2 * j], r[2 * j + 1], r[2 * j + 2], noise[j], p, h)
                else:
                    k1 = rhs(x, r[2 * j], noise[j], p)[0]
                if not (np.all(np.isfinite(k1)) and np.all(np.isfinite(x))):
                    stop = 2
            if k % ri.every == 0 or stop:
                rows.append(log(x, r[2 * j], noise[j], p)[0].copy())
            if stop or k >= n:
                why, done = stop, True
                break
            x[:] = xn
            k += 1
            if k == k0 + n_w and k < n:  # the next window starts at this step
                break
        if done:
            break
    return RunOutput(log=np.array(rows), k_end=k, why=why, x_final=x,
                     cpu_time=time.process_time() - c0, wall_time=time.perf_counter() - t0)


def _limits(cl: ClosedLoop, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    par = cl.param_layout.unpack(p)
    return np.asarray(par["env_lo"]), np.asarray(par["env_hi"])


def law_layout(law: Any) -> dict[str, Any]:
    """What figures need to read the logged parameters of ``law``: its ``kind``, the
    ``shapes`` of its state components and its ``parameter_components`` (in log order)."""
    return {"kind": law.kind, "shapes": dict(law.shapes),
            "parameter_components": list(law.parameter_components)}


def result_from_run(sc: Scenario, law: Any, plant: SimPlant, cl: ClosedLoop, ri: RunInputs,
                    out: RunOutput, backend: str) -> SimResult:
    """The result record of a run (same unpacking for both backends)."""
    if not out.log.shape[0]:
        raise RuntimeError("the run logged nothing")
    sig = cl.log_layout.unpack(out.log)
    n_x, h = plant.n_x, ri.h
    X = sig["X"]
    k_rows = np.arange(out.log.shape[0]) * ri.every
    if out.why and out.k_end % ri.every != 0:
        k_rows[-1] = out.k_end
    t = k_rows * h
    reason = ""
    if out.why == 1:
        reason = cl.plant.envelope.violation(sig["env"][-1])
    elif out.why == 2:
        reason = "non-finite closed-loop state"
    return SimResult(
        scenario=sc, controller_name=law.name, plant=plant, t=t, x=X[:, :n_x].copy(),
        u=sig["u"].copy(), y=sig["y"].copy(), z=sig["z"].copy(),
        z_cmd=np.asarray(ri.cmd(t)).reshape(t.size, -1),
        z_cmd_raw=np.asarray(ri.cmd.raw(t)).reshape(t.size, -1),
        params=law.adaptive_parameters(X[:, n_x:]), delta=sig["delta"].copy(),
        delta_rate=sig["delta_rate"].copy(), surf=sig["surf"].copy(),
        diverged=bool(out.why), reason=reason,
        t_diverged=float(out.k_end * h) if out.why else None, wall_time=out.wall_time,
        n_steps=int(out.k_end), dt=h, seed=sc.seed, xc0=ri.x0[n_x:].copy(),
        x_final=out.x_final[:n_x].copy(), xc_final=out.x_final[n_x:n_x + law.n_xc].copy(),
        xc=X[:, n_x:].copy(),
        extra={"backend": backend, "cpu_time": out.cpu_time,
               "sched": sig["sched"][:, 0].copy(), "law_layout": law_layout(law),
               **out.extra},
    )
