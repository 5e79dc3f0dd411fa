"""Closed-loop simulation: true plant + run-time controller, fixed-step RK4, decimated log.

Per RK4 stage ``(t, s = [x; xc])``:

1. ``y, env, surf = g(x, d(t))`` (noise-free measurements, envelope, effective surfaces);
2. ``y_meas = y + w_out[k] + sine_out(t)``, ``sched = eta_ref + y_meas[eta]``;
3. ``u = controller.output(t, xc, y_meas, z_cmd(t), sched)``;
4. ``xdot = f(x, u + w_in[k] + sine_in(t), d(t))``, ``xc_dot = controller.derivative(...)``
   (both from one ``controller.evaluate(...)`` call when the controller has it).

The noise samples ``w_in[k], w_out[k]`` are held over step ``k`` (drawn up front from the
seed). After every step the state is checked against the envelope: non-finite values,
``|alpha| > 30 deg``, ``|eta| > 45 deg``, ``|q| > 1 rad/s`` or ``V`` outside 10..60 ft/s
stop the run ("diverged", with the reason and the time).

Examples
--------
>>> from vfa.sim.scenario import load_scenario
>>> from vfa.sim.plant import build_plant
>>> sc = load_scenario("fig4-5a").replace(t_final=1.0)
>>> class Zero:
...     name = "zero"; n_xc = 0; feedthrough = False
...     def initial_state(self): return np.zeros(0)
...     def output(self, t, xc, y, z, s): return np.zeros(1)
...     def derivative(self, t, xc, y, z, s): return np.zeros(0)
...     def adaptive_parameters(self, xc): return np.zeros(0)
>>> res = simulate(sc, Zero())
>>> res.diverged, float(res.t[-1])
(False, 1.0)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .disturbances import Disturbances, disturbances_from_spec
from .integrate import RK4
from .plant import ENVELOPE, SimPlant, build_plant
from .reference import CommandSignal
from .scenario import Scenario

__all__ = ["SimResult", "apply_overrides", "simulate", "envelope_violation"]


@dataclass(frozen=True, eq=False)
class SimResult:
    """A logged closed-loop run (arrays sampled every ``log_dt``).

    Attributes
    ----------
    t : ndarray (N,)
    x : ndarray (N, n_x)
        Plant state (absolute for the nonlinear plant) incl. actuator states.
    u : ndarray (N, m)
        Actuator commands from the controller (deviations from the reference trim).
    y : ndarray (N, p)
        Measurements given to the controller (with noise/disturbance).
    z, z_cmd : ndarray (N, d)
        True tracked outputs and their (shaped) commands, controller units.
    z_cmd_raw : ndarray (N, d)
        Unshaped step commands.
    params : ndarray (N, n_theta)
        Adaptive parameters (empty columns for the baseline).
    delta, delta_rate : ndarray (N, m)
        Actuator deflections (deviation) and rates (rad, rad/s).
    surf : ndarray (N, m)
        Effective (uncertainty-mixed) absolute surface deflections (rad).
    diverged : bool
    reason : str
    t_diverged : float or None
    wall_time : float
        Seconds spent in the integration loop.
    """

    scenario: Scenario
    controller_name: str
    plant: SimPlant
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    y: np.ndarray
    z: np.ndarray
    z_cmd: np.ndarray
    z_cmd_raw: np.ndarray
    params: np.ndarray
    delta: np.ndarray
    delta_rate: np.ndarray
    surf: np.ndarray
    diverged: bool
    reason: str
    t_diverged: float | None
    wall_time: float
    n_steps: int
    dt: float
    seed: int
    xc0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    x_final: np.ndarray = field(default_factory=lambda: np.zeros(0))
    xc_final: np.ndarray = field(default_factory=lambda: np.zeros(0))
    extra: dict = field(default_factory=dict)

    @property
    def t_end(self) -> float:
        """Last simulated time."""
        return float(self.t[-1]) if self.t.size else 0.0


def envelope_violation(env: np.ndarray) -> str:
    """Empty string when ``env = [V, alpha, q, eta]`` is inside the envelope, else why not.

    Examples
    --------
    >>> envelope_violation(np.array([30.0, 0.1, 0.0, 0.2]))
    ''
    >>> envelope_violation(np.array([30.0, 0.1, 1.5, 0.2]))
    '|q| = 1.5 rad/s > 1 rad/s'
    """
    V, alpha, q, eta = (float(v) for v in env)
    if not all(math.isfinite(v) for v in (V, alpha, q, eta)):
        return "non-finite plant state"
    if abs(alpha) > ENVELOPE["alpha"]:
        return f"|alpha| = {math.degrees(abs(alpha)):.1f} deg > 30 deg"
    if abs(eta) > ENVELOPE["eta"]:
        return f"|eta| = {math.degrees(abs(eta)):.1f} deg > 45 deg"
    if abs(q) > ENVELOPE["q"]:
        return f"|q| = {abs(q):.3g} rad/s > 1 rad/s"
    lo, hi = ENVELOPE["V"]
    if not lo <= V <= hi:
        return f"V = {V:.1f} ft/s outside [{lo:.0f}, {hi:.0f}] ft/s"
    return ""


def _check_controller(ctrl: Any, plant: SimPlant) -> None:
    for attr in ("n_xc", "initial_state", "derivative", "output", "adaptive_parameters"):
        if not hasattr(ctrl, attr):
            raise TypeError(f"controller lacks {attr!r} (vfa.controller.runtime.interface)")
    for what, mine in (("y_names", plant.y_names), ("z_names", plant.z_names),
                       ("u_names", plant.u_names)):
        theirs = getattr(ctrl, what, None)
        if theirs is not None and len(tuple(theirs)) != len(mine):
            raise ValueError(
                f"controller {getattr(ctrl, 'name', '?')!r} has {what} = {tuple(theirs)}, the "
                f"{plant.kind} plant provides {mine}"
            )


def apply_overrides(scenario: Scenario, t_final: float | None = None,
                    dt: float | None = None, seed: int | None = None,
                    log_dt: float | None = None) -> Scenario:
    """``scenario`` with the given run settings replaced; a new ``dt`` without ``log_dt``
    keeps the logging interval a whole number of steps (both backends use this rule)."""
    changes = {k: v for k, v in (("t_final", t_final), ("dt", dt), ("seed", seed),
                                 ("log_dt", log_dt)) if v is not None}
    if "dt" in changes and "log_dt" not in changes:
        k = max(1, round(scenario.log_dt / changes["dt"]))
        changes["log_dt"] = k * changes["dt"]
    return scenario.replace(**changes) if changes else scenario


def simulate(
    scenario: Scenario,
    controller: Any,
    *,
    plant: SimPlant | None = None,
    t_final: float | None = None,
    dt: float | None = None,
    seed: int | None = None,
    log_dt: float | None = None,
) -> SimResult:
    """Run the scenario's closed loop with ``controller`` (``vfa.controller.runtime``
    interface).

    Parameters
    ----------
    scenario : Scenario
    controller : Controller
    plant : SimPlant, optional
        Prebuilt plant (saves the trim when running several controllers).
    t_final, dt, seed, log_dt : optional
        Override the scenario's values.

    Returns
    -------
    SimResult
    """
    sc = apply_overrides(scenario, t_final, dt, seed, log_dt)
    p = plant if plant is not None else build_plant(sc)
    _check_controller(controller, p)
    dist: Disturbances = disturbances_from_spec(
        sc.noise, sc.sine, sc.gusts, p.m, p.output_is_angle, p.disturbance_names)
    cmd = CommandSignal.from_spec(sc.commands, sc.tracked, sc.plant.eta0_deg)

    h = sc.dt
    n_steps = int(round(sc.t_final / h))
    every = int(round(sc.log_dt / h))
    n_log = n_steps // every + 1
    nx, nxc = p.n_x, int(controller.n_xc)
    n = nx + nxc
    # exogenous tables: commands at t_k and t_k + h/2, noise per step
    t_grid = np.arange(n_steps + 1) * h
    cmd_full = cmd(t_grid).reshape(n_steps + 1, -1)
    cmd_half = cmd(t_grid[:-1] + 0.5 * h).reshape(n_steps, -1) if n_steps else cmd_full[:0]
    w_in, w_out = dist.noise_table(n_steps + 1, sc.seed)
    has_sine, has_gust = dist.has_sine, bool(dist.gusts)

    f_fast, g_fast = p.fast()
    d_buf = np.zeros(p.n_d)
    iy_eta, eta_ref, z_index = p.eta_y_index, p.eta_ref, list(p.z_index)
    ctrl_out, ctrl_der = controller.output, controller.derivative
    # one pass per stage when the controller offers it (rd2/rd3 evaluate the whole law for
    # either output: calling output + derivative would do that work twice)
    ctrl_eval = getattr(controller, "evaluate", None)

    # per-stage scratch shared with the logger
    stage: dict[str, Any] = {}

    def F(t: float, s: np.ndarray, out: np.ndarray, k: int, zc: np.ndarray) -> None:
        x, xc = s[:nx], s[nx:]
        if has_gust:
            dist.gust(t, d_buf)
        y, env, surf = g_fast(x, d_buf)
        ym = y + w_out[k]
        if has_sine:
            si, so = dist.sine(t)
            ym = ym + so
        sched = eta_ref + (ym[iy_eta] if iy_eta is not None else env[3] - eta_ref)
        if ctrl_eval is not None:
            u, xc_dot = ctrl_eval(t, xc, ym, zc, sched)
            u = np.asarray(u, dtype=float)
        else:
            u = np.asarray(ctrl_out(t, xc, ym, zc, sched), dtype=float)
            xc_dot = ctrl_der(t, xc, ym, zc, sched) if nxc else None
        ua = u + w_in[k]
        if has_sine:
            ua = ua + si
        xdot, rate = f_fast(x, ua, d_buf)
        out[:nx] = xdot
        if nxc:
            out[nx:] = xc_dot
        stage["y"], stage["u"], stage["env"], stage["surf"], stage["rate"] = \
            ym, u, env, surf, rate
        stage["ytrue"] = y

    s = np.concatenate([p.x0, np.asarray(controller.initial_state(), dtype=float).ravel()])
    if s.size != n:
        raise ValueError(f"controller initial_state has {s.size - nx} entries, n_xc = {nxc}")
    xc0 = s[nx:].copy()
    n_par = np.asarray(controller.adaptive_parameters(s[nx:])).size
    m, py, d = p.m, len(p.y_names), len(p.z_names)
    L = {
        "t": np.zeros(n_log), "x": np.zeros((n_log, nx)), "u": np.zeros((n_log, m)),
        "y": np.zeros((n_log, py)), "z": np.zeros((n_log, d)), "z_cmd": np.zeros((n_log, d)),
        "params": np.zeros((n_log, n_par)), "delta": np.zeros((n_log, m)),
        "delta_rate": np.zeros((n_log, m)), "surf": np.zeros((n_log, m)),
    }
    rk = RK4(n)
    k1 = rk.k1
    diverged, reason, t_div = False, "", None
    i_log = 0
    t0 = time.perf_counter()
    k = 0
    while True:
        t = k * h
        zc = cmd_full[k]
        F(t, s, k1, k, zc)
        why = envelope_violation(stage["env"])
        if not why and not (np.all(np.isfinite(k1)) and np.all(np.isfinite(s))):
            why = "non-finite closed-loop state"
        if k % every == 0 or why:
            L["t"][i_log] = t
            L["x"][i_log] = s[:nx]
            L["u"][i_log] = stage["u"]
            L["y"][i_log] = stage["y"]
            L["z"][i_log] = stage["ytrue"][z_index]
            L["z_cmd"][i_log] = zc
            L["params"][i_log] = np.asarray(controller.adaptive_parameters(s[nx:])).ravel()
            L["delta"][i_log] = s[nx - p.actuators.n_states: nx - p.actuators.n_states + m]
            L["delta_rate"][i_log] = stage["rate"]
            L["surf"][i_log] = stage["surf"]
            i_log += 1
        if why:
            diverged, reason, t_div = True, why, t
            break
        if k >= n_steps:
            break
        zh = cmd_half[k]
        zn = cmd_full[k + 1]
        rk.step(F, t, s, h, True, half=(k, zh), end=(k, zn))
        k += 1
    wall = time.perf_counter() - t0
    logs = {key: val[:i_log] for key, val in L.items()}
    return SimResult(
        scenario=sc, controller_name=str(getattr(controller, "name", type(controller).__name__)),
        plant=p, z_cmd_raw=cmd.raw(logs["t"]).reshape(i_log, -1), diverged=diverged,
        reason=reason, t_diverged=t_div, wall_time=wall, n_steps=k, dt=h, seed=sc.seed,
        xc0=xc0, x_final=s[:nx].copy(), xc_final=s[nx:].copy(), **logs,
    )

