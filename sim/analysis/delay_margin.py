"""Time-delay margin in simulation: the largest pure input delay at which a run still succeeds.

:func:`bisect_delay` is the search on whole steps: it checks the undelayed run (delay 0)
and the bracket's upper end ``hi``, then halves ``[last success, first failure]`` until it
is at most ``resolution`` steps wide. The answer is that bracket: the margin lies in
``[last_success, first_failure)`` *if* success is monotone in the delay between them (a
bisection finds one transition; it cannot see a second one). Special outcomes: the run
fails without delay (``last_success`` None), or succeeds at ``hi`` (``first_failure``
None: the margin is at least ``hi``).

:func:`delay_margin` runs it on a scenario and a controller with the product's success rule
(:func:`vfa.sim.analysis.metrics.compute_metrics`), the delay element of
:mod:`vfa.sim.loop.input_delay`
(one delay-line capacity, so one compiled library for every probe).

Examples
--------
>>> b = bisect_delay(lambda k: k * 0.01 < 1.5708, hi=300, resolution=2, dt=0.01)
>>> b.last_success, b.first_failure
(1.57, 1.59)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.loop.plant import SimPlant, build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["DelayBracket", "bisect_delay", "delay_margin", "with_input_delay"]


@dataclass(frozen=True)
class DelayBracket:
    """Result of :func:`bisect_delay` (seconds; ``None`` as in the module docstring).

    Attributes
    ----------
    last_success, first_failure : float or None
    dt : float
        The step: every probed delay is a whole number of steps.
    hi, resolution : float
        The searched bracket ``[0, hi]`` and the width the bisection stops at.
    probes : tuple of (float, bool)
        Every delay run, in order, and whether it succeeded.
    """

    last_success: float | None
    first_failure: float | None
    dt: float
    hi: float
    resolution: float
    probes: tuple[tuple[float, bool], ...] = field(default=())

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {**dataclasses.asdict(self), "probes": [list(p) for p in self.probes]}


def bisect_delay(succeeds: Callable[[int], bool], hi: int, resolution: int,
                 dt: float) -> DelayBracket:
    """Bisection for the delay margin on whole steps (module docstring).

    Parameters
    ----------
    succeeds : callable
        ``succeeds(k)``: does the run with a delay of ``k`` steps succeed?
    hi : int
        Upper end of the searched bracket (steps, >= 1).
    resolution : int
        Stop when ``first_failure - last_success <= resolution`` steps (>= 1).
    dt : float
        Seconds per step (for the result).
    """
    if hi < 1 or resolution < 1:
        raise ValueError(f"bisect_delay needs hi >= 1 and resolution >= 1 steps, got hi = {hi},"
                         f" resolution = {resolution}")
    probes: list[tuple[float, bool]] = []

    def run(k: int) -> bool:
        ok = bool(succeeds(k))
        probes.append((k * dt, ok))
        return ok

    def out(lo: int | None, up: int | None) -> DelayBracket:
        return DelayBracket(None if lo is None else lo * dt, None if up is None else up * dt,
                            dt, hi * dt, resolution * dt, tuple(probes))

    if not run(0):
        return out(None, 0)
    if run(hi):
        return out(hi, None)
    lo, up = 0, hi
    while up - lo > resolution:
        mid = (lo + up) // 2
        lo, up = (mid, up) if run(mid) else (lo, mid)
    return out(lo, up)


def with_input_delay(sc: Scenario, delay: float) -> Scenario:
    """``sc`` with ``[plant] input_delay = delay`` (seconds)."""
    return sc.replace(plant=dataclasses.replace(sc.plant, input_delay=float(delay)))


def delay_margin(sc: Scenario, law: Any, *, hi: float, resolution: float,
                 backend: str = "compiled", plant: SimPlant | None = None,
                 build_dir=None) -> DelayBracket:
    """Delay margin of ``law`` on ``sc`` (module docstring): the product's success rule,
    probes of whole steps ``sc.dt``, bracket ``[0, hi]``, stop at ``resolution`` seconds.

    Raises
    ------
    ValueError
        The scenario's success is not judged (no command steps), or ``hi`` / ``resolution``
        is below one step.
    """
    p = plant if plant is not None else build_plant(sc)
    n_hi, n_res = round(hi / sc.dt), max(1, round(resolution / sc.dt))

    def succeeds(k: int) -> bool:
        res = simulate(with_input_delay(sc, k * sc.dt), law, backend=backend, plant=p,
                       build_dir=build_dir, check_dt=False, delay_capacity=n_hi)
        ok = compute_metrics(res)["success"]
        if ok is None:
            raise ValueError(f"{sc.name}: success is not judged (no command steps), so there "
                             "is no delay margin by the success rule")
        return bool(ok)

    return bisect_delay(succeeds, n_hi, n_res, sc.dt)
