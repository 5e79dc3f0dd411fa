"""What a run feeds its closed loop, prepared once for both backends, produced in windows.

* ``r`` - exogenous signals sampled at the RK4 stage times: row ``2k`` is ``t_k``, row
  ``2k + 1`` is ``t_k + h/2`` (``2 n + 1`` rows): shaped commands (``vfa.sim.scenarios.reference``,
  in closed form), input and output sinusoids, gusts;
* ``noise`` - white noise drawn from the scenario's seed, one sample per step, held over the
  step (``n + 1`` rows: inputs first, then outputs, :mod:`vfa.sim.scenarios.disturbances`);
* ``p`` - the plant's run parameters (then the law's run-time gains, if any); ``x0`` -
  ``[plant; actuators; controller]``.

The backends never hold the tables of a whole run: :meth:`RunInputs.windows` yields them
``WINDOW_STEPS`` steps at a time (a whole number of logging intervals), each row computed by
the same operations as in one table of the whole run (stage times ``k h`` from the integer
``k``; the noise drawn from the same generator streams in the same order), so a run's memory
is bounded by what it logs, not by its number of steps, and its results do not depend on the
window size. ``RunInputs.r`` and ``RunInputs.noise`` are the whole-run tables, for the tools
that want them (peers, short runs).

Examples
--------
>>> from vfa.sim.scenarios.scenario import load_scenario  # doctest: +SKIP
>>> ri = run_inputs(load_scenario("fig6-1b").replace(t_final=1.0), plant, law)  # doctest: +SKIP
>>> ri.r.shape  # doctest: +SKIP
(401, 8)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from vfa.sim.loop.closed_loop import run_parameters
from vfa.sim.loop.plant import SimPlant
from vfa.sim.scenarios.disturbances import Disturbances, disturbances_from_spec
from vfa.sim.scenarios.libm import libm_sin
from vfa.sim.scenarios.reference import CommandSignal
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["RunInputs", "RunOutput", "run_inputs", "stage_times", "InputTables", "FixedTables",
           "ScenarioTables", "WINDOW_STEPS"]


#: Steps per window of :meth:`RunInputs.windows` (rounded up to whole logging intervals).
WINDOW_STEPS = 1 << 16


class InputTables:
    """Rows of ``r`` and ``noise`` for steps ``k0 .. k0 + n`` (both ends), window after window.

    :meth:`windows` yields ``(k0, n, r, noise)`` with ``r`` of ``2 n + 1`` and ``noise`` of
    ``n + 1`` rows; consecutive windows share their boundary step's rows.
    """

    def windows(self, n_steps: int, size: int):
        """Consecutive windows of ``size`` steps (the last one shorter) up to ``n_steps``."""
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class FixedTables(InputTables):
    """Given whole-run tables (windows are slices of them)."""

    r: np.ndarray
    noise: np.ndarray

    def windows(self, n_steps: int, size: int):
        for k0 in range(0, max(n_steps, 1), size):
            n = min(size, n_steps - k0)
            yield k0, n, self.r[2 * k0:2 * (k0 + n) + 1], self.noise[k0:k0 + n + 1]


@dataclass(frozen=True, eq=False)
class ScenarioTables(InputTables):
    """The tables of a scenario's run, computed window by window (module docstring)."""

    plant: SimPlant
    dist: Disturbances
    cmd: CommandSignal
    h: float
    seed: int

    def windows(self, n_steps: int, size: int):
        noise = self.dist.noise_stream(n_steps + 1, self.seed)
        nz = self.plant.model.noise_layout
        last = None
        for k0 in range(0, max(n_steps, 1), size):
            n = min(size, n_steps - k0)
            w_in, w_out = noise.rows(n + 1 if last is None else n)
            tab = np.zeros((n + 1, nz.size))
            first = 0 if last is None else 1
            if last is not None:
                tab[0] = last
            tab[first:, nz.slice("noise_in")] = w_in
            tab[first:, nz.slice("noise_out")] = w_out
            last = tab[-1].copy()
            yield (k0, n, _stage_signals(self.plant, self.dist, self.cmd,
                                         stage_times(n, self.h, k0)), tab)


@dataclass(frozen=True, eq=False)
class RunInputs:
    """The run parameters and input tables of one run (module docstring)."""

    scenario: Scenario
    h: float
    n_steps: int
    every: int
    x0: np.ndarray
    p: np.ndarray
    cmd: CommandSignal
    dist: Disturbances
    tables: InputTables
    _whole: list = field(default_factory=list, repr=False)

    def windows(self, size: int | None = None):
        """``(k0, n, r, noise)`` windows of the run (:class:`InputTables`), ``size`` steps
        (default :data:`WINDOW_STEPS`) rounded up to a whole number of logging intervals."""
        size = WINDOW_STEPS if size is None else int(size)
        size = self.every * max(1, -(-size // self.every))
        return self.tables.windows(self.n_steps, size)

    def whole(self) -> tuple[np.ndarray, np.ndarray]:
        """The whole run's tables ``r (2 n + 1, nr)`` and ``noise (n + 1, nn)`` (one window)."""
        if isinstance(self.tables, FixedTables):
            return self.tables.r, self.tables.noise
        if not self._whole:  # computed once (the backends never ask for them)
            (_, _, r, noise), = self.tables.windows(self.n_steps, max(self.n_steps, 1))
            self._whole.extend((r, noise))
        return self._whole[0], self._whole[1]

    @property
    def r(self) -> np.ndarray:
        """The whole run's stage table ``(2 n + 1, nr)`` (:meth:`whole`)."""
        return self.whole()[0]

    @property
    def noise(self) -> np.ndarray:
        """The whole run's noise table ``(n + 1, nn)`` (:meth:`whole`)."""
        return self.whole()[1]

    def window(self, x0: np.ndarray, k0: int, n: int) -> RunInputs:
        """The inputs of steps ``k0 .. k0 + n`` of this run, starting from ``x0``."""
        r, noise = self.whole()
        return RunInputs(scenario=self.scenario, h=self.h, n_steps=n, every=self.every,
                         x0=x0, p=self.p, cmd=self.cmd, dist=self.dist,
                         tables=FixedTables(r[2 * k0:2 * (k0 + n) + 1], noise[k0:k0 + n + 1]))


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


def stage_times(n_steps: int, h: float, k0: int = 0) -> np.ndarray:
    """``t_k0, t_k0 + h/2, t_k0+1, ..., t_k0+n`` (``2 n + 1`` values, ``t_k = k h``)."""
    t = np.empty(2 * n_steps + 1)
    t[0::2] = np.arange(k0, k0 + n_steps + 1) * h
    t[1::2] = t[0:-1:2] + 0.5 * h
    return t


def _stage_signals(plant: SimPlant, dist: Disturbances, cmd: CommandSignal,
                   t_stage: np.ndarray) -> np.ndarray:
    lay = plant.model.exo_layout
    r = np.zeros((t_stage.size, lay.size))
    r[:, lay.slice("z_cmd")] = np.asarray(cmd(t_stage)).reshape(t_stage.size, -1)
    if dist.has_sine:
        s = libm_sin(dist.omega * t_stage)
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
    if x0 is None:
        x0 = np.concatenate([plant.x0, law.initial_state()])
    x0 = np.asarray(x0, dtype=float).ravel()
    if x0.size != plant.n_x + law.n_xc:
        raise ValueError(f"initial state has {x0.size} entries, the closed loop "
                         f"{plant.n_x + law.n_xc}")
    return RunInputs(scenario=sc, h=h, n_steps=n_steps, every=every, x0=x0,
                     p=run_parameters(plant.p, law),
                     cmd=cmd, dist=dist,
                     tables=ScenarioTables(plant=plant, dist=dist, cmd=cmd, h=h, seed=sc.seed))
