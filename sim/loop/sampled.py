"""The closed loop with the generated controller library as a sampled-data controller.

One idea: fly the controller an FMU or a flight processor runs - the library's
``vfa_<kind>_ctrl_step`` (:class:`vfa.codegen.generate.ControllerUnit`, in ``double`` or
``single`` precision) called once per step ``h`` with the measurements, commands and
scheduling variable of the step start, its ``u`` held over the step - against the plant in
double precision. The plant side is the simulator's compiled closed loop with the *hold
law* (:func:`hold_law`: state ``u_hold``, zero rate, ``u = u_hold``, sampled at the step
start), so plant, actuators, envelope check, disturbances and logging are those of
``simulate(backend="compiled")``; per step: ``u_k = ctrl_step(y_k, z_cmd(t_k), sched_k)``,
``u_hold = u_k``, one RK4 step of the plant. The controller's step is
:mod:`vfa.codegen.held_step`'s (rd3: first-order hold of ``y``).

This is not the simulator's scheme (there the controller state is integrated together with
the plant, the measurements seen at the RK4 stages); the double-precision sampled loop is
the reference the single-precision one is measured against. Single precision of a law with
exponential tuner groups (rd3) is refused unless ``allow_unvalidated``
(:func:`vfa.codegen.precision.check_single_law`).

Examples
--------
>>> res = simulate_sampled(load_scenario("fig4-5b"), law, precision="single")  # doctest: +SKIP
>>> res.extra["backend"]  # doctest: +SKIP
'sampled-single'
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np
from vfa.codegen.build import build_library
from vfa.codegen.c_templates import ERROR_CODES
from vfa.codegen.held_step import check_sampled_law
from vfa.codegen.precision import check_precision, check_single_law
from vfa.codegen.wrapper import CompiledClosedLoop, CompiledController, CompiledError
from vfa.controller.runtime import Law
from vfa.controller.runtime.law import RHS_INPUTS, RHS_OUTPUTS
from vfa.model.layout import Layout
from vfa.model.sxlock import SX_LOCK
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.compiled import DEFAULT_BUILD_DIR, loop_library
from vfa.sim.loop.plant import SimPlant, build_plant
from vfa.sim.loop.run_inputs import RunOutput, run_inputs
from vfa.sim.loop.simulate import SimResult, apply_overrides, result_from_run
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["hold_law", "simulate_sampled"]

_MESSAGES = {v: k for k, v in ERROR_CODES.items()}


def hold_law(law: Law) -> Law:
    """The plant side of a sampled-data controller with ``law``'s signals: state ``u_hold``
    (one entry per control), zero rate, ``u = u_hold``, held (sampled unchanged at every step
    start). Declared with feedthrough, so the closed loop refuses measurements that depend
    on ``u`` directly (the controller reads ``y_k`` before it sets ``u_k``)."""
    m = len(law.u_names)
    with SX_LOCK:
        xc = ca.SX.sym("xc", m)
        ins = [xc, ca.SX.sym("y", len(law.y_names)), ca.SX.sym("zcmd", len(law.z_names)),
               ca.SX.sym("sched")]
        rhs = ca.Function("hold_rhs", ins, [ca.SX.zeros(m), xc], list(RHS_INPUTS),
                          list(RHS_OUTPUTS))
        sample = ca.Function("hold_sample", [xc], [xc])
    return Law(kind="hold", rhs=rhs, layout=Layout.of([("u_hold", m)]), xc0=np.zeros(m),
               y_names=law.y_names, z_names=law.z_names, u_names=law.u_names,
               feedthrough=True, held_components=("u_hold",), sample=sample)


def simulate_sampled(scenario: Scenario, law: Law, *, precision: str = "double",
                     plant: SimPlant | None = None, t_final: float | None = None,
                     log_dt: float | None = None, build_dir: str | Path | None = None,
                     allow_unvalidated: bool = False, allow_unstable: bool = False
                     ) -> SimResult:
    """Run ``scenario`` with ``law``'s generated controller library in ``precision`` as a
    sampled-data controller (module docstring); the result as ``simulate`` records it
    (``extra["backend"] = "sampled-<precision>"``; ``xc`` is the law's part of the
    library's state, read back in double: for a law with tuner groups the unit also carries
    the first-order hold's ``y_{k-1}`` and flag, :func:`vfa.codegen.held_step.unit_state`,
    not logged). A law with exponential tuner groups (rd3, ``mu > 0``) is refused above its
    step bound (:func:`vfa.codegen.held_step.check_sampled_law`) unless ``allow_unstable``
    (to measure it)."""
    check_precision(precision)
    check_single_law(law, precision, allow_unvalidated)
    sc = apply_overrides(scenario, t_final, None, None, log_dt)
    if not allow_unstable:
        check_sampled_law(law, sc.dt)
    p = plant if plant is not None else build_plant(sc)
    build_dir = build_dir or DEFAULT_BUILD_DIR
    hold = hold_law(law)
    cl = closed_loop(p.model, hold, cache_dir=build_dir)
    loop = CompiledClosedLoop(loop_library(cl, build_dir).shared, "vfa_cl_hold")
    name = law.kind if precision == "double" else f"{law.kind}_single"
    lib = build_library(name, law, None, build_dir, precision=precision)
    ctrl = CompiledController(lib.shared, lib.controller_prefix, h=sc.dt, precision=precision)
    ri = run_inputs(sc, p, hold)
    out = _run(cl, loop, ri, ctrl, p.n_x, law.n_xc)
    lay = Layout.of([(n, (p.n_x + law.n_xc,) if n == "X" else s)
                     for n, s in cl.log_layout.blocks])
    ri_law = dataclasses.replace(ri, x0=np.concatenate([ri.x0[:p.n_x], law.xc0]))
    return result_from_run(sc, law, p, SimpleNamespace(log_layout=lay, plant=cl.plant),
                           ri_law, out, f"sampled-{precision}")


def _run(cl: Any, loop: CompiledClosedLoop, ri: Any, ctrl: CompiledController,
         n_x: int, n_xc: int) -> RunOutput:
    """The step loop: one call of the controller and one of the plant's C driver per step;
    the log rows carry ``[plant state, the law's n_xc controller states]`` as ``X``."""
    lay = cl.log_layout
    sx, sy, ssc = lay.slice("X"), lay.slice("y"), lay.slice("sched")
    zc = cl.plant.exo_layout.slice("z_cmd")
    x, h, every = ri.x0.copy(), ri.h, ri.every
    rows, k, why = [], 0, 0
    yb, zb, sb, step = ctrl.bound_step()
    c0, t0 = time.process_time(), time.perf_counter()
    row = None
    for _k0, n_w, r, noise in ri.windows():
        for j in range(n_w):
            if row is None:  # the measurements at t_0
                row = loop.run(x, ri.p, r[2 * j:2 * j + 1], noise[j:j + 1], h, 0, 1)["log"][0]
            yb[:], zb[:], sb[:] = row[sy], r[2 * j, zc], row[ssc]
            xc_k = ctrl.xc[:n_xc].astype(float)  # the law's state at t_k, for the log row
            rc = step()
            if rc:
                raise CompiledError(f"{ctrl.prefix}_ctrl_step: {_MESSAGES.get(rc, rc)} at "
                                    f"t = {k * h:g} s")
            x[n_x:] = ctrl.u
            out = loop.run(x, ri.p, r[2 * j:2 * j + 3], noise[j:j + 2], h, 1, 1)
            log = out["log"][: out["n_logged"]]
            if k % every == 0 or out["why"]:
                rows.append(np.concatenate([log[0, sx][:n_x], xc_k, log[0, sx.stop:]]))
            why = out["why"]
            if why:
                break
            x, row, k = out["x_final"].copy(), log[1].copy(), k + 1
        if why:
            break
    if not why and k % every == 0:  # the last logged row, at t_final
        rows.append(np.concatenate([row[sx][:n_x], ctrl.xc[:n_xc].astype(float),
                                    row[sx.stop:]]))
    return RunOutput(log=np.array(rows), k_end=k, why=why, x_final=np.concatenate(
        [x[:n_x], ctrl.xc[:n_xc].astype(float)]), cpu_time=time.process_time() - c0,
        wall_time=time.perf_counter() - t0, extra={"controller_prefix": ctrl.prefix})
