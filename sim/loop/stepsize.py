"""Step-size argument: the fastest closed-loop eigenvalue and the RK4 stability limit.

The default ``dt`` (``scenario.DEFAULT_DT``) must keep RK4 stable on the stiffest mode of
the closed loop. We measure it on the snapshot linearization at ``t = 0`` (true plant at
the reference trim with the scenario's true actuators and uncertainty, controller with its
initial parameters; see :mod:`.snapshot`) and report ``|lambda|_max`` and the RK4 limit
``dt_max`` (``|R(lambda dt)| <= 1`` for every eigenvalue).

Examples
--------
>>> from vfa.model.integrate import rk4_stability_limit
>>> round(rk4_stability_limit(np.array([-100.0])), 4)
0.0279
"""

from __future__ import annotations

from typing import Any

import numpy as np
from vfa.model.integrate import rk4_stability_limit
from vfa.sim.analysis.snapshot import snapshot_loop
from vfa.sim.loop.plant import build_plant
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["StepSizeError", "check_step_size", "closed_loop_step_limit", "auto_dt",
           "step_size_message"]


class StepSizeError(RuntimeError):
    """``dt`` exceeds the RK4 stability limit of the closed loop at ``t = 0``.

    A :class:`RuntimeError`, so the ``vfa`` dispatcher prints ``vfa CMD: error: MSG`` and
    exits 2. ``retryable = False``: rerunning does not change the verdict (the campaign
    layer does not retry a run refused for it).
    """

    retryable = False


def auto_dt(limit: dict[str, float], log_dt: float, safety: float = 0.8) -> float:
    """Largest ``log_dt / k`` (integer ``k``) not above ``safety * rk4_dt_max``.

    Examples
    --------
    >>> auto_dt({"rk4_dt_max": 0.0003}, 0.05)
    0.00023923444976076556
    """
    k = int(np.ceil(log_dt / (safety * limit["rk4_dt_max"])))
    return log_dt / max(k, 1)


def step_size_message(limit: dict[str, float], hint: str | None = None) -> str:
    """The refusal message of ``vfa sim`` for a ``limit`` of :func:`closed_loop_step_limit`.

    Parameters
    ----------
    limit : dict
        ``{"dt", "rk4_dt_max", "max_abs_eig", ...}``.
    hint : str, optional
        What to do instead (default: the ``vfa sim`` options); ``{dt_ok}`` is replaced by a
        step that works (0.8 x the limit).

    Examples
    --------
    >>> step_size_message({"dt": 0.1, "rk4_dt_max": 0.0104, "max_abs_eig": 268.1})[:62]
    'dt = 0.1 s exceeds the RK4 stability limit 0.0104 s of the sti'
    """
    if hint is None:
        hint = "pass --dt {dt_ok} (or --no-dt-check)"
    hint = hint.replace("{dt_ok}", f"{0.8 * limit['rk4_dt_max']:.2g}")
    return (f"dt = {limit['dt']:g} s exceeds the RK4 stability limit {limit['rk4_dt_max']:.3g} s "
            f"of the stiffest closed-loop mode (|lambda| = {limit['max_abs_eig']:.4g} 1/s at "
            f"t = 0); {hint}")


def check_step_size(sc: Scenario, controller: Any, plant: Any = None, *,
                    hint: str | None = None) -> dict[str, float]:
    """The check ``vfa sim`` applies before a run: :func:`closed_loop_step_limit`, refused
    when ``dt`` exceeds the RK4 limit.

    Parameters
    ----------
    sc : Scenario
    controller : run-time controller
    plant : optional
        The scenario's true plant (built when omitted).
    hint : str, optional
        Remedy appended to the message (see :func:`step_size_message`).

    Returns
    -------
    dict
        The limit (as :func:`closed_loop_step_limit`) when ``dt`` is within it.

    Raises
    ------
    StepSizeError
        When ``dt / rk4_dt_max > 1``.
    """
    limit = closed_loop_step_limit(sc, controller, plant)
    if limit["dt_over_limit"] > 1.0:
        raise StepSizeError(step_size_message(limit, hint))
    return limit


def closed_loop_step_limit(sc: Scenario, controller: Any, plant: Any = None) -> dict[str, float]:
    """``{"max_abs_eig", "max_real_eig", "rk4_dt_max", "dt", "dt_over_limit"}`` for the
    scenario's closed loop at ``t = 0``."""
    plant = plant if plant is not None else build_plant(sc)
    snap = snapshot_loop(plant, controller, np.asarray(controller.initial_state()), "t=0",
                         margins=False)
    ev = snap.closed_loop_eigs
    stable = ev[ev.real < 0]
    lim = rk4_stability_limit(stable)
    return {"max_abs_eig": float(np.abs(ev).max()), "max_real_eig": float(ev.real.max()),
            "rk4_dt_max": float(lim), "dt": sc.dt, "dt_over_limit": float(sc.dt / lim)}
