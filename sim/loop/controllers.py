"""Which controller a scenario runs: design (``vfa.controller``) + law
(``vfa.controller.runtime.make_controller``), for any registered kind.

* Linear plant (``[plant] kind = "linear"``, e.g. (4.43)/(4.44) for Figs. 4-5): the kind's
  design on the scenario's PLANT.json with the parameters of its ``[design.<kind>]`` table
  (the design function's documented defaults without one). ``baseline`` is the
  observer-based controller of the plant's own design (rd1: the L_rho observer).
* Random plant (``[plant] kind = "random"``, :mod:`.random_plant`): ``rdN`` on the airframe
  with the true actuators (``N = r``) or without (``N = 1``), with the defaults of ``vfa design
  rdN`` (the first usable design, :func:`vfa.controller.design.usable_defaults.usable_design`; the
  scenario's ``[design.rdN]`` parameters kept); ``baseline`` is the observer-based controller of the
  ``rd{r}`` design.
* Nonlinear VFA, Figs. 5-1 / 6-1: the design plant (5.31)/(6.89) of the reference trim with
  the tables' parameters (``vfa.controller.tables.design_point``), or a gain schedule
  (``tables.json`` of ``vfa tables``): ``rdN`` on the design plant with the actuator model of
  relative degree ``N`` (rd1: "pretends the actuator dynamics is not present", rd2: first
  order 1 s, rd3: second order 1 rad/s, 0.7); ``baseline`` is the observer-based controller
  of the scenario's chapter (actuator order ``k``: the ``rd{k+1}`` design - 0: rd1, 1: rd2,
  2: rd3, 3: rd4 on the third-order actuators of ``vfa.controller.plants.actuated``). With sensor
  dynamics of order ``s`` (``[sensors]``, ``vfa.controller.plants.sensors``) the baseline is
  ``rd{k+1+s}``, and the design of that relative degree (only that one) is built on the
  actuators of order ``k`` with the scenario's sensor model (nominal time constant); the
  lower ``rdN`` keep their sensor-free design plants (rd3 on a second-order-actuator +
  sensor scenario is (6.89), which lacks the lag).

Gains: fixed at the reference trim, or (``[controller] gains = "scheduled"``, the thesis'
"We schedule the control parameters using real-time eta measurements", the default of the
chapter 5/6 scenarios) interpolated in the measured dihedral between the designs at
eta0 = 10, 10.5, ..., 12 deg (etadot0 = 0; the points of ``vfa tables``, built once per
process) - or from a ``tables.json`` (``--tables``). A design record (``vfa design ... --out
D.json``, :func:`vfa.controller.design.designs.load_design`) can be given instead: it is used as
it is.

Examples
--------
>>> design_for("baseline", actuator_order=2, plant_kind="nonlinear")
'rd3'
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from vfa.controller.design.designs import DESIGNS
from vfa.controller.design.usable_defaults import usable_design
from vfa.controller.plants.actuated import ORDERS
from vfa.controller.plants.sensors import NOMINAL_SENSOR_PARAMS
from vfa.controller.runtime import KINDS, Law, make_controller
from vfa.controller.runtime.schedule import GainSchedule
from vfa.controller.schedule import load_tables
from vfa.controller.tables import TABLE_PARAMS, design_point
from vfa.model import build_model
from vfa.model.grid import DEFAULT_ETA0_DEG
from vfa.sim.loop import schedule_cache
from vfa.sim.loop.clairvoyant import (
    CLAIRVOYANT,
    cached_design,
    true_linear_plant,
    true_sensor,
    true_trim_point,
)
from vfa.sim.loop.law_rules import RULE, LawRules, law_rules
from vfa.sim.loop.plant import load_plant_file, reference_trim
from vfa.sim.scenarios.actuators import actuator_parameters
from vfa.sim.scenarios.random_plant import random_design_plant, random_plant, true_uncertainty
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["CONTROLLER_KINDS", "THESIS_KINDS", "GAINS", "design_for", "design_sensor",
           "build_design", "clairvoyant_design",
           "schedule_from_tables", "schedule_from_model", "gains_mode", "build_controller",
           "RD3_SIM_OPTIONS", "SIM_DESIGN_OVERRIDES", "sim_design_params", "controller_rules",
           "kind_gamma", "law_options"]

#: The registered controller kinds (CLI choices).
CONTROLLER_KINDS = tuple(KINDS)
#: The kinds the thesis runs on the 3-wing VFA (the defaults of ``vfa codegen``); the general
#: rd-r kinds (rd4, ...) need a plant of relative degree r.
THESIS_KINDS = ("baseline", "rd1", "rd2", "rd3")
#: Options the VFA scenarios add to rd3 (none: the law as Theorem 6.2 states it, mu of (6.84);
#: ``known_wz_zero`` / ``ey0_leak`` are law options a scenario or ``--option`` may set - see
#: sim/README.md "Rules" for the runs that decided this). Every law has a key ``gamma_<kind>``
#: (the law's own gain, else the scenario's common ``gamma``).
RD3_SIM_OPTIONS: dict[str, Any] = {}
#: ``[controller] gains`` values: fixed at the reference trim, or scheduled on measured eta.
GAINS = ("fixed", "scheduled")
#: What the simulator's VFA designs change in the tables' parameters: no baseline
#: input-loop margins (C.48) in a record's ``extras`` (~40 % of the rd3 schedule's design
#: time; no run reads them, and every gain is the same: ``tests/sim/test_sim_designs.py``).
SIM_DESIGN_OVERRIDES: dict[str, Any] = {"margins": False}
#: Design of the VFA baseline per true actuator order (the one of relative degree order + 1).
_VFA_BASELINE = {o: f"rd{o + 1}" for o in ORDERS}


def design_for(kind: str, actuator_order: int, plant_kind: str, sensor_order: int = 0) -> str:
    """The design controller ``kind`` uses on a scenario (see the module docstring).

    Examples
    --------
    >>> design_for("baseline", actuator_order=2, plant_kind="nonlinear", sensor_order=1)
    'rd4'
    """
    if kind not in KINDS:
        raise ValueError(f"unknown controller {kind!r}; choose one of {list(KINDS)}")
    r = KINDS[kind].relative_degree
    if r is not None:
        return f"rd{r}"
    if plant_kind == "linear":
        return "rd1"
    return f"rd{int(_VFA_BASELINE[actuator_order][2:]) + sensor_order}"


def design_sensor(sc: Scenario, dname: str) -> dict[str, Any] | None:
    """The sensor model design ``dname`` is built with on ``sc`` (module docstring): the
    scenario's sensors with their nominal time constant for the design whose relative degree
    is the truth's, else none."""
    s = sc.sensors
    if not s.order or dname != design_for("baseline", sc.actuators.order, sc.plant.kind,
                                          s.order):
        return None
    return {"order": s.order, "tau": NOMINAL_SENSOR_PARAMS["tau"], "outputs": list(s.outputs)}


def _vfa_point(sc: Scenario, model: Any | None, eta0_deg: float | None = None,
               etadot0_deg_s: float | None = None) -> dict[str, Any]:
    m = model if model is not None else build_model(sc.plant.variant)
    eta = sc.plant.eta0_deg if eta0_deg is None else eta0_deg
    etad = sc.plant.etadot0_deg_s if etadot0_deg_s is None else etadot0_deg_s
    tp, lin = reference_trim(m, eta, etad)
    return {"A6": lin.A6, "B6": lin.B6, "x0": tp.x0, "eta0_deg": eta, "etadot0_deg_s": etad}


def sim_design_params(dname: str) -> dict[str, dict[str, Any]]:
    """``design_point``'s ``params`` for design ``dname`` in a run: the entries of
    :data:`SIM_DESIGN_OVERRIDES` whose keys the tables' parameters of ``dname`` set (every
    other parameter stays the tables')."""
    own = TABLE_PARAMS.get(dname, {})
    return {dname: {k: v for k, v in SIM_DESIGN_OVERRIDES.items() if k in own}}


def gains_mode(sc: Scenario) -> str:
    """``[controller] gains`` of ``sc`` (default ``"fixed"``), checked against :data:`GAINS`."""
    mode = sc.controller_options.get("gains", "fixed")
    if mode not in GAINS:
        raise ValueError(f"[controller] gains = {mode!r}: choose one of {list(GAINS)}")
    if mode == "scheduled" and sc.plant.kind != "nonlinear":
        raise ValueError("[controller] gains = 'scheduled' needs the nonlinear VFA (a linear "
                         "plant has one design)")
    return mode


_SCHEDULES: dict[tuple, GainSchedule] = {}


def schedule_from_model(sc: Scenario, dname: str, model: Any | None = None,
                        cache_dir: str | Path | None = None) -> GainSchedule:
    """Design ``dname`` at eta0 = :data:`~vfa.model.grid.DEFAULT_ETA0_DEG` (etadot0 = 0) of
    the scenario's model variant, as a schedule in the measured dihedral (rad); built once
    per process, and with ``cache_dir`` read from (or written to) the disk cache of
    :mod:`vfa.sim.loop.schedule_cache` (the same schedule, without designing it)."""
    sensor = design_sensor(sc, dname)
    key = (sc.plant.variant, dname, DEFAULT_ETA0_DEG) + (
        (repr(sorted(sensor.items())),) if sensor else ())
    if key in _SCHEDULES:
        return _SCHEDULES[key]
    params = sim_design_params(dname)
    disk_key = None if cache_dir is None else schedule_cache.key(
        {"variant": sc.plant.variant, "design": dname, "eta0_deg": list(DEFAULT_ETA0_DEG),
         "etadot0_deg_s": 0.0, "sensor": sensor, "params": params})
    cached = None if disk_key is None else schedule_cache.load(cache_dir, disk_key)
    if cached is None:
        m = model if model is not None else build_model(sc.plant.variant)
        pairs = [(math.radians(e), design_point(_vfa_point(sc, m, e, 0.0), (dname,),
                                                params=params, sensor=sensor)[dname])
                 for e in DEFAULT_ETA0_DEG]
        cached = GainSchedule.from_pairs(pairs)
        if disk_key is not None:
            schedule_cache.store(cache_dir, disk_key, pairs)
    _SCHEDULES[key] = cached
    return cached


def build_design(sc: Scenario, kind: str, *, tables: str | Path | None = None,
                 model: Any | None = None, cache_dir: str | Path | None = None) -> Any:
    """The design record (or gain schedule) controller ``kind`` uses on scenario ``sc``
    (``clairvoyant``: :func:`clairvoyant_design`; ``cache_dir``: where a schedule designed
    from the model is cached, :func:`schedule_from_model`)."""
    if kind == CLAIRVOYANT:
        if tables is not None:
            raise ValueError("--tables: the clairvoyant designs on the run's true plant, not "
                             "from gain tables")
        return cached_design(sc, lambda: clairvoyant_design(sc, model))
    dname = design_for(kind, sc.actuators.order, sc.plant.kind, sc.sensors.order)
    if sc.plant.kind == "random":
        if tables is not None:
            raise ValueError("--tables schedules the VFA's gains; a random plant has one design")
        return usable_design(dname, random_design_plant(sc, dname),
                             sc.design_params.get(dname, {})).record
    if sc.plant.kind == "linear":
        if tables is not None:
            raise ValueError("--tables schedules the VFA's gains; a linear plant has one design")
        params = sc.design_params.get(dname, {})
        return DESIGNS[dname](load_plant_file(sc), **params)
    if tables is not None:
        if design_sensor(sc, dname) is not None:
            raise ValueError(f"--tables: the tables' {dname} has no sensor model; scenario "
                             f"{sc.name!r} schedules its own {dname} (drop --tables)")
        return schedule_from_tables(tables, dname)
    if gains_mode(sc) == "scheduled":
        return schedule_from_model(sc, dname, model, cache_dir)
    # the same per-point design as `vfa tables` (nominal actuators tau = 1 s / 1 rad/s, 0.7)
    return design_point(_vfa_point(sc, model), (dname,), params=sim_design_params(dname),
                        sensor=design_sensor(sc, dname))[dname]


def clairvoyant_design(sc: Scenario, model: Any | None = None) -> Any:
    """The baseline's design (same design, table parameters and rules, fixed or scheduled
    as the scenario says) on the run's true plant (:mod:`vfa.sim.loop.clairvoyant`): true
    actuator constants, Lambda*, Theta*, sensor lag; uncached (:func:`build_design` caches
    it per :func:`~vfa.sim.loop.clairvoyant.true_plant_key`).

    Examples
    --------
    >>> import numpy as np
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> sc = load_scenario("fig4-5b")                  # Lambda* = 0.1
    >>> bool(np.allclose(clairvoyant_design(sc).plant.B, 0.1 * load_plant_file(sc).B))
    True
    """
    dname = design_for("baseline", sc.actuators.order, sc.plant.kind, sc.sensors.order)
    if sc.plant.kind == "random":  # the baseline's rd-r on the draw with the true Lambda*, Theta*
        return usable_design(dname, random_plant(sc).true_plant(*true_uncertainty(sc)),
                             sc.design_params.get(dname, {})).record
    if sc.plant.kind == "linear":  # the baseline's rd1 models no actuator: Lambda*, Theta*
        return DESIGNS[dname](true_linear_plant(load_plant_file(sc), sc),
                              **sc.design_params.get(dname, {}))
    act = actuator_parameters(sc.actuators)
    sensor = true_sensor(sc, design_sensor(sc, dname))
    m = model if model is not None else build_model(sc.plant.variant)

    def at(eta0: float | None) -> Any:
        pt = true_trim_point(_vfa_point(sc, m, eta0, None if eta0 is None else 0.0), sc)
        return design_point(pt, (dname,), params=sim_design_params(dname), actuator=act,
                            sensor=sensor)[dname]  # the baseline's run parameters: no margins

    if gains_mode(sc) == "scheduled":
        return GainSchedule.from_pairs([(math.radians(e), at(e)) for e in DEFAULT_ETA0_DEG])
    return at(None)


def schedule_from_tables(path: str | Path, dname: str) -> GainSchedule:
    """The schedule of design ``dname`` over the ``etadot0 = 0`` points of a ``tables.json``
    (``vfa tables``, content hash verified), in the measured dihedral (rad)."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"--tables {str(p)!r} does not exist (run `vfa tables` first)")
    table = load_tables(p)
    missing = [pt.eta0_deg for pt in table.points if dname not in pt.designs]
    if missing:
        raise ValueError(f"{p}: points eta0 = {missing} deg have no {dname!r} design")
    if not any(abs(pt.etadot0_deg_s) <= 1e-12 for pt in table.points):
        raise ValueError(f"{p}: no etadot0 = 0 points to schedule on")
    return GainSchedule.from_table(table, dname)


def kind_gamma(options: Mapping[str, Any], kind: str,
               explicit: Mapping[str, Any]) -> dict[str, Any]:
    """``options`` without the per-law gains ``gamma_<k>`` of every law ``k`` of ``KINDS``;
    the one of ``kind`` becomes its ``gamma`` unless ``explicit`` gives one (an explicit
    ``--gamma`` wins; ``"rule"`` is kept for :func:`build_controller`). A law's own options
    that start with ``gamma_`` (rd3's ``gamma_omega``) are kept.

    Examples
    --------
    >>> kind_gamma({"gamma_rd1": 2, "gamma_rd3": 5, "gamma_omega": 0.1}, "rd3", {})
    {'gamma_omega': 0.1, 'gamma': 5.0}
    """
    out = dict(options)
    own = {k: out.pop(f"gamma_{k}", None) for k in KINDS}
    if own.get(kind) is not None and "gamma" not in explicit:
        out["gamma"] = own[kind] if own[kind] == RULE else float(own[kind])
    return out


def law_options(sc: Scenario, kind: str, **opts: Any) -> dict[str, Any]:
    """The law options of ``kind`` on scenario ``sc``: ``[controller]`` merged under
    ``opts``, the law's own ``gamma_<kind>``, the VFA's rd3 defaults."""
    options = {**sc.controller_options, **opts}
    options.pop("gains", None)                      # how the design is built (build_design)
    options.pop("uncertainty_set", None)            # what the Gamma rule is declared for
    options = kind_gamma(options, kind, opts)
    if kind == "rd3" and sc.plant.kind == "nonlinear":
        for k, v in RD3_SIM_OPTIONS.items():
            options.setdefault(k, v)
    if not options.get("sigma"):
        options.pop("sigma", None)
    if KINDS[kind].config is None:
        options = {k: v for k, v in options.items() if k == "names"}
    return options


def controller_rules(sc: Scenario, kind: str, design: Any, **opts: Any) -> LawRules:
    """The parameter rules of law ``kind`` with ``design`` on ``sc``
    (:func:`vfa.sim.loop.law_rules.law_rules`; ``opts`` are the explicit options, which win)."""
    def make(g: float, **o: Any) -> Law:
        return make_controller(kind, design, **law_options(sc, kind, **{**opts, **o,
                                                                         "gamma": g}))
    return law_rules(sc, kind, design, make, opts)


def build_controller(sc: Scenario, kind: str, *, tables: str | Path | None = None,
                     model: Any | None = None, design: Any | None = None,
                     cache_dir: str | Path | None = None, **opts: Any) -> Law:
    """Law ``kind`` for scenario ``sc`` (``design``: a record or schedule to use instead of
    the scenario's own design; ``cache_dir``: :func:`build_design`'s); where the gain is
    ``"rule"`` (``opts`` or ``[controller]``) the parameters of :func:`controller_rules`, and
    the law's ``options["rules"]`` records which rule produced each value."""
    if design is None:
        design = build_design(sc, kind, tables=tables, model=model, cache_dir=cache_dir)
    rules = controller_rules(sc, kind, design, **opts)
    given = {k: v for k, v in opts.items() if not (k == "gamma" and v == RULE)}
    law = make_controller(kind, design, **law_options(sc, kind, **{**rules.options, **given}))
    if rules.record:
        law = replace(law, options={**law.options, "rules": rules.record})
    return law

