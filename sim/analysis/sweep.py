"""Sinusoidal-disturbance sweep (Figs. 6-6, 6-7): MMSTD of eta and delta_a vs frequency.

"We introduce sinusoidal disturbance/noise of magnitude 0.2 with frequency ranging from 0.1
to 4 rad/sec in all input channels and all output channels for the simulation of bumpy
actuators as in Figure 6-1b ... The mean of the moving window standard deviation, with a
window size of 10, of eta and delta_a" (Section 6.4). Our reading: the window is 10 s of
the logged signal; ``eta`` in deg (absolute), ``delta_a`` is the thesis' aileron command
channel ``u_a`` (the second design input) as its actuator deflection in deg. Each point
is one full run of the scenario (``fig6-6``) with the sine at that frequency, with and
without sigma-modification (6.92).

Examples
--------
>>> import numpy as np
>>> t = np.arange(0, 400, 0.01); x = np.sin(t)  # whole periods per window: 1/sqrt(2)
>>> round(mmstd(t, x, 20 * np.pi), 2)
0.71
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["mmstd", "SweepPoint", "sweep_grid", "run_sweep"]


def mmstd(t: np.ndarray, x: np.ndarray, window: float) -> float:
    """Mean over all full windows of the moving-window standard deviation of ``x(t)``.

    Parameters
    ----------
    t : ndarray
        Uniform sample times.
    x : ndarray
        Signal.
    window : float
        Window length (s).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.size < 2:
        return float("nan")
    k = max(2, int(round(window / (t[1] - t[0]))))
    if x.size < k:
        return float(np.std(x))
    c1 = np.concatenate([[0.0], np.cumsum(x)])
    c2 = np.concatenate([[0.0], np.cumsum(x * x)])
    s1 = c1[k:] - c1[:-k]
    s2 = c2[k:] - c2[:-k]
    var = np.maximum(s2 / k - (s1 / k) ** 2, 0.0)
    return float(np.mean(np.sqrt(var)))


@dataclass(frozen=True)
class SweepPoint:
    """One run of the sweep."""

    frequency_rad_s: float
    sigma: float
    diverged: bool
    mmstd_eta_deg: float
    mmstd_delta_a_deg: float
    settled_error: dict | None


def sweep_grid(sc: Scenario, frequencies=None, sigmas=None, window=None):
    """``(frequencies, sigmas, window)``: the arguments, else the scenario's ``[sweep]``
    table (``frequencies_rad_s``, ``sigma`` (default ``[0]``), ``window_s`` (default 10))."""
    opts = dict(sc.sweep)
    freqs = list(frequencies if frequencies is not None else opts.get("frequencies_rad_s", ()))
    sigs = list(sigmas if sigmas is not None else opts.get("sigma", (0.0,)))
    win = float(window if window is not None else opts.get("window_s", 10.0))
    return freqs, sigs, win


def run_sweep(sc: Scenario, controller_factory: Any, *, frequencies=None, sigmas=None,
              t_final: float | None = None, window: float | None = None,
              plant: Any = None, backend: str = "python",
              build_dir: Any = None) -> list[SweepPoint]:
    """Run the scenario once per (frequency, sigma).

    Parameters
    ----------
    sc : Scenario
        Usually ``fig6-6`` (its ``[sweep]`` table gives the defaults).
    controller_factory : callable
        ``controller_factory(sigma) -> Controller``.
    backend : {"python", "compiled"}
        ``"compiled"`` runs each point through the generated C loop (the same Functions
        as the Python backend): the full 26-run Fig. 6-7 sweep takes 11-18 s.
    build_dir : path, optional
        Cache of the generated libraries (compiled backend).
    """
    freqs, sigs, win = sweep_grid(sc, frequencies, sigmas, window)
    p = plant if plant is not None else build_plant(sc)

    def run_one(run_sc, ctrl):
        return simulate(run_sc, ctrl, backend=backend, plant=p, t_final=t_final,
                        build_dir=build_dir)

    out = []
    for sigma in sigs:
        ctrl = controller_factory(float(sigma))
        for w in freqs:
            run_sc = sc.replace(sine=dataclasses.replace(sc.sine, frequency_rad_s=float(w)))
            res = run_one(run_sc, ctrl)
            met = compute_metrics(res)
            eta = np.degrees(res.z[:, list(p.z_names).index("eta")]) + sc.plant.eta0_deg
            da = np.degrees(res.delta[:, 1])
            out.append(SweepPoint(float(w), float(sigma), res.diverged,
                                  mmstd(res.t, eta, win), mmstd(res.t, da, win),
                                  met["settled_error"]))
    return out
