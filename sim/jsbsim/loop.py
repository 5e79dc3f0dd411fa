"""JSBSim flies the truth, the generated controller is stepped between JSBSim steps.

At every step ``k`` (``t_k = k dt``, ``dt = 1 / rate_hz``, JSBSim's own integration step):

1. the measurements ``y_k`` (JSBSim properties: measured then tracked outputs, deviations
   from the trim, plus the scenario's sensor bias and seeded white noise) and the shaped
   commands ``z_cmd(t_k)`` are formed;
2. the controller returns ``u_k`` and advances its state by one step with its inputs held
   (the law's one CasADi step Function, ``step`` of
   :class:`vfa.codegen.generate.ControllerUnit` from :mod:`vfa.codegen.held_step`: classical
   RK4, or for a law with held components or exponential groups, rd3's normalised tuners,
   ``Law.sample`` then ETDRK4 with ``y`` extrapolated from the previous sample, a
   first-order hold): the Python backend evaluates it in CasADi's virtual
   machine, the compiled backend is the generated C (``vfa.codegen``) of the same Function;
3. the surface commands ``trim + u_k`` pass the magnitude limit and the true actuators
   (:func:`actuator_step`: order 0, the first-order lag or the second-order actuator (6.45),
   exact steps), then the failures (effectiveness ``scale`` applied to the deflection, a
   surface stuck at a value) and are written to the bare airframe;
4. JSBSim runs one step (``FGFDMExec.run``); the envelope (absolute JSBSim properties) is
   checked, a violation or a non-finite signal stops the run.

Failures reach JSBSim through its own properties: the added mass (:mod:`.fdm`'s ``vfa-added``
point mass: ``inertia/pointmass-weight-lbs[i]``, ``inertia/pointmass-location-X-inches[i]``)
and JSBSim's Milspec turbulence (``atmosphere/turb-type = 3``, ``atmosphere/turbulence/
milspec/severity``, ``.../windspeed_at_20ft_AGL-fps``; seeded by ``atmosphere/randomseed``).

Examples
--------
>>> sc = load_jsbsim_scenario("jsbsim-f16-pitch").replace(t_final=2.0)  # doctest: +SKIP
>>> run = run_jsbsim(sc, "rd1", backend="compiled")                     # doctest: +SKIP
>>> run.diverged                                                         # doctest: +SKIP
False
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from vfa.codegen.build import build_library
from vfa.codegen.generate import ControllerUnit
from vfa.codegen.held_step import unit_state
from vfa.codegen.wrapper import CompiledController
from vfa.controller.design.designs import DESIGNS
from vfa.controller.plants.plant import Plant
from vfa.controller.runtime import KINDS, Law, make_controller
from vfa.model.fastcall import FastFunction
from vfa.model.lazy_import import lazy_module
from vfa.sim.loop.clairvoyant import CLAIRVOYANT, uncertain_plant
from vfa.sim.loop.controllers import kind_gamma
from vfa.sim.scenarios.reference import CommandSignal

from .fdm import FDM, JSBSimError, open_fdm, restore_trim
from .linearize import Linearization, linearize
from .scenario import JSBSimScenario

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = ["JSBSimRun", "run_jsbsim", "build_jsbsim_law", "scenario_linearization",
           "actuator_step",
           "true_linearization",
           "PythonStepper", "CompiledStepper", "BACKENDS"]

BACKENDS = ("python", "compiled")
KT_TO_FPS = 1.6878098571011957


@dataclass(frozen=True, eq=False)
class JSBSimRun:
    """A logged JSBSim closed-loop run (arrays sampled every ``log_dt``)."""

    scenario: JSBSimScenario
    controller: str
    backend: str
    t: np.ndarray
    y: np.ndarray
    z: np.ndarray
    z_cmd: np.ndarray
    z_cmd_raw: np.ndarray
    u: np.ndarray
    surface: np.ndarray
    params: np.ndarray
    env: np.ndarray
    xc_final: np.ndarray
    diverged: bool
    reason: str
    t_end: float
    wall_time: float
    cpu_time: float
    jsbsim_time: float
    n_steps: int
    lin: Linearization
    names: dict = field(default_factory=dict)


class PythonStepper:
    """The law's step Function (RK4, or the held step of a law with held components)
    evaluated by CasADi's virtual machine: fill :attr:`y`, :attr:`z`, call :meth:`step`
    (status 0), read :attr:`u`."""

    def __init__(self, law: Law, dt: float):
        self.fun = FastFunction(ControllerUnit.from_law(f"vfa_{law.kind}", law).step)
        xc, self.y, self.z, _, h = self.fun.inputs
        xc[:] = unit_state(law)
        h[:] = dt
        self._next, self.u = self.fun.outputs
        self._n_xc = law.n_xc

    @property
    def xc(self) -> np.ndarray:
        """The law's controller state (a view of the unit's state, :func:`unit_state`)."""
        return self.fun.inputs[0][:self._n_xc]

    def step(self) -> int:
        """``u`` at the current state (into :attr:`u`); the state advances one step."""
        self.fun.evaluate()
        self.fun.inputs[0][:] = self._next
        return 0 if np.isfinite(self._next).all() else 1


class CompiledStepper:
    """The generated C library of the same step (``vfa.codegen``), same interface."""

    def __init__(self, law: Law, dt: float, build_dir: str | Path):
        lib = build_library(law.kind, law, None, build_dir)
        self.ctrl = CompiledController(lib.shared, lib.controller_prefix, h=dt)
        self.ctrl.reset(unit_state(law))
        self.y, self.z, _, self.step = self.ctrl.bound_step()
        self.u = self.ctrl.u
        self.library = str(lib.shared)
        self._n_xc = law.n_xc

    @property
    def xc(self) -> np.ndarray:
        """The law's controller state (a view of the unit's state, :func:`unit_state`)."""
        return self.ctrl.xc[:self._n_xc]


def scenario_linearization(sc: JSBSimScenario, fdm: FDM) -> Linearization:
    """The scenario's trim and design plant (same aircraft, condition, axis, outputs and
    stated actuator as the run)."""
    return linearize(sc.aircraft, sc.altitude_ft, sc.speed_kt, axis=sc.axis,
                     track=sc.track, measure=sc.measure, actuator_order=sc.actuator_order,
                     actuator_tau=sc.actuator_tau, actuator_omega_n=sc.actuator_omega_n,
                     actuator_zeta=sc.actuator_zeta, reference_units=sc.reference_units,
                     fdm=fdm)


def true_linearization(sc: JSBSimScenario) -> Linearization:
    """The plant the failures make (the clairvoyant's design plant): trimmed and linearized
    with the added mass in place, the surface columns of ``B`` and ``D_z`` scaled by the
    effectiveness failures. Refused for failures a linear plant cannot state (a stuck
    surface, a failure after t = 0) and for effectiveness behind a stated actuator."""
    late = [f for f in sc.failures if f.start > 0] + \
        ([sc] if sc.mass_lb > 0 and sc.mass_start > 0 else [])
    if late or any(f.kind == "stuck" for f in sc.failures):
        raise ValueError("clairvoyant: the true plant is one linear plant only for failures "
                         "present from t = 0 that scale a surface or add mass")
    if sc.actuator_order and sc.failures:
        raise ValueError("clairvoyant: effectiveness behind a stated actuator is not modelled")
    fdm = open_fdm(sc.aircraft, sc.rate_hz)
    if sc.mass_lb > 0:
        fdm.exec.run_ic()
        _apply_mass(fdm, sc)
    lin = scenario_linearization(sc, fdm)
    lam = np.ones(len(lin.surfaces))
    for f in sc.failures:
        lam[lin.surfaces.index(f.surface)] *= f.value
    P = uncertain_plant(lin.plant, np.diag(lam), np.zeros((lin.plant.m, lin.plant.n)))
    plant = Plant(**{**P.__dict__, "name": P.name + " (true plant of the failures)"})
    return dataclasses.replace(lin, plant=plant, B=lin.B * lam, D=lin.D * lam)


def build_jsbsim_law(sc: JSBSimScenario, kind: str, lin: Linearization,
                     design: Any | None = None, **opts: Any) -> Law:
    """Law ``kind`` designed on the scenario's plant (``design``: a record to use as is);
    the baseline (and the clairvoyant, on its true plant) is the observer controller of the
    design of the plant's relative degree."""
    if kind not in KINDS:
        raise ValueError(f"unknown controller {kind!r}; choose one of {list(KINDS)}")
    r = KINDS[kind].relative_degree
    dname = f"rd{r}" if r is not None else f"rd{sc.actuator_order + 1}"
    if design is None:
        params = dict(sc.design).get(dname, {})
        design = DESIGNS[dname](lin.plant, **dict(params))
    options = {**dict(sc.controller), **opts}
    options = {} if KINDS[kind].config is None else kind_gamma(options, kind, opts)
    if KINDS[kind].relative_degree is None:       # baseline, clairvoyant
        options["table_design"] = dname
    law = make_controller(kind, design, **options)
    want = lin.measured + lin.tracked
    if len(law.y_names) != len(want):
        raise ValueError(f"law measures {law.y_names}, the scenario provides {want}")
    return law


def actuator_step(sc: JSBSimScenario) -> tuple[float, ...]:
    """Our actuator in front of the surface properties over one JSBSim step, exact for the
    command ``uc`` held over the step (the design plant's stated actuator,
    :func:`~vfa.sim.jsbsim.linearize.linearize`'s ``actuator_order``):

    * order 0: ``(1,)``, the surface is the command;
    * order 1, ``tau delta' = uc - delta``: ``(a,)``, ``delta += a (uc - delta)``,
      ``a = 1 - exp(-dt / tau)``;
    * order 2, ``delta'' = omega_n^2 (uc - delta) - 2 zeta omega_n delta'`` ((6.45)):
      ``(a11, a12, a21, a22) = expm([[0, 1], [-omega_n^2, -2 zeta omega_n]] dt)`` applied
      to ``(delta - uc, delta')``.

    >>> from vfa.sim.jsbsim.scenario import load_jsbsim_scenario
    >>> sc = load_jsbsim_scenario("jsbsim-f16-pitch-rd3")
    >>> [round(v, 6) for v in actuator_step(sc)]
    [0.998103, 0.001993, -1.794141, 0.914377]
    """
    if sc.actuator_order == 0:
        return (1.0,)
    if sc.actuator_order == 1:
        return (1.0 - math.exp(-sc.dt / sc.actuator_tau),)
    w, z = sc.actuator_omega_n, sc.actuator_zeta
    phi = sla.expm(np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]]) * sc.dt)
    return tuple(float(v) for v in phi.ravel())


def _apply_mass(fdm: FDM, sc: JSBSimScenario) -> None:
    i = fdm.added_mass
    w = fdm["inertia/weight-lbs"]
    x_cg = fdm["inertia/cg-x-in"]
    x = x_cg + sc.mass_shift_in * (w + sc.mass_lb) / sc.mass_lb
    fdm[f"inertia/pointmass-location-X-inches[{i}]"] = x
    fdm[f"inertia/pointmass-location-Y-inches[{i}]"] = fdm["inertia/cg-y-in"] + \
        sc.mass_shift_y_in * (w + sc.mass_lb) / sc.mass_lb
    fdm[f"inertia/pointmass-location-Z-inches[{i}]"] = fdm["inertia/cg-z-in"]
    fdm[f"inertia/pointmass-weight-lbs[{i}]"] = sc.mass_lb


def _turbulence(fdm: FDM, sc: JSBSimScenario) -> None:
    if not sc.turbulence_severity:
        return
    fdm["atmosphere/randomseed"] = float(sc.seed)
    fdm["atmosphere/turb-type"] = 3.0
    fdm["atmosphere/turbulence/milspec/severity"] = float(sc.turbulence_severity)
    fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = \
        sc.turbulence_w20_kt * KT_TO_FPS


def run_jsbsim(sc: JSBSimScenario, kind: str, *, backend: str = "python",
               design: Any | None = None, build_dir: str | Path = "build/codegen",
               **opts: Any) -> JSBSimRun:
    """Fly ``sc`` with law ``kind`` on ``backend`` (module docstring). Every run opens its
    own JSBSim model (a model that has flown and is re-trimmed starts its trim from other FCS
    states and lands on a slightly different trim: runs would not be bit-reproducible).
    ``kind = "clairvoyant"`` (:mod:`vfa.sim.loop.clairvoyant`): the baseline's design procedure on
    the *true* plant (:func:`true_linearization`), flown from the same nominal trim."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if kind == CLAIRVOYANT and design is not None:
        raise ValueError("the clairvoyant designs on the run's true plant; it takes no "
                         "--design")
    fdm = open_fdm(sc.aircraft, sc.rate_hz)
    lin = scenario_linearization(sc, fdm)
    if kind == CLAIRVOYANT:
        law = build_jsbsim_law(sc, kind, true_linearization(sc), None, **opts)
    else:
        law = build_jsbsim_law(sc, kind, lin, design, **opts)
    surfaces = [fdm.surface(s) for s in lin.surfaces]
    for f in sc.failures:
        fdm.surface(f.surface)
        if f.surface not in lin.surfaces:
            raise JSBSimError(f"failure on {f.surface}: the {lin.axis} axis flies "
                              f"{list(lin.surfaces)}")
    outputs = lin.measured + lin.tracked
    bad = [k for k, _ in sc.sensor_bias + sc.sensor_noise if k not in outputs]
    bad += [k for k, _, _ in sc.envelope if not fdm.has_property(k)]
    if bad:
        raise JSBSimError(f"sensor/envelope names {bad} are not outputs {list(outputs)} or "
                          f"properties of {sc.aircraft}")
    if backend == "python":
        stepper = PythonStepper(law, sc.dt)
    else:
        stepper = CompiledStepper(law, sc.dt, build_dir)
    restore_trim(fdm, lin.trim)
    _turbulence(fdm, sc)
    trim = lin.trim
    node = fdm.exec.get_property_manager().get_node
    out_nodes = [node(p) for p in outputs]
    y0 = np.array([nd.get_double_value() for nd in out_nodes])      # the trim's outputs
    n_steps = int(round(sc.t_final / sc.dt))
    every = max(1, int(round(sc.log_dt / sc.dt)))
    tgrid = np.arange(n_steps + 1) * sc.dt
    cmd = CommandSignal.from_spec(sc.commands, lin.tracked, eta0_deg=0.0)
    zc_all, zraw_all = cmd(tgrid), cmd.raw(tgrid)
    rng = np.random.default_rng(sc.seed)
    offset = -y0
    std = np.zeros(len(outputs))
    for k, v in sc.sensor_bias:
        offset[outputs.index(k)] += v
    for k, v in sc.sensor_noise:
        std[outputs.index(k)] = v
    offsets = rng.standard_normal((n_steps + 1, len(outputs))) * std + offset
    m = len(surfaces)
    trim_u = [trim.surfaces[s.name] for s in surfaces]
    scale = [1.0] * m
    stuck: list[float | None] = [None] * m
    events = sorted(sc.failures, key=lambda f: f.start)
    lim = math.radians(sc.max_deflection_deg)
    act = actuator_step(sc)
    delta = list(trim_u)
    rate = [0.0] * m
    applied = list(trim_u)
    env_names = [k for k, _, _ in sc.envelope]
    env = [(node(k), lo, hi) for k, lo, hi in sc.envelope]
    cmd_nodes = [node(s.command) for s in surfaces]
    run_step = fdm.exec.run
    ybuf, zbuf, ubuf, step = stepper.y, stepper.z, stepper.u, stepper.step
    raw = np.zeros(len(outputs))
    rows: list[tuple] = []
    diverged, reason, t_end = False, "", sc.t_final
    mass_done = sc.mass_lb <= 0
    pm = len(lin.measured)
    w0, c0, js = time.perf_counter(), time.process_time(), 0.0
    k = 0
    for k in range(n_steps + 1):
        t = k * sc.dt
        if not mass_done and t >= sc.mass_start - 1e-12:
            _apply_mass(fdm, sc)
            mass_done = True
        while events and events[0].start <= t + 1e-12:
            f = events.pop(0)
            j = lin.surfaces.index(f.surface)
            if f.kind == "effectiveness":
                scale[j] = f.value
            else:
                stuck[j] = math.radians(f.value)
        for i, nd in enumerate(out_nodes):
            raw[i] = nd.get_double_value()
        np.add(raw, offsets[k], out=ybuf)
        zbuf[:] = zc_all[k]
        if not math.isfinite(float(raw.sum())):
            diverged, reason, t_end = True, f"non-finite JSBSim output at t = {t:.3f} s", t
        for i, (nd, lo, hi) in enumerate(env):
            v = nd.get_double_value()
            if not lo <= v <= hi:
                diverged, t_end = True, t
                reason = (f"left the envelope at t = {t:.3f} s: {env_names[i]} = {v:.4g} "
                          f"outside [{lo:g}, {hi:g}]")
                break
        if not diverged and step() != 0:
            diverged, t_end = True, t
            reason = f"controller stopped at t = {t:.3f} s: non-finite controller state"
        if not diverged:
            for j in range(m):
                uc = trim_u[j] + ubuf[j]
                if uc > lim:
                    uc = lim
                elif uc < -lim:
                    uc = -lim
                if len(act) == 1:
                    delta[j] += act[0] * (uc - delta[j])
                else:
                    a11, a12, a21, a22 = act
                    d, r = delta[j] - uc, rate[j]
                    delta[j], rate[j] = uc + a11 * d + a12 * r, a21 * d + a22 * r
                applied[j] = scale[j] * delta[j] if stuck[j] is None else stuck[j]
        if k % every == 0 or diverged or k == n_steps:
            rows.append((t, ybuf.copy(), raw[pm:] - y0[pm:], zc_all[k], zraw_all[k],
                         ubuf.copy() if not diverged else np.full(m, np.nan), list(applied),
                         law.adaptive_parameters(stepper.xc),
                         [nd.get_double_value() for nd, _, _ in env]))
        if diverged or k == n_steps:
            break
        if not all(math.isfinite(v) for v in applied):
            diverged, reason, t_end = True, f"non-finite control at t = {t:.3f} s", t
            break
        for nd, v in zip(cmd_nodes, applied, strict=True):
            nd.set_double_value(v)
        j0 = time.perf_counter()
        run_step()
        js += time.perf_counter() - j0
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    cols = list(zip(*rows, strict=True))
    arr = [np.array(c, dtype=float) for c in cols]
    names = {"y": list(outputs), "z": list(lin.tracked), "u": list(lin.inputs),
             "surfaces": list(lin.surfaces), "env": env_names}
    if backend == "compiled":
        names["library"] = stepper.library
    return JSBSimRun(scenario=sc, controller=law.name,
                     backend=backend, t=arr[0], y=arr[1],
                     z=arr[2], z_cmd=arr[3], z_cmd_raw=arr[4], u=arr[5], surface=arr[6],
                     params=arr[7].reshape(len(rows), -1), env=arr[8].reshape(len(rows), -1),
                     xc_final=np.array(stepper.xc, dtype=float).copy(), diverged=diverged,
                     reason=reason, t_end=float(t_end), wall_time=wall, cpu_time=cpu,
                     jsbsim_time=js,
                     n_steps=k, lin=lin, names=names)
