"""``make bench`` rows of the JSBSim closed loop (issue 28): JSBSim alone as the reference,
then the closed loop (JSBSim + the controller on both backends) on ``jsbsim-f16-pitch``, as
simulated seconds per CPU second of this process (one core; the wall figures of a shared
machine vary with its load) and the ratio to JSBSim alone measured in the same run.

Examples
--------
>>> rows = run(t_final=5.0)  # doctest: +SKIP
>>> rows[0][0]  # doctest: +SKIP
'jsbsim f16 alone, 120 Hz (x real time, CPU)'
"""

from __future__ import annotations

import tempfile
import time

from .fdm import open_fdm, trim_fdm
from .loop import run_jsbsim
from .scenario import load_jsbsim_scenario

__all__ = ["run"]


def run(t_final: float = 60.0) -> list[tuple[str, float, str]]:
    """The rows ``(name, value, unit)`` (module docstring)."""
    sc = load_jsbsim_scenario("jsbsim-f16-pitch").replace(t_final=t_final)
    fdm = open_fdm(sc.aircraft, sc.rate_hz)
    trim_fdm(fdm, sc.altitude_ft, sc.speed_kt)
    n = int(round(t_final * sc.rate_hz))
    c0 = time.process_time()
    for _ in range(n):
        fdm.exec.run()
    alone = t_final / (time.process_time() - c0)
    rows = [(f"jsbsim {sc.aircraft} alone, {sc.rate_hz:g} Hz (x real time, CPU)", alone, "x")]
    with tempfile.TemporaryDirectory() as build:
        for backend in ("compiled", "python"):
            r = run_jsbsim(sc, "rd1", backend=backend, build_dir=build)
            x = r.t_end / r.cpu_time
            rows.append((f"jsbsim-f16-pitch rd1 closed loop, {backend} (x real time, CPU)", x,
                         "x"))
            rows.append((f"  ratio to JSBSim alone ({backend})", x / alone, "-"))
    return rows
