"""Exogenous signals of a run: seeded white noise, sinusoids, 1-cosine gusts.

* White noise on the actuator commands and on the measurements: drawn from
  ``numpy.random.default_rng(seed)`` once per fixed RK4 step (held over the step), in the
  order of one table of all steps' inputs, then one of their outputs (:class:`NoiseStream`
  reads them a window at a time), so a run is bit-for-bit
  reproducible for a given (seed, dt, t_final) and another seed gives another run. The std
  is per sample (the noise PSD therefore scales with dt; say so when comparing runs).
* Sinusoids ``a sin(omega t)`` on all input and/or output channels (Figs. 6-6, 6-7).
* Gusts: ``a (1 - cos(2 pi (t - t0) / T)) / 2`` on the model's air-mass velocity inputs.

Units: the scenario's ``unit = "deg"`` scales the amplitudes of angle-valued channels
(surfaces, q, eta; a linear plant's ``angle_inputs``/``angle_outputs``) by pi/180; ``A_z``
channels and other non-angle channels are in their own units either way.

Examples
--------
>>> import numpy as np
>>> d = Disturbances(input_std=np.array([1.0]), output_std=np.zeros(2))
>>> a = d.noise_table(4, seed=1)[0]; b = d.noise_table(4, seed=1)[0]
>>> bool(np.array_equal(a, b))
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from vfa.sim.scenarios.scenario import GustSpec, NoiseSpec, SineSpec

__all__ = ["Disturbances", "NoiseStream", "disturbances_from_spec"]


@dataclass(frozen=True, eq=False)
class Disturbances:
    """Per-channel exogenous signals (SI units: rad, rad/s, ft/s^2, ft/s).

    Attributes
    ----------
    input_std, output_std : ndarray
        White-noise std per input / output channel.
    sine_input, sine_output : ndarray
        Sinusoid amplitude per input / output channel.
    omega : float
        Sinusoid frequency (rad/s).
    gusts : tuple of (int, float, float, float)
        (disturbance index, start, duration, amplitude).
    n_d : int
        Number of model disturbance inputs.
    """

    input_std: np.ndarray
    output_std: np.ndarray
    sine_input: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sine_output: np.ndarray = field(default_factory=lambda: np.zeros(0))
    omega: float = 0.0
    gusts: tuple[tuple[int, float, float, float], ...] = ()
    n_d: int = 0

    @property
    def has_sine(self) -> bool:
        """Any non-zero sinusoid."""
        return bool(np.any(self.sine_input) or np.any(self.sine_output))

    def noise_table(self, n_steps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """Noise ``(n_steps, m)`` and ``(n_steps, p)``, one sample per step (the whole
        :meth:`noise_stream`)."""
        return self.noise_stream(n_steps, seed).rows(n_steps)

    def noise_stream(self, n_steps: int, seed: int) -> NoiseStream:
        """The noise of ``n_steps`` steps, read a few rows at a time (:class:`NoiseStream`)."""
        return NoiseStream(self.input_std, self.output_std, n_steps, seed)

    def sine(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Sinusoidal input and output disturbances at time ``t``."""
        s = math.sin(self.omega * t)
        return self.sine_input * s, self.sine_output * s

    def gust(self, t: float, out: np.ndarray) -> np.ndarray:
        """Fill ``out`` (length ``n_d``) with the gust velocities at ``t``."""
        out[:] = 0.0
        for idx, t0, dur, amp in self.gusts:
            if t0 <= t <= t0 + dur:
                out[idx] += 0.5 * amp * (1.0 - math.cos(2.0 * math.pi * (t - t0) / dur))
        return out


class NoiseStream:
    """The white noise of a run, row after row: the ``n_steps x m`` input samples of
    ``default_rng(seed)`` and then its ``n_steps x p`` output samples, as if drawn in one
    table each (the generator draws normals one after another whatever the block sizes; the
    output generator starts after the ``n_steps m`` input draws, skipped in blocks).

    Examples
    --------
    >>> s = NoiseStream(np.ones(1), np.ones(2), 5, seed=3)
    >>> a = np.vstack([s.rows(2)[1], s.rows(3)[1]])
    >>> d = Disturbances(input_std=np.ones(1), output_std=np.ones(2))
    >>> bool(np.array_equal(a, d.noise_table(5, seed=3)[1]))
    True
    """

    _SKIP_BLOCK = 1 << 16

    def __init__(self, input_std: np.ndarray, output_std: np.ndarray, n_steps: int,
                 seed: int):
        self.input_std, self.output_std = input_std, output_std
        self._in = np.random.default_rng(seed)
        self._out = np.random.default_rng(seed)
        left = int(n_steps) * input_std.size
        while left > 0:
            k = min(left, self._SKIP_BLOCK)
            self._out.standard_normal(k)
            left -= k

    def rows(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The next ``k`` rows: input noise ``(k, m)`` and output noise ``(k, p)``."""
        w_in = self._in.standard_normal((k, self.input_std.size)) * self.input_std
        w_out = self._out.standard_normal((k, self.output_std.size)) * self.output_std
        return w_in, w_out


def _scale(unit: str, angle_mask: np.ndarray) -> np.ndarray:
    return np.where(angle_mask, math.pi / 180.0 if unit == "deg" else 1.0, 1.0)


def disturbances_from_spec(
    noise: NoiseSpec,
    sine: SineSpec,
    gusts: tuple[GustSpec, ...],
    m: int,
    output_is_angle: tuple[bool, ...],
    disturbance_names: tuple[str, ...] = (),
    input_is_angle: tuple[bool, ...] | None = None,
) -> Disturbances:
    """Build :class:`Disturbances` from the scenario tables.

    Parameters
    ----------
    m : int
        Number of actuator command channels.
    output_is_angle : tuple of bool
        Per measured output, whether it is angle-valued (rad or rad/s).
    disturbance_names : tuple of str
        Names of the model's disturbance inputs (gust channels).
    input_is_angle : tuple of bool, optional
        Per command channel, whether it is an angle in rad (default: all, the VFA's
        surfaces); ``unit = "deg"`` scales only these.

    Examples
    --------
    >>> d = disturbances_from_spec(NoiseSpec(input_std=1.0, unit="deg"), SineSpec(), (), 1,
    ...                            (True, False))
    >>> round(float(d.input_std[0]), 6), d.output_std.tolist()
    (0.017453, [0.0, 0.0])
    """
    in_mask = (np.ones(m, dtype=bool) if input_is_angle is None
               else np.array(input_is_angle, dtype=bool).reshape(m))
    out_mask = np.array(output_is_angle, dtype=bool)
    p = out_mask.size
    in_noise = noise.input_std * _scale(noise.unit, in_mask)
    out_noise = noise.output_std * _scale(noise.unit, out_mask)
    s_in = (sine.amplitude if sine.inputs else 0.0) * _scale(sine.unit, in_mask)
    s_out = (sine.amplitude if sine.outputs else 0.0) * _scale(sine.unit, out_mask)
    g = []
    for gs in gusts:
        if gs.channel not in disturbance_names:
            raise ValueError(f"gust channel {gs.channel!r} is not a model disturbance input "
                             f"{list(disturbance_names)}")
        g.append((disturbance_names.index(gs.channel), gs.start, gs.duration, gs.amplitude))
    return Disturbances(
        input_std=np.asarray(in_noise, dtype=float).reshape(m),
        output_std=np.asarray(out_noise, dtype=float).reshape(p),
        sine_input=np.asarray(s_in, dtype=float).reshape(m),
        sine_output=np.asarray(s_out, dtype=float).reshape(p),
        omega=float(sine.frequency_rad_s),
        gusts=tuple(g),
        n_d=len(disturbance_names),
    )
