"""Step-size argument: the fastest closed-loop eigenvalue and the RK4 stability limit.

The default ``dt`` (``scenario.DEFAULT_DT``) must keep RK4 stable on the stiffest mode of
the closed loop. We measure it on the snapshot linearization at ``t = 0`` (true plant at
the reference trim with the scenario's true actuators and uncertainty, controller with its
initial parameters; see :mod:`.snapshot`) and report ``|lambda|_max`` and the RK4 limit
``dt_max`` (``|R(lambda dt)| <= 1`` for every eigenvalue).

Examples
--------
>>> from vfa.sim.integrate import rk4_stability_limit
>>> round(rk4_stability_limit(np.array([-100.0])), 4)
0.0279
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .integrate import rk4_stability_limit
from .plant import build_plant
from .scenario import Scenario
from .snapshot import snapshot_loop

__all__ = ["closed_loop_step_limit", "auto_dt"]


def auto_dt(limit: dict[str, float], log_dt: float, safety: float = 0.8) -> float:
    """Largest ``log_dt / k`` (integer ``k``) not above ``safety * rk4_dt_max``.

    Examples
    --------
    >>> auto_dt({"rk4_dt_max": 0.0003}, 0.05)
    0.00023923444976076556
    """
    k = int(np.ceil(log_dt / (safety * limit["rk4_dt_max"])))
    return log_dt / max(k, 1)


def closed_loop_step_limit(sc: Scenario, controller: Any, plant: Any = None) -> dict[str, float]:
    """``{"max_abs_eig", "max_real_eig", "rk4_dt_max", "dt", "dt_over_limit"}`` for the
    scenario's closed loop at ``t = 0``."""
    plant = plant if plant is not None else build_plant(sc)
    snap = snapshot_loop(plant, controller, np.asarray(controller.initial_state()), "t=0")
    ev = snap.closed_loop_eigs
    stable = ev[ev.real < 0]
    lim = rk4_stability_limit(stable)
    return {"max_abs_eig": float(np.abs(ev).max()), "max_real_eig": float(ev.real.max()),
            "rk4_dt_max": float(lim), "dt": sc.dt, "dt_over_limit": float(sc.dt / lim)}
