"""Peers of the compiled backend on the same closed loop (``make bench``).

One closed loop (the scenario's plant and law, :func:`~vfa.sim.loop.closed_loop.closed_loop`)
integrated over ``t_final`` by:

- ``ours``: the generated C loop (:func:`vfa.sim.loop.simulate.simulate`, compiled backend) - the
  reference of every error below and the baseline of every cost ratio;
- ``casadi mapaccum``: CasADi's ``mapaccum`` of our one-step Function ``cl.step`` over one
  log interval, called once per interval from Python (JIT-compiled when CasADi's ``shell``
  compiler plugin and gcc are available, else CasADi's virtual machine) - the same steps,
  so its error is rounding only;
- ``solve_ivp LSODA``: :func:`scipy.integrate.solve_ivp` on ``cl.rhs`` with its exact
  CasADi Jacobian;
- ``CVODES rtol=...``: ``casadi.integrator("cvodes")`` (BDF, CasADi's sensitivities off),
  one call per log interval.

The adaptive integrators see the stage samples of the exogenous signals linearly
interpolated in time and a held state (rd3's tuner time scales ``g``) constant between
our steps' updates, i.e. frozen at its initial value: part of their "error" against ours
is that modelling difference (rd3: the held ``g`` stay ``1 + mu |w|^2`` of ``t = 0``).
Errors = ``max |x_peer - x_ours| / max |x_ours - x_ours(t_start)|`` (relative to the motion
in the window) over the logged plant states and, apart, the controller states without the
held ones.

Examples
--------
>>> rows = peer_rows("fig6-1b", "rd3", t_window=2.0)  # doctest: +SKIP
>>> rows[0][0]  # doctest: +SKIP
'peers fig6-1b rd3 (229..231 s): ours (C loop) CPU'
"""

from __future__ import annotations

import shutil
import time
import warnings

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.compiled import run_compiled_loop
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.run_inputs import run_inputs, stage_times
from vfa.sim.loop.simulate import apply_overrides
from vfa.sim.scenarios.scenario import load_scenario

__all__ = ["peer_rows", "CVODES_RTOLS"]

#: Relative tolerances of the CVODES peers.
CVODES_RTOLS = (1e-6, 1e-9, 1e-12)


def _error(x: np.ndarray, ref: np.ndarray) -> float:
    """``max |x - ref|`` over the window relative to the motion ``max |ref - ref[0]|``."""
    n = min(len(x), len(ref))
    scale = max(float(np.abs(ref[:n] - ref[0]).max()), 1e-300)
    return float(np.abs(x[:n] - ref[:n]).max() / scale)


def _mapaccum(cl, ri, jit: bool) -> tuple[np.ndarray, float]:
    """Our RK4 steps as one CasADi ``mapaccum`` per log interval; ``(states, cpu s)``."""
    k, n_iv = ri.every, ri.n_steps // ri.every
    acc = cl.step.mapaccum("acc", k)
    X0 = ca.MX.sym("X0", cl.step.size1_in(0))
    R0, RH, R1 = (ca.MX.sym(nm, cl.step.size1_in(1), k) for nm in ("R0", "RH", "R1"))
    NZ = ca.MX.sym("NZ", cl.step.size1_in(4), k)
    P = ca.MX.sym("P", cl.step.size1_in(5))
    H = ca.MX.sym("H")
    Xs = acc(X0, R0, RH, R1, NZ, ca.repmat(P, 1, k), ca.repmat(H, 1, k))[0]
    opts = {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"],
                                                               "verbose": False}} if jit else {}
    f = ca.Function("interval", [X0, R0, RH, R1, NZ, P, H], [Xs[:, -1]], opts)
    r, nz = ri.whole()
    x = ri.x0.copy()
    out = [x.copy()]
    c0 = time.process_time()
    for j in range(n_iv):
        s = j * k
        x = np.asarray(f(x, r[2 * s:2 * (s + k):2].T, r[2 * s + 1:2 * (s + k):2].T,
                         r[2 * s + 2:2 * (s + k) + 1:2].T, nz[s:s + k].T, ri.p, ri.h)).ravel()
        out.append(x.copy())
    return np.array(out), time.process_time() - c0


def _r_of_t(ri):
    ts = stage_times(ri.n_steps, ri.h)  # window-relative times
    return lambda t: np.array([np.interp(t, ts, col) for col in ri.r.T])


def _lsoda(cl, ri, rtol: float) -> tuple[np.ndarray, float]:
    X, r, nz, p = (ca.SX.sym(nm, cl.rhs.size1_in(i)) for i, nm in enumerate("Xrnp"))
    xdot = cl.rhs(X, r, nz, p)
    F = ca.Function("f", [X, r, nz, p], [xdot, ca.jacobian(xdot, X)])
    r_of_t, n0, p0 = _r_of_t(ri), ri.noise[0], ri.p
    T = ri.n_steps * ri.h
    t_eval = np.arange(ri.n_steps // ri.every + 1) * ri.every * ri.h
    c0 = time.process_time()
    sol = solve_ivp(lambda t, x: np.asarray(F(x, r_of_t(t), n0, p0)[0]).ravel(), (0.0, T),
                    ri.x0, method="LSODA", t_eval=t_eval, rtol=rtol, atol=rtol * 1e-3,
                    jac=lambda t, x: np.asarray(F(x, r_of_t(t), n0, p0)[1]))
    return sol.y.T, time.process_time() - c0


def _cvodes(cl, ri, rtol: float) -> tuple[np.ndarray, float]:
    nr = cl.rhs.size1_in(1)
    X = ca.SX.sym("X", cl.rhs.size1_in(0))
    t = ca.SX.sym("t")
    ra, rb = ca.SX.sym("ra", nr), ca.SX.sym("rb", nr)
    nz, p = ca.SX.sym("n", cl.rhs.size1_in(2)), ca.SX.sym("p", cl.rhs.size1_in(3))
    dt_iv = ri.every * ri.h
    rt = ra + (rb - ra) * (t / dt_iv)
    ode = {"x": X, "t": t, "p": ca.vertcat(ra, rb, nz, p), "ode": cl.rhs(X, rt, nz, p)}
    F = ca.integrator("F", "cvodes", ode, 0.0, dt_iv,
                      {"reltol": rtol, "abstol": rtol * 1e-3, "max_num_steps": 100000})
    r_of_t = _r_of_t(ri)
    x = ri.x0.copy()
    out = [x.copy()]
    c0 = time.process_time()
    for j in range(ri.n_steps // ri.every):
        par = np.concatenate([r_of_t(j * dt_iv), r_of_t((j + 1) * dt_iv), ri.noise[0], ri.p])
        x = np.asarray(F(x0=x, p=par)["xf"]).ravel()
        out.append(x.copy())
    return np.array(out), time.process_time() - c0


def peer_rows(scenario: str = "fig6-1b", kind: str = "rd3", t_start: float = 229.0,
              t_window: float = 10.0, build_dir=None) -> list[tuple[str, float, str]]:
    """Cost (CPU s, and the ratio to ours measured in the same call) and trajectory error
    against ours of every peer of the module docstring, ``(label, value, unit)`` rows.

    Every integrator runs the window ``[t_start, t_start + t_window]`` from our state at
    ``t_start`` (fig6-1b: 1 s before its first command step, so the window has motion;
    before it the loop rests at the trim).
    """
    sc = apply_overrides(load_scenario(scenario), t_final=t_start + t_window)
    plant = build_plant(sc)
    law = build_controller(sc, kind)
    cl = closed_loop(plant.model, law)
    ri_all = run_inputs(sc, plant, law)
    k0 = int(round(t_start / ri_all.h / ri_all.every)) * ri_all.every
    n = ri_all.n_steps - k0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        head = run_compiled_loop(cl, ri_all.window(ri_all.x0, 0, k0), build_dir)
    ri = ri_all.window(head.x_final.copy(), k0, n)
    outs = [run_compiled_loop(cl, ri, build_dir) for _ in range(3)]
    best = min(outs, key=lambda o: o.cpu_time)
    ours = cl.log_layout.unpack(best.log)["X"]
    cpu0 = best.cpu_time
    tag = f"peers {scenario} {kind} ({t_start:g}..{t_start + t_window:g} s)"
    rows = [(f"{tag}: ours (C loop) CPU", cpu0, "s")]

    nxp = plant.n_x
    held = np.zeros(ours.shape[1], dtype=bool)
    for name in law.held_components:
        sl = law.layout.slice(name)
        held[nxp + sl.start:nxp + sl.stop] = True
    ctrl = ~held
    ctrl[:nxp] = False

    def add(name: str, xs: np.ndarray, cpu: float) -> None:
        rows.append((f"{tag}: {name} CPU / ours (same run)", cpu / cpu0, "x"))
        rows.append((f"{tag}: {name} plant-state error vs ours", _error(xs[:, :nxp],
                                                                       ours[:, :nxp]), "rel"))
        rows.append((f"{tag}: {name} controller-state error vs ours (held g left out)",
                     _error(xs[:, ctrl], ours[:, ctrl]), "rel"))

    jit = shutil.which("gcc") is not None
    try:
        xs, cpu = _mapaccum(cl, ri, jit)
        add("casadi mapaccum RK4 " + ("(JIT)" if jit else "(VM)"), xs, cpu)
    except RuntimeError as exc:  # JIT refused: the VM
        if not jit:
            raise
        rows.append((f"{tag}: casadi JIT failed ({str(exc)[:40]}); VM", 0.0, ""))
        xs, cpu = _mapaccum(cl, ri, False)
        add("casadi mapaccum RK4 (VM)", xs, cpu)
    xs, cpu = _lsoda(cl, ri, 1e-8)
    add("solve_ivp LSODA rtol=1e-8 (CasADi Jacobian)", xs, cpu)
    for rtol in CVODES_RTOLS:
        xs, cpu = _cvodes(cl, ri, rtol)
        add(f"CVODES rtol={rtol:g}", xs, cpu)
    return rows
