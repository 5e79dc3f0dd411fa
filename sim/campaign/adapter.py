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

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from .errors import CampaignSpecError
from .overrides import apply_overrides
from .spec import CampaignSpec

__all__ = ["BackendPrep", "prepare_backend", "run", "trajectory", "validate_parameters"]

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
    from vfa.sim.scenario import load_scenario

    return load_scenario(name)


def scenario_for(scenario: str, params: dict) -> Any:
    """Base scenario ``scenario`` with the run's ``params`` applied (validated)."""
    return apply_overrides(_base_scenario(scenario), params)


def validate_parameters(spec: CampaignSpec, n_probe: int = 3) -> None:
    """Raise :class:`CampaignSpecError` unless the spec's parameters fit its base scenario."""
    from vfa.sim.scenario import ScenarioError

    try:
        _base_scenario(spec.scenario)
    except ScenarioError as exc:
        raise CampaignSpecError(f"{spec.source}: campaign.scenario: {exc}") from exc
    for i in range(min(n_probe, spec.runs)):
        try:
            scenario_for(spec.scenario, spec.parameters_of(i))
        except CampaignSpecError as exc:
            raise CampaignSpecError(f"{spec.source}: run {i}: {exc}") from exc


def _design_key(sc: Any, kind: str) -> tuple:
    """What a controller design depends on (``vfa.sim.controllers.build_design``): the
    reference trim / plant structure, the actuator *order* (which design the baseline uses) -
    never the true actuator parameters or uncertainty, which the campaign varies."""
    return (kind, sc.plant, sc.actuators.order, sc.controller)


_DESIGNS: dict[tuple, Any] = {}


def _design(sc: Any, kind: str) -> Any:
    """The controller design, cached per process (designing is the slow part of a run)."""
    from vfa.sim.controllers import build_design

    key = _design_key(sc, kind)
    if key not in _DESIGNS:
        _DESIGNS[key] = build_design(sc, kind)
    return _DESIGNS[key]


def _build_controller(sc: Any, kind: str) -> Any:
    from vfa.sim.controllers import build_controller

    return build_controller(sc, kind, design=_design(sc, kind))


def default_build_dir() -> Path:
    """``build/codegen`` under the current directory (as ``vfa codegen`` uses it), absolute."""
    return (Path.cwd() / "build" / "codegen").resolve()


def prepare_backend(spec: CampaignSpec, runner: str = DEFAULT_RUNNER) -> BackendPrep:
    """Prepare the campaign's backend once in the parent (see the module docstring).

    For the compiled backend the library of every controller is built (or found current in
    the content-hashed cache) here, for the plant structure of the base scenario with run 0's
    parameters; the campaign's parameters are run-time parameters of that library (actuator
    constants, Lambda*, Theta*, trim), so workers never compile.
    """
    if runner != DEFAULT_RUNNER:
        return BackendPrep(backend=spec.backend)
    validate_parameters(spec)
    if spec.backend == "python":
        return BackendPrep(backend="python")
    probes = [scenario_for(spec.scenario, spec.parameters_of(i))
              for i in range(min(3, spec.runs))]
    if len({_design_key(sc, c) for sc in probes for c in spec.controllers}) > \
            len(spec.controllers):
        return BackendPrep(
            backend="python",
            note="the sampled parameters change the controller design (reference trim / plant "
                 "structure, e.g. eta0): compiled libraries would be rebuilt per run; falling "
                 "back to the python backend (much slower)",
        )
    build_dir = default_build_dir()
    libs: dict[str, str] = {}
    try:
        from vfa.codegen.run import prepare_library

        sc = probes[0]
        for c in spec.controllers:
            lib = prepare_library(sc, _build_controller(sc, c), build_dir)
            libs[c] = str(lib.shared)
    except (ImportError, RuntimeError, ValueError, OSError, KeyError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        return BackendPrep(
            backend="python",
            note=f"compiled backend unavailable ({type(exc).__name__}: {msg}); falling back "
                 "to the python backend (much slower)",
        )
    ship: dict[str, bytes] = {}
    for so in libs.values():
        lib_dir = Path(so).parent.parent  # <build_dir>/<kind>-<key12>/
        for f in (lib_dir / "manifest.json", Path(so)):
            ship[str(f.relative_to(build_dir))] = f.read_bytes()
    from vfa.codegen import cache

    return BackendPrep(backend="compiled",
                       context={"build_dir": str(build_dir), "libraries": libs,
                                "source_hash": cache.source_hash()}, ship=ship)


def _worker_build_dir(context: dict) -> Path:
    """The parent's build directory if this worker sees it, else the shipped copy."""
    local = Path(context["build_dir"])
    if local.is_dir():
        return local
    from distributed import get_worker

    return Path(get_worker().local_directory) / "vfa-ship"


def _simulate(sc: Any, controller: str, backend: str, context: dict) -> Any:
    """Simulate with the python or compiled backend; returns the ``SimResult``."""
    from vfa.sim.plant import build_plant

    if backend == "compiled":
        from vfa.codegen import cache

        want_src = context.get("source_hash")
        if want_src and cache.source_hash() != want_src:  # would recompile in this worker
            raise RuntimeError(
                "the codegen/model sources changed since the campaign built its libraries; "
                "workers do not recompile - restart the campaign (new --out) to rebuild"
            )
    ctrl = _build_controller(sc, controller)
    plant = build_plant(sc)
    if backend == "compiled":
        from vfa.codegen.run import run_compiled

        res = run_compiled(sc, ctrl, plant=plant, build_dir=_worker_build_dir(context))
        want = Path(context.get("libraries", {}).get(controller, "")).name
        got = Path(str(res.extra.get("library", ""))).name
        if want and got != want:
            raise RuntimeError(
                f"compiled library {got} is not the one the campaign built ({want}): the "
                "sources or the design changed during the campaign"
            )
        return res
    from vfa.sim.simulate import simulate

    return simulate(sc, ctrl, plant=plant)


def run(scenario: str, params: dict, controller: str, backend: str, context: dict) -> dict:
    """Simulate one run with the vfa simulator; return its metrics.json dict
    (``vfa.sim.metrics.compute_metrics``) plus ``backend``."""
    from vfa.sim.metrics import compute_metrics

    sc = scenario_for(scenario, params)
    metrics = compute_metrics(_simulate(sc, controller, backend, context))
    metrics["backend"] = backend
    return metrics


def trajectory(scenario: str, params: dict, controller: str, backend: str = "python",
               context: dict | None = None) -> Any:
    """Re-simulate one run with logging; returns the ``SimResult``."""
    return _simulate(scenario_for(scenario, params), controller, backend, context or {})
