"""Noise response: RMS of the surface rates with the scenario's sensor noise scaled.

The sensor noise is the scenario's ``[noise] output_std`` (white, one sample per step on
every measurement, :mod:`vfa.sim.scenarios.disturbances`), multiplied by each factor; the input
noise, sinusoids and gusts stay as they are. A scenario without sensor noise gets the stated
reference level :data:`REFERENCE_SENSOR_STD` (in the scenario's noise unit, ``deg`` by default: deg
on angle channels, plant units elsewhere) as its x 1, so that the factors have something to scale;
the record says which base was used. The response is the RMS over the logged run of each actuator's
rate ``delta_rate`` (deg/s for angle inputs: rad/s x 180/pi).

Examples
--------
>>> from vfa.sim.scenarios.scenario import load_scenario
>>> sc = load_scenario("fig4-5c")
>>> scaled_sensor_noise(sc, 3.0).noise.output_std == 3.0 * sc.noise.output_std
True
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["REFERENCE_SENSOR_STD", "sensor_noise_base", "scaled_sensor_noise",
           "surface_rate_rms"]

#: Sensor noise std per sample (scenario unit) used as x 1 where a scenario has none.
REFERENCE_SENSOR_STD = 0.05


def sensor_noise_base(sc: Scenario) -> tuple[float, str]:
    """``(std, source)``: the scenario's sensor noise, or the reference when it has none."""
    if sc.noise.output_std > 0:
        return float(sc.noise.output_std), "scenario"
    return REFERENCE_SENSOR_STD, "reference"


def scaled_sensor_noise(sc: Scenario, factor: float) -> Scenario:
    """``sc`` with its sensor noise (:func:`sensor_noise_base`) times ``factor`` (>= 0)."""
    if not (np.isfinite(factor) and factor >= 0):
        raise ValueError(f"noise scale must be a finite number >= 0, got {factor!r}")
    base, _ = sensor_noise_base(sc)
    return sc.replace(noise=dataclasses.replace(sc.noise, output_std=base * float(factor)))


def surface_rate_rms(res: Any) -> list[float]:
    """RMS of each actuator rate over the logged run, deg/s (rad/s x 180/pi)."""
    rate = np.degrees(np.asarray(res.delta_rate, dtype=float))
    return [float(v) for v in np.sqrt(np.mean(rate ** 2, axis=0))]
