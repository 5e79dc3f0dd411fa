"""The campaign's bridge to the simulator: one run = scenario + overrides + controller + backend.

* :func:`prepare_backend` (parent, once per campaign): for ``backend = "compiled"`` builds (or
  finds, content-hashed) the shared libraries of every controller of the campaign in
  ``build/codegen/`` and returns their paths for the workers (and the bytes to ship to remote
  workers). If the compiled backend is unavailable it falls back to the python backend and
  says so (``note``, printed and recorded in the summary meta) - never silently.
* :func:`run` (worker, per run): loads the base scenario (cached per process), applies the
  sampled parameters (:func:`~.overrides.apply_overrides`) and calls the simulator's single
  entry point, returning the metrics.json dict.
* :func:`trajectory` re-simulates one run with logging (for the worst-runs plot).
* :func:`validate_parameters` checks, before anything is written, that every spec parameter
  names something in the base scenario and that a few sampled runs give valid scenarios.
* :func:`check_step_sizes` applies ``vfa sim``'s step-size check
  (:func:`vfa.sim.loop.stepsize.check_step_size`: ``dt`` within the RK4 stability limit of the
  closed loop at ``t = 0``) before anything is written, to every controller on run 0's
  scenario, and refuses the campaign with the same :class:`~vfa.sim.loop.stepsize.StepSizeError`
  (CLI exit 2). When the spec samples ``dt`` the check runs per run instead, in the worker:
  a run whose ``dt`` is too large becomes an ``error`` record naming the limit (not
  retried). A random plant (``[plant] kind = "random"``) has its own designs in every run:
  each run's step is :func:`~vfa.sim.loop.random_step.random_plant_step` instead.

Examples
--------
>>> from vfa.sim.campaign.spec import parse_spec
>>> spec = parse_spec({"campaign": {"scenario": "fig6-1a", "controllers": ["rd1"],
...     "runs": 3, "seed": 0, "backend": "python"}, "parameters": {"actuator": {
...     "zeta": {"dist": "uniform", "low": 0.3, "high": 2.5}}}})
>>> validate_parameters(spec)
>>> prepare_backend(spec).backend
'python'
"""

from __future__ import annotations

import pickle
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from vfa.codegen.build import CodegenError
from vfa.sim.analysis.law_assumptions import failed_assumption
from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.loop.clairvoyant import CLAIRVOYANT, clairvoyant_step, true_plant_key
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.compiled import loop_library
from vfa.sim.loop.controllers import build_controller, build_design, controller_rules, law_options
from vfa.sim.loop.law_rules import compact
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.random_step import random_plant_step
from vfa.sim.loop.simulate import simulate
from vfa.sim.loop.stepsize import StepSizeError, closed_loop_step_limit, step_size_message
from vfa.sim.scenarios.scenario import ScenarioError, load_scenario

from .errors import CampaignSpecError
from .overrides import apply_overrides
from .spec import CampaignSpec

__all__ = ["BackendPrep", "check_step_sizes", "prepare_backend", "run", "run_metrics",
           "run_setup", "trajectory", "validate_parameters"]

DEFAULT_RUNNER = "vfa.sim.campaign.adapter:run"


@dataclass(frozen=True)
class BackendPrep:
    """Result of :func:`prepare_backend`."""

    backend: str
    context: dict = field(default_factory=dict)
    note: str = ""
    #: files to ship to remote workers: {path relative to the build dir: bytes}
    ship: dict = field(default_factory=dict)


@lru_cache(maxsize=8)
def _base_scenario(name: str) -> Any:

    return load_scenario(name)


def scenario_for(scenario: str, params: dict) -> Any:
    """Base scenario ``scenario`` with the run's ``params`` applied (validated)."""
    return apply_overrides(_base_scenario(scenario), params)


def validate_parameters(spec: CampaignSpec, n_probe: int = 3) -> None:
    """Raise :class:`CampaignSpecError` unless the spec's parameters fit its base scenario."""

    try:
        _base_scenario(spec.scenario)
    except ScenarioError as exc:
        raise CampaignSpecError(f"{spec.source}: campaign.scenario: {exc}") from exc
    for i in range(min(n_probe, spec.runs)):
        try:
            scenario_for(spec.scenario, spec.parameters_of(i))
        except CampaignSpecError as exc:
            raise CampaignSpecError(f"{spec.source}: run {i}: {exc}") from exc


def dt_is_sampled(spec: CampaignSpec) -> bool:
    """Whether the spec varies ``dt`` from run to run (a non-fixed ``dt`` parameter)."""
    from .distributions import Fixed

    return any(n == "dt" and not isinstance(d, Fixed) for n, d in spec.parameters)


def _step_hint(limit: dict, where: str) -> str:
    return (f"{where}: set dt <= {0.8 * limit['rk4_dt_max']:.2g} s (campaign parameter "
            "'dt' or the scenario's dt)")


def check_step_sizes(spec: CampaignSpec, controllers: dict[str, Any] | None = None) -> None:
    """``vfa sim``'s step-size check for every controller on run 0's scenario (not the
    clairvoyant: its observer is designed per run, and so is its step,
    :func:`vfa.sim.loop.clairvoyant.clairvoyant_step`).

    Parameters
    ----------
    spec : CampaignSpec
    controllers : dict, optional
        Already built run-time controllers by kind (the compiled path builds them anyway).

    Raises
    ------
    StepSizeError
        Naming the limit, the run and the controller.
    """

    sc = scenario_for(spec.scenario, spec.parameters_of(0))
    if sc.plant.kind == "random":  # a plant and designs per run: the step is per run
        return
    plant = build_plant(sc)
    for c in spec.controllers:
        if c == CLAIRVOYANT:  # its step is its own per run (vfa.sim.clairvoyant_step)
            continue
        ctrl = (controllers or {}).get(c) or _build_controller(sc, c)
        limit = closed_loop_step_limit(sc, ctrl, plant)
        if limit["dt_over_limit"] > 1.0:
            raise StepSizeError(step_size_message(
                limit, _step_hint(limit, f"campaign {spec.name!r}, run 0, controller {c}")))


def _design_key(sc: Any, kind: str) -> tuple:
    """What a controller design depends on (``vfa.sim.loop.controllers.build_design``): the
    reference trim / plant structure, the actuator *order* (which design the baseline uses) -
    never the true actuator parameters or uncertainty, which the campaign varies. The
    clairvoyant's design depends on exactly those: its key is the run's true plant
    (:func:`vfa.sim.loop.clairvoyant.true_plant_key`)."""
    if kind == CLAIRVOYANT:
        return (kind, true_plant_key(sc))
    if sc.plant.kind == "random":  # the designer knows a random plant's actuator constants
        return (kind, sc.plant, sc.actuators, sc.controller)
    return (kind, sc.plant, sc.actuators.order, sc.controller)


_DESIGNS: dict[tuple, Any] = {}


def _design(sc: Any, kind: str) -> Any:
    """The controller design, cached per process (designing is the slow part of a run)."""

    if kind == CLAIRVOYANT:  # one per sampled plant, cached by vfa.sim.loop.clairvoyant
        return build_design(sc, kind)
    key = _design_key(sc, kind)
    if key not in _DESIGNS:
        _DESIGNS[key] = build_design(sc, kind)
    return _DESIGNS[key]


#: Run-time laws by (design key, law options), most recently used last (:func:`_build_controller`).
_LAWS: OrderedDict[tuple, Any] = OrderedDict()
_LAWS_SIZE = 16


def _build_controller(sc: Any, kind: str) -> Any:
    """The run's law, cached per process: a law is a frozen record of its design and its
    options (``vfa.sim.loop.controllers.law_options``), and runs that share both share it - the
    campaign's sampled true plant is a run parameter, not part of the law (building the rd3
    law's equations is ~0.1 s, as much as a 600 s run in the batched loop)."""
    if kind == CLAIRVOYANT:  # designed per sampled plant (cached by vfa.sim.loop.clairvoyant)
        return build_controller(sc, kind, design=_design(sc, kind))
    key = (_design_key(sc, kind), pickle.dumps(sorted(law_options(sc, kind).items())))
    law = _LAWS.get(key)
    if law is None:
        law = _LAWS[key] = build_controller(sc, kind, design=_design(sc, kind))
        while len(_LAWS) > _LAWS_SIZE:
            _LAWS.popitem(last=False)
    _LAWS.move_to_end(key)
    return law


def default_build_dir() -> Path:
    """``build/codegen`` under the current directory (as ``vfa codegen`` uses it), absolute."""
    return (Path.cwd() / "build" / "codegen").resolve()


def prepare_backend(spec: CampaignSpec, runner: str = DEFAULT_RUNNER) -> BackendPrep:
    """Prepare the campaign's backend once in the parent (see the module docstring).

    For the compiled backend the library of every controller is built (or found current in
    the content-hashed cache) here, for the plant structure of the base scenario with run 0's
    parameters; the campaign's parameters are run-time parameters of that library (actuator
    constants, Lambda*, Theta*, trim; the clairvoyant's design matrices), so workers never
    compile.
    """
    if runner != DEFAULT_RUNNER:
        return BackendPrep(backend=spec.backend)
    validate_parameters(spec)
    sampled_dt = dt_is_sampled(spec)
    checks = {"check_dt": True} if sampled_dt else {}
    if spec.backend == "python":
        if not sampled_dt:
            check_step_sizes(spec)
        return BackendPrep(backend="python", context=checks)
    probes = [scenario_for(spec.scenario, spec.parameters_of(i))
              for i in range(min(3, spec.runs))]
    fixed = [c for c in spec.controllers if c != CLAIRVOYANT]  # designed per run anyway
    if len({_design_key(sc, c) for sc in probes for c in fixed}) > len(fixed):
        if not sampled_dt:
            check_step_sizes(spec)
        return BackendPrep(
            backend="python", context=checks,
            note="the sampled parameters change the controller design (reference trim / plant "
                 "structure, e.g. eta0): compiled libraries would be rebuilt per run; falling "
                 "back to the python backend (much slower)",
        )
    build_dir = default_build_dir()
    libs: dict[str, str] = {}
    sc = probes[0]
    ctrls = {c: _build_controller(sc, c) for c in spec.controllers}
    if not sampled_dt:  # refused here rather than 1000 runs labelled "diverged"
        check_step_sizes(spec, ctrls)
    try:
        plant = build_plant(sc)
        for c in spec.controllers:
            libs[c] = str(loop_library(closed_loop(plant.model, ctrls[c]), build_dir).shared)
    except (ImportError, RuntimeError, ValueError, OSError, KeyError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        return BackendPrep(
            backend="python", context=checks,
            note=f"compiled backend unavailable ({type(exc).__name__}: {msg}); falling back "
                 "to the python backend (much slower)",
        )
    ship: dict[str, bytes] = {}
    for so in libs.values():
        lib_dir = Path(so).parent.parent  # <build_dir>/<kind>-<key12>/
        for f in (lib_dir / "manifest.json", Path(so)):
            ship[str(f.relative_to(build_dir))] = f.read_bytes()
    return BackendPrep(backend="compiled",
                       context={"build_dir": str(build_dir), "libraries": libs, **checks},
                       ship=ship)


def _worker_build_dir(context: dict) -> Path:
    """The parent's build directory if this worker sees it, else the shipped copy."""
    local = Path(context["build_dir"])
    if local.is_dir():
        return local
    from distributed import get_worker

    return Path(get_worker().local_directory) / "vfa-ship"


def run_setup(sc: Any, controller: str, backend: str, context: dict) -> tuple:
    """What a run needs before its loop: ``(scenario, law, plant, library, build_dir)``
    (the run's step-size rules applied; for the compiled backend the library the parent
    built; ``library`` and ``build_dir`` are None for python)."""
    ctrl = _build_controller(sc, controller)
    plant = build_plant(sc)
    if controller == CLAIRVOYANT:  # its observer is the run's own: dt from its design
        sc = clairvoyant_step(sc, closed_loop_step_limit(sc, ctrl, plant))
    elif sc.plant.kind == "random":  # every design is the run's own (scenarios.random_plant)
        sc = random_plant_step(sc, closed_loop_step_limit(sc, ctrl, plant))
    if context.get("check_dt"):  # the spec samples dt: vfa sim's check, per run

        limit = closed_loop_step_limit(sc, ctrl, plant)
        if limit["dt_over_limit"] > 1.0:
            raise StepSizeError(step_size_message(limit, _step_hint(limit, "this run")))
    if backend != "compiled":
        return sc, ctrl, plant, None, None
    build_dir = _worker_build_dir(context)
    # workers never compile: only the library the parent built is accepted (the
    # clairvoyant's too: its gains, the run's own design, are run-time parameters of one
    # library per loop structure, vfa.sim.loop.clairvoyant)
    try:
        lib = loop_library(closed_loop(plant.model, ctrl), build_dir, build=False)
    except CodegenError as exc:
        raise RuntimeError(f"{exc}; restart the campaign (new --out) to rebuild") from None
    want = Path(context.get("libraries", {}).get(controller, "")).name
    if want and lib.shared.name != want:
        raise RuntimeError(
            f"compiled library {lib.shared.name} is not the one the campaign built "
            f"({want}): the sources or the design changed during the campaign")
    return sc, ctrl, plant, lib, build_dir


def _simulate(sc: Any, controller: str, backend: str, context: dict) -> Any:
    """Simulate with the python or compiled backend; returns the ``SimResult``."""
    sc, ctrl, plant, _, build_dir = run_setup(sc, controller, backend, context)
    if backend == "compiled":
        return simulate(sc, ctrl, backend="compiled", plant=plant, build_dir=build_dir,
                        check_dt=False)  # checked up front, or per run above
    return simulate(sc, ctrl, plant=plant, check_dt=False)


def run_metrics(sc: Any, controller: str, backend: str, res: Any) -> dict:
    """The metrics.json dict of a run's result (``vfa.sim.analysis.metrics.compute_metrics``) plus
    ``backend``, ``assumptions`` (``{"failed": ...}``,
    :func:`vfa.sim.analysis.law_assumptions.failed_assumption`) and ``rules``
    (:func:`vfa.sim.loop.law_rules.compact`)."""
    metrics = compute_metrics(res)
    metrics["backend"] = backend
    # the law's structural assumption that fails on this run's true plant (the payoff
    # report counts such runs apart, vfa.sim.campaign.payoff)
    metrics["assumptions"] = {"failed": failed_assumption(sc, controller)}
    # the law's parameter values and the rule that set each (vfa.sim.loop.law_rules)
    metrics["rules"] = compact(controller_rules(sc, controller, _design(sc, controller)).record)
    return metrics


def run(scenario: str, params: dict, controller: str, backend: str, context: dict) -> dict:
    """Simulate one run with the vfa simulator; return its metrics.json dict
    (``vfa.sim.analysis.metrics.compute_metrics``) plus ``backend``, ``assumptions`` (``{"failed":
    ...}``, :func:`vfa.sim.analysis.law_assumptions.failed_assumption`) and ``rules`` (the law's
    parameter values and rule ids, :func:`vfa.sim.loop.law_rules.compact`; empty for kinds
    without adaptation)."""

    sc = scenario_for(scenario, params)
    return run_metrics(sc, controller, backend, _simulate(sc, controller, backend, context))


def trajectory(scenario: str, params: dict, controller: str, backend: str = "python",
               context: dict | None = None) -> Any:
    """Re-simulate one run with logging; returns the ``SimResult``."""
    return _simulate(scenario_for(scenario, params), controller, backend, context or {})
