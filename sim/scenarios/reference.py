"""Command signals: piecewise-constant steps, optionally shaped by a first-order filter.

The thesis drives its simulations with step commands on ``eta`` and ``A_z``; we shape them
with a unit-gain first-order prefilter of time constant ``tau`` ("filtered steps"), in
closed form so the command is exact at every RK4 stage time (``exp`` of the C library,
:mod:`vfa.sim.scenarios.libm`)::

    r(t) = r_0 + sum_k dr_k (1 - exp(-(t - t_k) / tau)) 1[t >= t_k]    (tau = 0: raw steps)

Commands are converted to the controller's units and deviations: ``eta`` in rad relative
to the reference trim ``eta0``; ``A_z`` in ft/s^2.

Examples
--------
>>> from vfa.sim.scenarios.scenario import CommandChannel, CommandSpec
>>> spec = CommandSpec(channels=(("az", CommandChannel(0.0, ((1.0, 2.0),))),), shaping_tau=0.0)
>>> r = CommandSignal.from_spec(spec, ("az",), eta0_deg=10.0)
>>> r.raw(0.5).tolist(), r.raw(1.0).tolist()
([0.0], [2.0])
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from vfa.sim.scenarios.libm import libm_exp
from vfa.sim.scenarios.scenario import CommandSpec

__all__ = ["CommandSignal", "to_controller_units"]


def to_controller_units(channel: str, value: float, eta0_deg: float) -> float:
    """Scenario units (``eta_deg`` absolute deg, ``az`` ft/s^2) -> controller deviations."""
    if channel == "eta_deg":
        return math.radians(value - eta0_deg)
    return float(value)


@dataclass(frozen=True, eq=False)
class CommandSignal:
    """Shaped step commands for the tracked channels (controller units).

    Attributes
    ----------
    channels : tuple of str
    initial : ndarray (d,)
    times : tuple of ndarray
        Step times per channel.
    jumps : tuple of ndarray
        Step sizes per channel (controller units).
    tau : float
        Prefilter time constant (s).
    """

    channels: tuple[str, ...]
    initial: np.ndarray
    times: tuple[np.ndarray, ...]
    jumps: tuple[np.ndarray, ...]
    tau: float

    @classmethod
    def from_spec(cls, spec: CommandSpec, tracked: tuple[str, ...], eta0_deg: float):
        """Build the signal of the ``tracked`` channels from a ``[commands]`` table."""
        init, times, jumps = [], [], []
        for name in tracked:
            ch = spec.channel(name)
            v = [to_controller_units(name, ch.initial, eta0_deg)]
            v += [to_controller_units(name, val, eta0_deg) for _, val in ch.steps]
            init.append(v[0])
            times.append(np.array([t for t, _ in ch.steps], dtype=float))
            jumps.append(np.diff(np.array(v, dtype=float)))
        return cls(channels=tuple(tracked), initial=np.array(init, dtype=float),
                   times=tuple(times), jumps=tuple(jumps), tau=float(spec.shaping_tau))

    def raw(self, t: float | np.ndarray) -> np.ndarray:
        """Unshaped (step) commands at ``t`` (shape ``(d,)`` or ``(len(t), d)``)."""
        return self._eval(t, shaped=False)

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """Shaped commands at ``t``."""
        return self._eval(t, shaped=self.tau > 0)

    def _eval(self, t, shaped: bool) -> np.ndarray:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.tile(self.initial, (tt.size, 1))
        for j in range(len(self.channels)):
            for tk, dk in zip(self.times[j], self.jumps[j], strict=True):
                on = tt >= tk
                if shaped:
                    out[on, j] += dk * (1.0 - libm_exp(-(tt[on] - tk) / self.tau))
                else:
                    out[on, j] += dk
        return out[0] if np.ndim(t) == 0 else out

    def change_times(self) -> np.ndarray:
        """Sorted union of all step times (segment boundaries for the metrics)."""
        if not self.times:
            return np.zeros(0)
        # sorted(set()) rather than np.unique: the same values, without importing numpy.ma
        return np.array(sorted({float(v) for x in self.times for v in np.ravel(x)}))
