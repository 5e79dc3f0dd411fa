"""What a Dask worker of the flex ``Lambda*`` campaign executes: one run of a compiled
closed-loop library, loaded by path (kept light: only :mod:`vfa.codegen.wrapper` is
imported, no CasADi graph, model or compiler on the worker).

Examples
--------
>>> from vfa.sim.flex.worker import run_library
>>> run_library.__name__
'run_library'
"""

from __future__ import annotations

import time

import numpy as np
from vfa.codegen.wrapper import CompiledClosedLoop

__all__ = ["run_library"]


def run_library(shared: str, prefix: str, x0: np.ndarray, p: np.ndarray, r: np.ndarray,
                noise: np.ndarray, h: float, n_steps: int, every: int) -> dict:
    """One run of a compiled closed-loop library.

    Parameters
    ----------
    shared, prefix : str
        Path of the shared object and its closed-loop symbol prefix.
    x0, p, r, noise : ndarray
        Initial state, run parameters, stage signals, noise table
        (:class:`vfa.sim.loop.run_inputs.RunInputs`).
    h : float
        Step (s).
    n_steps, every : int
        Steps and log decimation.

    Returns
    -------
    dict
        The fields of :class:`vfa.sim.loop.run_inputs.RunOutput` (``log``, ``k_end``, ``why``,
        ``x_final``, ``cpu_time``, ``wall_time``, ``extra``).
    """
    loop = CompiledClosedLoop(shared, prefix)
    c0, t0 = time.process_time(), time.perf_counter()
    out = loop.run(x0, p, r, noise, h, n_steps, every)
    return {"log": out["log"][: out["n_logged"]].copy(), "k_end": int(out["k_end"]),
            "why": int(out["why"]), "x_final": out["x_final"].copy(),
            "cpu_time": time.process_time() - c0, "wall_time": time.perf_counter() - t0,
            "extra": {"library": shared}}
