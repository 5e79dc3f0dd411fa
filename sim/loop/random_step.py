"""The RK4 step of a run on a random plant (``[plant] kind = "random"``): every run has its
own plant and designs, so its own stiffest closed-loop mode (:mod:`vfa.sim.scenarios.random_plant`).

Examples
--------
>>> from vfa.sim.scenarios.scenario import load_scenario
>>> random_plant_step(load_scenario("random-class"), {"rk4_dt_max": 0.004}).dt
0.0032
"""

from __future__ import annotations

from vfa.controller.design.usable import FLOOR
from vfa.sim.loop.stepsize import StepSizeError, step_size_message
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["random_plant_step", "DT_FLOOR", "STEP_FRACTION"]

#: Smallest RK4 step of a run on a random plant (s): the floor of a usable design (1 ms).
DT_FLOOR = FLOOR.dt_min
#: A run's step is at most this fraction of its closed loop's RK4 stability limit.
STEP_FRACTION = 0.8


def random_plant_step(sc: Scenario, limit: dict) -> Scenario:
    """``sc`` with the run's step ``min(dt, STEP_FRACTION x rk4_dt_max)`` (``limit``:
    :func:`vfa.sim.loop.stepsize.closed_loop_step_limit`; ``log_dt`` kept a multiple of it);
    :class:`StepSizeError` when that is below :data:`DT_FLOOR` (module docstring).

    Examples
    --------
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> random_plant_step(load_scenario("random-class"), {"rk4_dt_max": 0.01}).dt
    0.005
    """
    dt = min(float(sc.dt), STEP_FRACTION * float(limit["rk4_dt_max"]))
    if dt < DT_FLOOR:
        raise StepSizeError(step_size_message(
            dict(limit), f"the design needs dt <= {dt:.2g} s, below the floor {DT_FLOOR:g} s of "
            "a usable design (vfa.sim.loop.random_step.DT_FLOOR): not flown"))
    if dt == sc.dt:
        return sc
    return sc.replace(dt=dt, log_dt=max(1, round(sc.log_dt / dt)) * dt)
