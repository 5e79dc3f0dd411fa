"""A pure input delay between the controller's command and the plant: exact, in whole steps.

The plant (its actuators, its measurement feedthrough, its surfaces) sees the command the
controller issued ``D`` RK4 steps earlier, ``D = delay / dt``; the controller sees the
measurements of that plant. The delay line is a shift register of the *stage* values of the
command: at every step the law's outputs at the four RK4 stages, ``u_1 .. u_4``, enter slot
0 and every slot moves one down. Stage ``j`` of step ``k`` drives the plant with ``u_j`` of
step ``k - D``, so the plant replays exactly (bit for bit) the stage inputs it would have got
``D`` steps earlier: the delayed run of a loop whose command does not depend on the plant is
the undelayed run shifted by ``D`` steps (``tests/sim/test_sim_input_delay.py``). Before
``t = D dt`` the plant holds the reference-trim command (``u = 0``), as it did before the run.

Only whole numbers of steps are accepted: a delay that is not a multiple of ``dt`` (to
1e-9 relative) is refused, naming the nearest multiples; nothing is interpolated.

The register has a *capacity* ``N >= D`` (a structure: one compiled library per capacity)
and a one-hot selector ``s`` (``N`` entries, held state) reading slot ``D - 1``:
``u_plant = sum_i s_i slot_i``, exact since every other product is a zero. One library thus
runs every delay up to its capacity (the delay-margin bisection,
:mod:`vfa.sim.analysis.delay_margin`).
Both backends evaluate the same Functions (:mod:`vfa.sim.loop.closed_loop`). The register and the
selector are the last blocks of the closed-loop state ``X``; the logged ``X`` excludes them.

Examples
--------
>>> delay_steps(0.05, 0.005)
10
>>> delay_steps(0.0123, 0.005)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
ValueError: input delay 0.0123 s is not a whole number of steps dt = 0.005 s (nearest: ...)
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
from vfa.controller.runtime import Law
from vfa.model.integrate import LinearGroup, etdrk4
from vfa.model.layout import Layout
from vfa.sim.loop import step_cache
from vfa.sim.loop.closed_loop import ClosedLoop, _check_names
from vfa.sim.loop.plant import PlantModel

__all__ = ["delay_steps", "delayed_closed_loop", "delay_state", "BUFFER", "SELECT"]

#: Names of the delay line's blocks in the closed-loop state.
BUFFER, SELECT = "ud_buffer", "ud_select"

_CACHE: dict = {}
_CACHE_SIZE = 8


def delay_steps(delay: float, dt: float) -> int:
    """``delay / dt`` as a whole number of steps (module docstring: refused otherwise).

    Examples
    --------
    >>> delay_steps(0.0, 0.01)
    0
    """
    if not (math.isfinite(delay) and delay >= 0.0):
        raise ValueError(f"input delay must be a finite number of seconds >= 0, got {delay!r}")
    k = round(delay / dt)
    if abs(k * dt - delay) > 1e-9 * max(delay, dt):
        lo = math.floor(delay / dt)
        raise ValueError(f"input delay {delay:g} s is not a whole number of steps dt = {dt:g} s"
                         f" (nearest: {lo * dt:g} s, {(lo + 1) * dt:g} s)")
    return int(k)


def delay_state(cl: ClosedLoop, steps: int) -> np.ndarray:
    """The initial delay-line part of ``X`` for a delay of ``steps`` (1 .. capacity): the
    register at the trim command (zeros) and the one-hot selector of slot ``steps - 1``."""
    cap = cl.delay_capacity
    if not 1 <= steps <= cap:
        raise ValueError(f"delay of {steps} steps outside 1 .. {cap}, the capacity of this loop")
    sel = np.zeros(cap)
    sel[steps - 1] = 1.0
    return np.concatenate([np.zeros(4 * cl.plant.m * cap), sel])


def _signals(pm: PlantModel, law: Law, Xd: dict, exo: dict, noise: dict, par: dict, ud):
    """Measurements, command and derivatives at one stage, the plant driven by ``ud``."""
    sig = pm.measurements(Xd, ud, exo, noise, par)
    xc_dot, u = law.rhs(Xd["xc"], sig["y"], exo["z_cmd"], sig["sched"])
    xp_dot, rate = pm.rhs(Xd, ud, exo, noise, par)
    sig["delta"] = pm.deflection(Xd, ud, exo, noise, par)
    return sig, u, ca.vertcat(xp_dot, xc_dot), rate


def delayed_closed_loop(pm: PlantModel, law: Law, capacity: int,
                        cache_dir=None) -> ClosedLoop:
    """The closed loop of ``pm`` and ``law`` with a delay line of ``capacity`` steps
    (module docstring); built once per process per (plant structure, law, capacity)."""
    if capacity < 1:
        raise ValueError(f"delay capacity must be >= 1 step, got {capacity}")
    _check_names(pm, law)
    key = (pm, law.digest, int(capacity))
    cl = _CACHE.get(key)
    if cl is None:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        cl = _CACHE[key] = _assemble(pm, law, int(capacity), cache_dir)
    elif cl.law is not law:
        base = cl
        cl = ClosedLoop(plant=pm, law=law, rhs=cl.rhs, step=cl.step, log=cl.log, env=cl.env,
                        state_layout=cl.state_layout, log_layout=cl.log_layout,
                        delay_capacity=cl.delay_capacity)
        cl.__dict__["digests"] = base.digests
    return cl


def _assemble(pm: PlantModel, law: Law, cap: int, cache_dir) -> ClosedLoop:
    m = pm.m
    phys = Layout.of([*pm.state_layout.blocks, ("xc", law.n_xc)])
    X_lay = Layout.of([*phys.blocks, (BUFFER, 4 * m * cap), (SELECT, cap)])
    X = ca.SX.sym("X", X_lay.size)
    r = ca.SX.sym("r", pm.exo_layout.size)
    n = ca.SX.sym("n", pm.noise_layout.size)
    p = ca.SX.sym("p", pm.param_layout.size)
    ud = ca.SX.sym("ud", m)
    Xp = X[: phys.size]
    Xd = phys.split(Xp)
    exo, noise, par = pm.exo_layout.split(r), pm.noise_layout.split(n), pm.param_layout.split(p)
    sig, u, Xdot, rate = _signals(pm, law, Xd, exo, noise, par, ud)
    # the plant-side rhs with the delayed command as an input, and the law's command out
    rhs_d = ca.Function("cl_rhs_delayed", [Xp, r, n, p, ud], [Xdot, u],
                        ["X", "r", "n", "p", "ud"], ["Xdot", "u"])
    buf = ca.reshape(X[X_lay.slice(BUFFER)], 4 * m, cap)  # column i: slot i, stages x inputs
    sel = X[X_lay.slice(SELECT)]
    read = [ca.mtimes(buf[j * m:(j + 1) * m, :], sel) for j in range(4)]  # one-hot: exact
    zeros = ca.SX.zeros(X_lay.size - phys.size)
    Xdot0, _ = rhs_d(Xp, r, n, p, read[0])
    rhs = ca.Function("cl_rhs", [X, r, n, p], [ca.vertcat(Xdot0, zeros)],
                      ["X", "r", "n", "p"], ["Xdot"])
    sig0, u0 = (ca.substitute([sig["y"], sig["z_true"], sig["delta"], rate, sig["surf"],
                               sig["sched"]], [ud], [read[0]]),
                ca.substitute(u, ud, read[0]))
    env_expr = pm.envelope_values(Xd, par)
    log_lay = Layout.of([("X", phys.size), ("y", len(pm.y_names)), ("z", len(pm.z_names)),
                         ("u", m), ("delta", m), ("delta_rate", m), ("surf", m), ("sched", 1),
                         ("env", len(pm.envelope.names))])
    log = ca.Function("cl_log", [X, r, n, p], [ca.vertcat(Xp, sig0[0], sig0[1], u0, sig0[2],
                                                          sig0[3], sig0[4], sig0[5], env_expr)],
                      ["X", "r", "n", "p"], ["sig"])
    env = ca.Function("cl_env", [X, p], [env_expr], ["X", "p"], ["env"])
    step = _cached_step(rhs_d, law, phys, X_lay, m, cap, cache_dir)
    return ClosedLoop(plant=pm, law=law, rhs=rhs, step=step, log=log, env=env,
                      state_layout=X_lay, log_layout=log_lay, delay_capacity=cap)


def _cached_step(rhs_d, law, phys, X_lay, m, cap, cache_dir) -> ca.Function:
    if cache_dir is None:
        return _step(rhs_d, law, phys, X_lay, m, cap)
    key = step_cache.step_key(rhs_d, law.sample, [g.to_json() for g in law.exponential],
                              {"X": X_lay.to_json(), "xc": law.layout.to_json(),
                               "delay_capacity": cap})
    step = step_cache.load(cache_dir, key)
    if step is None:
        step = _step(rhs_d, law, phys, X_lay, m, cap)
        step_cache.store(cache_dir, key, step)
    return step


def _step(rhs_d: ca.Function, law: Law, phys: Layout, X_lay: Layout, m: int,
          cap: int) -> ca.Function:
    """One step: the law's held components sampled, RK4 / ETDRK4 on the plant and controller
    with stage ``j`` driven by slot ``D - 1``'s stage ``j``, then the register shifted with
    this step's four stage commands in slot 0."""
    nr, nn, npar = (rhs_d.size1_in(i) for i in (1, 2, 3))
    X = ca.SX.sym("X", X_lay.size)
    r0, rh, r1 = (ca.SX.sym(f"r{j}", nr) for j in ("0", "h", "1"))
    n, p, h = ca.SX.sym("n", nn), ca.SX.sym("p", npar), ca.SX.sym("h")
    xc = phys.slice("xc")
    Xp = X[: phys.size]
    Xs = Xp if law.sample is None else ca.vertcat(Xp[: xc.start], law.sample(Xp[xc]))
    buf_flat = X[X_lay.slice(BUFFER)]
    buf = ca.reshape(buf_flat, 4 * m, cap)
    sel = X[X_lay.slice(SELECT)]
    groups = [LinearGroup(np.vstack([xc.start + law.layout.indices([c]) for c in g.components]),
                          g.A, Xs[xc.start + int(law.layout.indices([g.rate])[0])])
              for g in law.exponential]
    stage_u: list = []

    def f(x, rr):
        j = len(stage_u)  # rk4 / etdrk4 evaluate the stages once each, in order 1, 2, 3, 4
        xdot, u = rhs_d(x, rr, n, p, ca.mtimes(buf[j * m:(j + 1) * m, :], sel))
        stage_u.append(u)
        return xdot

    xn, k1 = etdrk4(f, Xs, h, groups, (r0, rh, r1), with_k1=True)
    if len(stage_u) != 4:
        raise RuntimeError(f"the integrator evaluated {len(stage_u)} stages, the delay line "
                           "needs exactly 4")
    new_buf = ca.vertcat(*stage_u, buf_flat[: 4 * m * (cap - 1)])
    tail = ca.SX.zeros(X_lay.size - phys.size)
    return ca.Function("cl_step", [X, r0, rh, r1, n, p, h],
                       [ca.cse(ca.vertcat(xn, new_buf, sel)), ca.cse(ca.vertcat(k1, tail))],
                       ["X", "r0", "rh", "r1", "n", "p", "h"], ["X_next", "k1"])
