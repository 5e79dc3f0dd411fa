"""Campaign spec: what to vary, over which controllers, how many runs, with which seed.

A campaign spec is a TOML file::

    [campaign]
    name = "actuators"
    scenario = "fig6_1_nominal"        # base scenario (name under sim/scenarios/ or a path)
    controllers = ["baseline", "rd1", "rd3"]
    runs = 1000                        # samples; every controller simulates every sample
    seed = 2016                        # campaign seed
    backend = "compiled"               # or "python"
    timeout = 120.0                    # per-run wall-clock limit [s]
    max_attempts = 3                   # attempts per run for infrastructure failures
    t_final = 600.0                    # optional; same as parameters.t_final = 600.0
    noise_seeds = "per-run"            # or "fixed" (keep the scenario's noise seed)

    [parameters.actuator]              # dotted names: actuator.omega_n, actuator.zeta
    omega_n = { dist = "log-uniform", low = 0.3, high = 3.0 }
    zeta    = { dist = "uniform", low = 0.3, high = 2.5 }

    [parameters]
    theta_scale = { dist = "normal", mean = 1.0, std = 0.1, low = 0.5 }
    eta0 = 10.0                        # a bare value is a fixed override

Distributions: ``uniform``, ``normal`` (optionally truncated), ``log-uniform``, ``choice``
(any values, e.g. command sequences) and ``grid`` (see :mod:`.distributions`). Parameter
names are resolved against the base scenario by :mod:`.overrides`.

Run ``i``'s parameters (and its noise seed) derive from ``(seed, i)`` only, via
``numpy.random.SeedSequence(seed, spawn_key=(i, crc32(name)))``: results do not depend on
worker count or order, and sample ``i`` is the same for every controller (paired design).

A ``[test_faults]`` table (test-only; never in production specs) injects faults into
chosen runs: ``raise = [runs]``, ``exit_once = [runs]`` (the worker process dies on the first
try), ``exit_first = [runs]`` (it dies on every try of the run's first attempt, so that
attempt ends ``worker_died``), ``exit_always = [runs]``, ``hang = [runs]``,
``hang_once = [runs]`` (hangs on the first try only).

Examples
--------
>>> spec = parse_spec({"campaign": {"scenario": "s", "controllers": ["rd1"], "runs": 4,
...                    "seed": 1}, "parameters": {"actuator": {"tau": {
...                    "dist": "uniform", "low": 0.5, "high": 5.0}}}})
>>> p = spec.parameters_of(2)
>>> 0.5 <= p["actuator.tau"] <= 5.0
True
>>> p == spec.parameters_of(2)
True
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from vfa.controller.runtime import KINDS

from .distributions import Distribution, Fixed, Grid, parse_distribution, run_rng, run_seed
from .errors import CampaignSpecError

__all__ = [
    "CONTROLLERS",
    "CampaignSpec",
    "Faults",
    "Region",
    "canonical_json",
    "load_spec",
    "parse_spec",
    "resolve_spec_path",
    "sha256_of",
]

#: Controllers a campaign can compare (the ``vfa sim --controller`` choices: the one
#: registry of controller kinds, ``clairvoyant`` included).
CONTROLLERS = tuple(KINDS)
BACKENDS = ("compiled", "python")
#: Default bound on the attempts of one run that ends in an infrastructure failure.
DEFAULT_MAX_ATTEMPTS = 3


def canonical_json(obj: Any) -> str:
    """Canonical JSON (sorted keys, no whitespace) used for content hashes.

    Examples
    --------
    >>> canonical_json({"b": 1, "a": [1.5]})
    '{"a":[1.5],"b":1}'
    """
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str,
                      allow_nan=True)


def sha256_of(obj: Any) -> str:
    """SHA-256 hex digest of :func:`canonical_json` of ``obj``.

    Examples
    --------
    >>> len(sha256_of({"a": 1}))
    64
    """
    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()


@dataclass(frozen=True)
class Faults:
    """Test-only fault injection: which runs raise, kill their worker or hang."""

    raise_runs: frozenset[int] = frozenset()
    exit_once: frozenset[int] = frozenset()
    exit_always: frozenset[int] = frozenset()
    hang: frozenset[int] = frozenset()
    hang_once: frozenset[int] = frozenset()
    exit_first: frozenset[int] = frozenset()

    @property
    def any(self) -> bool:
        """Whether any fault is configured."""
        return bool(self.raise_runs or self.exit_once or self.exit_always or self.hang
                    or self.hang_once or self.exit_first)

    def describe(self) -> dict:
        """JSON-able form (for meta / spec hash)."""
        return {k: sorted(v) for k, v in (("raise", self.raise_runs),
                                          ("exit_once", self.exit_once),
                                          ("exit_first", self.exit_first),
                                          ("exit_always", self.exit_always),
                                          ("hang", self.hang),
                                          ("hang_once", self.hang_once)) if v}


@dataclass(frozen=True)
class Region:
    """A named box of parameter space with the thesis' expected outcome per controller.

    ``[regions.bumpy]`` with ``bounds = { "actuator.omega_n" = [1.5, 3.0], ... }`` and
    ``thesis = { baseline = false, rd3 = true }``; the report gives each controller's success
    rate inside the box and whether it agrees with the thesis.
    """

    name: str
    bounds: tuple[tuple[str, float, float], ...]
    thesis: tuple[tuple[str, bool], ...] = ()
    note: str = ""

    def contains(self, params: dict[str, Any]) -> bool:
        """Whether a run's parameters fall inside the box (all bounds inclusive)."""
        for n, lo, hi in self.bounds:
            v = params.get(n)
            if not isinstance(v, int | float) or not lo <= v <= hi:
                return False
        return True

    def describe(self) -> dict:
        """JSON-able form."""
        return {"bounds": {n: [lo, hi] for n, lo, hi in self.bounds},
                "thesis": dict(self.thesis), "note": self.note}


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign spec (see the module docstring for the TOML format).

    Attributes
    ----------
    name, scenario : str
        Campaign name; base scenario name or path.
    controllers : tuple of str
        Controllers compared on every sample (subset of :data:`CONTROLLERS`).
    runs : int
        Number of samples (run indices ``0 .. runs-1``).
    seed : int
        Campaign seed.
    backend : {"compiled", "python"}
    timeout : float
        Per-run wall-clock limit [s].
    parameters : tuple of (name, Distribution)
        In declaration order.
    noise_seeds : {"per-run", "fixed"}
    faults : Faults
        Test-only fault injection.
    max_attempts : int
        Attempts of one run whose outcome is an infrastructure failure (``error``,
        ``timeout``, ``worker_died``) before that failure is final, counted across resumes;
        not part of the identity.
    source : str
        Where the spec came from (path or ``"<dict>"``).
    """

    name: str
    scenario: str
    controllers: tuple[str, ...]
    runs: int
    seed: int
    backend: str = "compiled"
    timeout: float = 300.0
    parameters: tuple[tuple[str, Distribution], ...] = ()
    noise_seeds: str = "per-run"
    faults: Faults = field(default_factory=Faults)
    source: str = "<dict>"
    description: str = ""
    regions: tuple[Region, ...] = ()
    max_attempts: int = DEFAULT_MAX_ATTEMPTS

    # -- derived -------------------------------------------------------------------------
    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of all parameters, declaration order."""
        return tuple(n for n, _ in self.parameters)

    @property
    def grid(self) -> tuple[tuple[str, Grid], ...]:
        """The grid parameters (declaration order)."""
        return tuple((n, d) for n, d in self.parameters if isinstance(d, Grid))

    @property
    def grid_size(self) -> int:
        """Number of grid points (1 without grid parameters)."""
        return math.prod(d.size for _, d in self.grid)

    def distribution(self, name: str) -> Distribution:
        """The distribution of parameter ``name``."""
        for n, d in self.parameters:
            if n == name:
                return d
        raise KeyError(name)

    def parameters_of(self, run: int) -> dict[str, Any]:
        """The parameters of run ``run`` (deterministic in ``(seed, run)``).

        Grid parameters take grid point ``run mod grid_size`` (last grid parameter varies
        fastest); random ones are drawn from :func:`~.distributions.run_rng`. With
        ``noise_seeds = "per-run"`` the result also carries ``noise.seed``.
        """
        if not 0 <= run:
            raise ValueError(f"run index must be >= 0 (got {run})")
        out: dict[str, Any] = {}
        grid = self.grid
        if grid:
            combos = itertools.product(*(d.points for _, d in grid))
            point = next(itertools.islice(combos, run % self.grid_size, None))
            gvals = dict(zip((n for n, _ in grid), point, strict=True))
        else:
            gvals = {}
        for n, d in self.parameters:
            out[n] = gvals[n] if n in gvals else d.sample(run_rng(self.seed, run, n))
        if self.noise_seeds == "per-run" and "noise.seed" not in out:
            out["noise.seed"] = run_seed(self.seed, run)
        return out

    def to_dict(self) -> dict:
        """JSON-able description (for meta and the identity hash)."""
        return {
            "name": self.name,
            "scenario": self.scenario,
            "controllers": list(self.controllers),
            "runs": self.runs,
            "seed": self.seed,
            "backend": self.backend,
            "timeout": self.timeout,
            "noise_seeds": self.noise_seeds,
            "parameters": {n: d.describe() for n, d in self.parameters},
            "faults": self.faults.describe(),
            "source": self.source,
            "regions": {r.name: r.describe() for r in self.regions},
            "max_attempts": self.max_attempts,
        }

    def identity(self) -> str:
        """Hash of everything that determines a run's result given its index.

        Excludes ``runs`` (more runs extend a campaign), ``timeout``, ``max_attempts``,
        ``source``, ``faults`` and ``regions``; ``backend`` is included (the two backends
        need not agree bit for bit). The campaign identity (:mod:`.identity`) adds the
        content of the scenario file and the code version.
        """
        d = self.to_dict()
        for k in ("runs", "timeout", "source", "faults", "regions", "max_attempts"):
            d.pop(k)
        return sha256_of(d)

    def with_overrides(self, *, runs: int | None = None, t_final: float | None = None,
                       backend: str | None = None, timeout: float | None = None,
                       max_attempts: int | None = None) -> CampaignSpec:
        """Return a copy with CLI overrides (``--runs``, ``--t-final``, ``--backend``,
        ``--timeout``, ``--max-attempts``)."""
        spec = self
        if max_attempts is not None:
            if isinstance(max_attempts, bool) or not isinstance(max_attempts, int) \
                    or max_attempts < 1:
                raise CampaignSpecError(f"--max-attempts must be an integer >= 1 "
                                        f"(got {max_attempts!r})")
            spec = replace(spec, max_attempts=int(max_attempts))
        if runs is not None:
            if runs < 1:
                raise CampaignSpecError(f"--runs must be >= 1 (got {runs})")
            spec = replace(spec, runs=int(runs))
        if t_final is not None:
            if not (t_final > 0 and math.isfinite(t_final)):
                raise CampaignSpecError(f"--t-final must be > 0 (got {t_final})")
            params = [(n, d) for n, d in spec.parameters if n != "t_final"]
            params.append(("t_final", Fixed(float(t_final))))
            spec = replace(spec, parameters=tuple(params))
        if backend is not None:
            if backend not in BACKENDS:
                raise CampaignSpecError(f"backend must be one of {BACKENDS} (got {backend!r})")
            spec = replace(spec, backend=backend)
        if timeout is not None:
            if not (timeout > 0 and math.isfinite(timeout)):
                raise CampaignSpecError(f"timeout must be > 0 (got {timeout})")
            spec = replace(spec, timeout=float(timeout))
        return spec


def _flatten_parameters(tree: dict, prefix: str, out: list) -> None:
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and "dist" not in value:
            if not value:
                raise CampaignSpecError(f"parameters.{name}: empty table")
            _flatten_parameters(value, name + ".", out)
        else:
            out.append((name, parse_distribution(value, f"parameters.{name}")))


def parse_spec(data: dict, source: str = "<dict>") -> CampaignSpec:
    """Validate a parsed TOML document and return the :class:`CampaignSpec`.

    Raises
    ------
    CampaignSpecError
        With a message naming the offending key.
    """
    from vfa.sim.scenarios.declared_schema import (
        FileSchemaError,  # pydantic: loaded when a spec is parsed
    )

    from .spec_schema import validate_spec_file

    where = source
    try:
        data = validate_spec_file(data)
    except FileSchemaError as exc:
        raise CampaignSpecError(f"{where}: {exc}") from None
    camp = data["campaign"]
    scenario = camp["scenario"]
    if not scenario:
        raise CampaignSpecError(f"{where}: campaign.scenario must name the base scenario")
    ctrls = camp["controllers"]
    if not ctrls:
        raise CampaignSpecError(f"{where}: campaign.controllers must be a non-empty list")
    for c in ctrls:
        if c not in CONTROLLERS:
            raise CampaignSpecError(
                f"{where}: campaign.controllers: unknown controller {c!r}; use {CONTROLLERS}"
            )
    if len(set(ctrls)) != len(ctrls):
        raise CampaignSpecError(f"{where}: campaign.controllers has duplicates")
    runs = camp["runs"]
    if runs < 1:
        raise CampaignSpecError(f"{where}: campaign.runs must be an integer >= 1 (got {runs!r})")
    seed = camp["seed"]
    if seed < 0:
        raise CampaignSpecError(
            f"{where}: campaign.seed must be a non-negative integer (got {seed!r})"
        )
    backend = camp.get("backend", "compiled")
    if backend not in BACKENDS:
        raise CampaignSpecError(f"{where}: campaign.backend must be one of {BACKENDS}")
    timeout = camp.get("timeout", 300.0)
    if not (timeout > 0 and math.isfinite(timeout)):
        raise CampaignSpecError(f"{where}: campaign.timeout must be a finite number > 0 [s]")
    max_attempts = camp.get("max_attempts", DEFAULT_MAX_ATTEMPTS)
    if max_attempts < 1:
        raise CampaignSpecError(
            f"{where}: campaign.max_attempts must be an integer >= 1 (got {max_attempts!r})"
        )
    noise = camp.get("noise_seeds", "per-run")
    if noise not in ("per-run", "fixed"):
        raise CampaignSpecError(f"{where}: campaign.noise_seeds must be 'per-run' or 'fixed'")

    params: list[tuple[str, Distribution]] = []
    _flatten_parameters(data.get("parameters", {}), "", params)
    if "t_final" in camp:
        if any(n == "t_final" for n, _ in params):
            raise CampaignSpecError(
                f"{where}: t_final given both in [campaign] and [parameters]"
            )
        params.append(("t_final", parse_distribution(camp["t_final"], "campaign.t_final")))
    for n, d in params:
        if n == "t_final" and isinstance(d, Fixed):
            v = d.value
            if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
                raise CampaignSpecError(f"{where}: t_final must be a number > 0 (got {v!r})")

    ft = {k: frozenset(v) for k, v in data.get("test_faults", {}).items()}
    faults = Faults(**{"raise_runs" if k == "raise" else k: v for k, v in ft.items()})
    regions = _parse_regions(data.get("regions", {}), [n for n, _ in params], list(ctrls),
                             where)
    name = camp.get("name", Path(source).stem if source != "<dict>" else "campaign")
    return CampaignSpec(
        name=str(name), scenario=scenario, controllers=tuple(ctrls), runs=runs, seed=seed,
        backend=backend, timeout=float(timeout), parameters=tuple(params),
        noise_seeds=noise, faults=faults, source=source,
        description=str(camp.get("description", "")), regions=regions,
        max_attempts=max_attempts,
    )


def _parse_regions(tab: dict, names: list[str], ctrls: list[str], where: str
                   ) -> tuple[Region, ...]:
    out = []
    for rname, r in tab.items():
        w = f"{where}: regions.{rname}"
        b = r.get("bounds")
        if not b:
            raise CampaignSpecError(f"{w}: bounds must map parameter names to [low, high]")
        bounds = []
        for n, lim in b.items():
            if n not in names:
                raise CampaignSpecError(f"{w}: bounds name an unknown parameter {n!r}")
            if len(lim) != 2 or not lim[0] <= lim[1]:
                raise CampaignSpecError(f"{w}: bounds.{n} must be [low, high] with low <= high")
            bounds.append((n, float(lim[0]), float(lim[1])))
        th = r.get("thesis", {})
        for c in th:
            if c not in CONTROLLERS:
                raise CampaignSpecError(f"{w}: thesis names an unknown controller {c!r}")
        out.append(Region(str(rname), tuple(bounds), tuple((str(k), v) for k, v in th.items()),
                          str(r.get("note", ""))))
    return tuple(out)


def resolve_spec_path(path: str | Path) -> Path:
    """Find a spec file: as given, else relative to the package's ``sim/`` folder.

    So ``campaigns/actuators.toml`` (the issue's spelling) and ``actuators`` both find
    ``sim/campaigns/actuators.toml``.

    Examples
    --------
    >>> resolve_spec_path("campaigns/actuators.toml").name
    'actuators.toml'
    """
    p = Path(path)
    if p.is_file():
        return p
    sim_dir = Path(__file__).resolve().parent.parent
    for cand in (sim_dir / p, sim_dir / "campaigns" / p, sim_dir / "campaigns" / f"{p}.toml"):
        if cand.is_file():
            return cand
    raise CampaignSpecError(
        f"campaign spec {str(path)!r} not found (looked as given and under {sim_dir})"
    )


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and validate a campaign spec TOML (see :func:`resolve_spec_path`)."""
    p = resolve_spec_path(path)
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise CampaignSpecError(f"{p}: invalid TOML: {exc}") from exc
    return parse_spec(data, source=str(p))
