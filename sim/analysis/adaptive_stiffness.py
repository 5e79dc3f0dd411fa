"""How stiff an adaptive law's loop is as a function of its gain: the instrument behind the
Gamma row of sim/README.md "Rules for the adaptive laws' parameters" (issue 25).

:func:`stiffness_gamma` runs the law with adaptation all but off (``gamma =``
:data:`PROBE_GAMMA`) on a scenario (pass the nominal one, :func:`vfa.sim.analysis.snapshot.
nominal_scenario`, to stay off the evaluation boxes) through its first
:data:`PROBE_SEGMENTS` command segments; at :data:`PROBE_POINTS` states along that run it
forms the closed loop's Jacobian ``J(gamma) = J(1) + (gamma - 1) (J(2) - J(1))`` (exact when
the parameter rates are linear in gamma, as for rd1 and rd2: :func:`jacobians` is checked
against a law built at another gamma in the tests) and reports the fastest mode per gamma of
:data:`GAMMA_LADDER`, with the gamma a bound of :data:`STIFFNESS_FRACTION` x RK4's limit
``2.785 / dt`` would pick (:func:`ladder_pick`).

Examples
--------
>>> ladder_pick([1.0, 10.0, 100.0], [50.0, 400.0, 4000.0], 557.0)
10.0
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import casadi as ca
import numpy as np
from vfa.model.sxlock import SX_LOCK
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.run_inputs import run_inputs
from vfa.sim.loop.simulate import run_python_loop
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["GAMMA_LADDER", "PROBE_POINTS", "PROBE_SEGMENTS", "PROBE_GAMMA", "RK4_REAL_LIMIT",
           "STIFFNESS_FRACTION", "ladder_pick", "stiffness_gamma", "jacobians"]

#: Fastest adaptive-loop mode allowed, as a fraction of the RK4 limit 2.785 / dt.
STIFFNESS_FRACTION = 0.5
#: RK4's stability limit on the negative real axis (|lambda| dt).
RK4_REAL_LIMIT = 2.785
#: Candidate gammas: 1e-2 .. 1e3, four per decade.
GAMMA_LADDER = tuple(float(10.0 ** (k / 4)) for k in range(-8, 13))
#: Command segments of the nominal scenario the probe run covers, and states sampled.
PROBE_SEGMENTS = 2
PROBE_POINTS = 12
#: The probe run's gamma (adaptation all but off; the same state layout as any gamma > 0).
PROBE_GAMMA = 1e-3


def ladder_pick(ladder: Sequence[float], stiffness: Sequence[float], bound: float) -> float:
    """The largest ``ladder`` value whose ``stiffness`` (fastest mode, 1/s) is within
    ``bound``; the smallest ladder value when none is."""
    ok = [g for g, s in zip(ladder, stiffness, strict=True) if s <= bound]
    return max(ok) if ok else min(ladder)


def _probe_end(sc: Scenario) -> float:
    times = sorted({t for _, ch in sc.commands.channels for t, _ in ch.steps})
    if not times:
        return min(sc.t_final, 60.0)
    seg = times[1] - times[0] if len(times) > 1 else sc.t_final - times[0]
    return min(sc.t_final, times[0] + PROBE_SEGMENTS * seg)


def jacobians(sc: Scenario, make_law: Callable[[float], Any], gammas: Sequence[float]
              ) -> tuple[list[dict[float, np.ndarray]], float]:
    """The closed loop's Jacobians at the :data:`PROBE_POINTS` probe states (module
    docstring) for the laws ``make_law(g)``, ``g`` in ``gammas``: ``([{g: J}, ...], t_end
    of the probe run)``."""
    probe = sc.replace(t_final=_probe_end(sc))
    plant = build_plant(probe)
    law_p = make_law(PROBE_GAMMA)
    cl_p = closed_loop(plant.model, law_p)
    ri = run_inputs(probe, plant, law_p)
    out = run_python_loop(cl_p, ri)
    pick = np.linspace(0, len(out.log) - 1, PROBE_POINTS).round().astype(int)
    n_x = cl_p.rhs.size1_in(0)
    funs = {}
    for g in gammas:
        cl = closed_loop(plant.model, make_law(float(g)))
        with SX_LOCK:
            X, r, n, p = (ca.SX.sym(s, cl.rhs.size1_in(i)) for i, s in enumerate("Xrnp"))
            funs[g] = ca.Function("J", [X, r, n, p], [ca.jacobian(cl.rhs(X, r, n, p), X)])
    out_j = []
    for k in pick:
        s_k = min(int(k) * ri.every, ri.n_steps)
        args = (out.log[k, :n_x], ri.r[2 * s_k], ri.noise[s_k], ri.p)
        out_j.append({g: np.asarray(f(*args)) for g, f in funs.items()})
    return out_j, float(probe.t_final)


def stiffness_gamma(sc: Scenario, make_law: Callable[[float], Any]) -> dict[str, Any]:
    """Fastest closed-loop mode per gamma of :data:`GAMMA_LADDER` on ``sc`` (module
    docstring; ``make_law(gamma)`` builds the law) and the gamma the stiffness bound would
    pick: ``{"gamma", "stiffness_1_s", "bound_1_s", "probe_t", "dt"}``."""
    js, t_end = jacobians(sc, make_law, (1.0, 2.0))
    stiff = [max(float(np.abs(np.linalg.eigvals(j[1.0] + (g - 1.0) * (j[2.0] - j[1.0]))).max())
                 for j in js) for g in GAMMA_LADDER]
    bound = STIFFNESS_FRACTION * RK4_REAL_LIMIT / float(sc.dt)
    return {"gamma": ladder_pick(GAMMA_LADDER, stiff, bound), "bound_1_s": bound,
            "stiffness_1_s": dict(zip([f"{g:.4g}" for g in GAMMA_LADDER], stiff,
                                      strict=True)),
            "probe_t": t_end, "dt": float(sc.dt)}
