"""A cheap synthetic runner, used only to test the campaign machinery (not the aircraft).

It simulates, by forward Euler at ``dt = 0.01 s``, a scalar unstable plant
``x' = a x + lambda * delta`` driven through the sampled actuator (first order ``tau`` or
second order ``omega_n, zeta``) by a PI tracking loop whose gain depends on the controller
name, plus measurement noise seeded by ``noise.seed``. Its cost grows with ``t_final`` and
its outcome depends on every sampled parameter, which is all the campaign tests need:
determinism across workers, resume, fault handling, and the shape of the results.
It says nothing about the thesis - use the ``vfa`` runner (:mod:`.adapter`) for that.

Examples
--------
>>> m = run("none", {"actuator.omega_n": 2.0, "actuator.zeta": 0.7, "t_final": 20.0},
...         "rd3", "python", {})
>>> sorted(k for k in m if k in ("diverged", "success", "settled_error"))
['diverged', 'settled_error', 'success']
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["run"]

_GAINS = {"baseline": (1.2, 0.3), "rd1": (1.6, 0.5), "rd2": (2.0, 0.6), "rd3": (2.4, 0.8)}


def run(scenario: str, params: dict, controller: str, backend: str, context: dict) -> dict:
    """Simulate the synthetic loop and return metrics.json-like keys."""
    t0 = time.perf_counter()
    t_final = float(params.get("t_final", 30.0))
    dt = 0.01
    a = 0.2 * float(params.get("theta_scale", 1.0))
    lam = float(params.get("plant.lambda_e", params.get("lambda", 1.0)))
    tau = params.get("actuator.tau")
    wn = float(params.get("actuator.omega_n", 1.0))
    zeta = float(params.get("actuator.zeta", 0.7))
    kp, ki = _GAINS[controller]
    rng = np.random.default_rng(int(params.get("noise.seed", 0)))
    noise = float(params.get("noise.level", 0.01))
    n = int(round(t_final / dt))
    x = 0.0
    xi = 0.0
    d, dd = 0.0, 0.0
    r = 1.0
    err_hist = np.empty(n)
    diverged = False
    for k in range(n):
        y = x + noise * rng.standard_normal()
        e = r - y
        xi += e * dt
        u = kp * e + ki * xi
        if tau is not None:
            d += dt * (u - d) / float(tau)
        else:
            ddd = wn * wn * (u - d) - 2.0 * zeta * wn * dd
            dd += dt * ddd
            d += dt * dd
        x += dt * (a * x + lam * d)
        err_hist[k] = e
        if abs(x) > 1e3:
            diverged = True
            err_hist = err_hist[: k + 1]
            break
    tail = err_hist[-max(1, len(err_hist) // 10):]
    settled = float(np.max(np.abs(tail)))
    return {
        "diverged": diverged,
        "step_size": 1.0,
        "dt": dt,
        "settled_error": settled if not diverged else float("inf"),
        "success": (not diverged) and settled < 0.1,
        "tracking_rms": float(np.sqrt(np.mean(err_hist**2))),
        "integral_abs_error": None if diverged else {"y": float(np.abs(err_hist).sum() * dt)},
        "max_surface_rate": float(abs(dd)),
        "max_abs_parameter": float(abs(xi)),
        "wall_time": time.perf_counter() - t0,
    }


#: :func:`scripted`: the ``actuator.omega_n`` interval on which each controller succeeds,
#: its integral of ``|e|`` there, and the laws whose assumptions it declares failed.
SCRIPT = {"baseline": ((0.8, 1.25), 2.0), "clairvoyant": ((0.6, 3.0), 1.0),
          "rd3": ((0.9, 3.0), 1.2), "rd2": ((0.3, 0.8), 3.0), "rd1": ((0.3, 3.0), 1.0)}
SCRIPT_OUTSIDE = ("rd1",)


def scripted(scenario: str, params: dict, controller: str, backend: str,
             context: dict) -> dict:
    """Outcomes known by construction (testing the payoff counting, :mod:`.payoff`): the
    run succeeds iff ``actuator.omega_n`` lies in the controller's :data:`SCRIPT` interval,
    diverges otherwise; its ``integral_abs_error.y`` is the controller's constant.

    Examples
    --------
    >>> scripted("none", {"actuator.omega_n": 1.0}, "rd2", "python", {})["success"]
    False
    """
    (lo, hi), iae = SCRIPT[controller]
    ok = lo <= float(params["actuator.omega_n"]) <= hi
    why = "scripted: outside" if controller in SCRIPT_OUTSIDE else None
    return {"diverged": not ok, "success": ok, "step_size": 1.0,
            "settled_error": 0.001 if ok else float("inf"),
            "integral_abs_error": {"y": iae} if ok else None, "assumptions": {"failed": why}}
