"""What a run feeds its closed loop, prepared once for both backends.

* ``r`` - exogenous signals sampled at the RK4 stage times: row ``2k`` is ``t_k``, row
  ``2k + 1`` is ``t_k + h/2`` (``2 n + 1`` rows): shaped commands (``vfa.sim.reference``, in
  closed form), input and output sinusoids, gusts;
* ``noise`` - white noise drawn from the scenario's seed, one sample per step, held over the
  step (``n + 1`` rows: inputs first, then outputs, :mod:`vfa.sim.disturbances`);
* ``p`` - the plant's run parameters; ``x0`` - ``[plant; actuators; controller]``.

Examples
--------
>>> from vfa.sim.scenario import load_scenario  # doctest: +SKIP
>>> ri = run_inputs(load_scenario("fig6-1b").replace(t_final=1.0), plant, law)  # doctest: +SKIP
>>> ri.r.shape  # doctest: +SKIP
(401, 8)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .disturbances import Disturbances, disturbances_from_spec
from .plant import SimPlant
from .reference import CommandSignal
from .scenario import Scenario

__all__ = ["RunInputs", "RunOutput", "run_inputs", "stage_times"]


@dataclass(frozen=True, eq=False)
class RunInputs:
    """The tables and vectors of one run (module docstring)."""

    scenario: Scenario
    h: float
    n_steps: int
    every: int
    x0: np.ndarray
    p: np.ndarray
    r: np.ndarray
    noise: np.ndarray
    cmd: CommandSignal
    dist: Disturbances


@dataclass(frozen=True, eq=False)
class RunOutput:
    """What a backend's loop produced: the log rows and how it ended."""

    log: np.ndarray
    k_end: int
    why: int  # 0 completed, 1 envelope, 2 non-finite
    x_final: np.ndarray
    cpu_time: float
    wall_time: float
    extra: dict = field(default_factory=dict)


def stage_times(n_steps: int, h: float) -> np.ndarray:
    """``t_0, t_0 + h/2, t_1, ..., t_n`` (``2 n + 1`` values)."""
    t = np.empty(2 * n_steps + 1)
    t[0::2] = np.arange(n_steps + 1) * h
    t[1::2] = t[0:-1:2] + 0.5 * h
    return t


def _stage_signals(plant: SimPlant, dist: Disturbances, cmd: CommandSignal,
                   t_stage: np.ndarray) -> np.ndarray:
    lay = plant.model.exo_layout
    r = np.zeros((t_stage.size, lay.size))
    r[:, lay.slice("z_cmd")] = np.asarray(cmd(t_stage)).reshape(t_stage.size, -1)
    if dist.has_sine:
        s = np.sin(dist.omega * t_stage)
        r[:, lay.slice("sine_in")] = s[:, None] * dist.sine_input
        r[:, lay.slice("sine_out")] = s[:, None] * dist.sine_output
    if dist.gusts:
        buf = np.zeros(dist.n_d)
        gs = lay.slice("gust")
        for j, t in enumerate(t_stage):
            r[j, gs] = dist.gust(float(t), buf)
    return r


def run_inputs(sc: Scenario, plant: SimPlant, law, x0=None) -> RunInputs:
    """The inputs of scenario ``sc`` (its overrides already applied) with ``law``."""
    h = sc.dt
    n_steps = int(round(sc.t_final / h))
    every = int(round(sc.log_dt / h))
    dist = disturbances_from_spec(sc.noise, sc.sine, sc.gusts, plant.m, plant.output_is_angle,
                                  plant.disturbance_names, plant.input_is_angle)
    cmd = CommandSignal.from_spec(sc.commands, sc.tracked, sc.plant.eta0_deg)
    w_in, w_out = dist.noise_table(n_steps + 1, sc.seed)
    nz = plant.model.noise_layout
    noise = np.zeros((n_steps + 1, nz.size))
    noise[:, nz.slice("noise_in")] = w_in
    noise[:, nz.slice("noise_out")] = w_out
    if x0 is None:
        x0 = np.concatenate([plant.x0, law.initial_state()])
    x0 = np.asarray(x0, dtype=float).ravel()
    if x0.size != plant.n_x + law.n_xc:
        raise ValueError(f"initial state has {x0.size} entries, the closed loop "
                         f"{plant.n_x + law.n_xc}")
    return RunInputs(scenario=sc, h=h, n_steps=n_steps, every=every, x0=x0, p=plant.p,
                     r=_stage_signals(plant, dist, cmd, stage_times(n_steps, h)),
                     noise=noise, cmd=cmd, dist=dist)
