"""Parameter distributions of a Monte Carlo campaign and their deterministic sampling.

A campaign parameter is either *random* (``uniform``, ``normal``, ``log-uniform``,
``choice``) or laid out on a *grid* (``grid``). Every random draw comes from its own
generator, keyed by ``(campaign seed, run index, parameter name)``:

.. math::

    \\text{rng}_{i,k} = \\text{PCG64}(\\text{SeedSequence}(s, \\text{spawn\\_key}=(i, h(k))))

where ``SeedSequence(s, spawn_key=(i,))`` is exactly ``SeedSequence(s).spawn(i + 1)[i]``
(numpy's spawn keyed by run index) and ``h`` is the CRC-32 of the parameter name. Run ``i``'s
parameters therefore depend on nothing but ``(s, i)`` and the spec - not on the number of
workers, the order of execution, the total number of runs or which other parameters exist.

Grid parameters form a Cartesian product (in declaration order, last varies fastest);
run ``i`` takes grid point ``i mod N_grid``.

Examples
--------
>>> d = Uniform(0.3, 2.5)
>>> x = d.sample(run_rng(7, 3, "actuator.zeta"))
>>> 0.3 <= x <= 2.5
True
>>> x == d.sample(run_rng(7, 3, "actuator.zeta"))
True
>>> Grid((1.0, 2.0, 4.0)).size
3
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import CampaignSpecError

__all__ = [
    "Choice",
    "Distribution",
    "Fixed",
    "Grid",
    "LogUniform",
    "Normal",
    "Seed",
    "Uniform",
    "name_key",
    "parse_distribution",
    "run_rng",
    "run_seed",
]


def name_key(name: str) -> int:
    """Stable 32-bit key of a parameter name (CRC-32), used in the spawn key.

    Examples
    --------
    >>> name_key("actuator.tau") == name_key("actuator.tau")
    True
    """
    return zlib.crc32(name.encode("utf-8")) & 0xFFFFFFFF


def run_rng(seed: int, run: int, name: str) -> np.random.Generator:
    """Generator for parameter ``name`` of run ``run`` in a campaign with seed ``seed``.

    Examples
    --------
    >>> a = run_rng(1, 0, "x").random()
    >>> b = run_rng(1, 0, "x").random()
    >>> a == b
    True
    """
    ss = np.random.SeedSequence(seed, spawn_key=(int(run), name_key(name)))
    return np.random.default_rng(ss)


def run_seed(seed: int, run: int, name: str = "noise.seed") -> int:
    """A non-negative 31-bit integer seed for run ``run`` (e.g. the measurement-noise seed).

    Examples
    --------
    >>> 0 <= run_seed(5, 2) < 2**31
    True
    """
    ss = np.random.SeedSequence(seed, spawn_key=(int(run), name_key(name)))
    return int(ss.generate_state(1, dtype=np.uint32)[0] >> 1)


def _number(d: dict, key: str, where: str, *, positive: bool = False) -> float:
    if key not in d:
        raise CampaignSpecError(f"{where}: missing '{key}'")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise CampaignSpecError(f"{where}: '{key}' must be a finite number (got {v!r})")
    if positive and v <= 0:
        raise CampaignSpecError(f"{where}: '{key}' must be > 0 (got {v!r})")
    return float(v)


def _check_keys(d: dict, allowed: set[str], where: str) -> None:
    extra = sorted(set(d) - allowed)
    if extra:
        raise CampaignSpecError(
            f"{where}: unknown key(s) {extra}; allowed: {sorted(allowed)}"
        )


class Distribution:
    """Base class: ``sample(rng)`` for random laws, ``points`` for grids."""

    kind: str = ""
    #: True when values are laid out on the grid (not drawn).
    is_grid: bool = False

    def sample(self, rng: np.random.Generator) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def describe(self) -> dict:  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def log_scale(self) -> bool:
        """Whether plots should bin this parameter logarithmically."""
        return False


@dataclass(frozen=True)
class Fixed(Distribution):
    """A constant override (a bare value in the spec)."""

    value: Any
    kind = "fixed"

    def sample(self, rng: np.random.Generator) -> Any:
        return self.value

    def describe(self) -> dict:
        return {"dist": "fixed", "value": self.value}


@dataclass(frozen=True)
class Seed(Distribution):
    """A fresh non-negative 31-bit integer per run (e.g. ``plant.seed``: a new random plant
    per run), from the parameter's own generator like every draw.

    Examples
    --------
    >>> s = Seed().sample(run_rng(7, 3, "plant.seed"))
    >>> isinstance(s, int), 0 <= s < 2**31
    (True, True)
    """

    kind = "seed"

    def sample(self, rng: np.random.Generator) -> int:
        return int(rng.integers(0, 2**31))

    def describe(self) -> dict:
        return {"dist": "seed"}


@dataclass(frozen=True)
class Uniform(Distribution):
    """Uniform on ``[low, high]``."""

    low: float
    high: float
    kind = "uniform"

    def sample(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))

    def describe(self) -> dict:
        return {"dist": "uniform", "low": self.low, "high": self.high}


@dataclass(frozen=True)
class LogUniform(Distribution):
    """Log-uniform on ``[low, high]`` (``log x`` uniform), ``0 < low < high``."""

    low: float
    high: float
    kind = "log-uniform"

    def sample(self, rng: np.random.Generator) -> float:
        return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))

    def describe(self) -> dict:
        return {"dist": "log-uniform", "low": self.low, "high": self.high}

    @property
    def log_scale(self) -> bool:
        return True


@dataclass(frozen=True)
class Normal(Distribution):
    """Normal ``N(mean, std^2)``, optionally truncated to ``[low, high]`` (inverse-CDF)."""

    mean: float
    std: float
    low: float | None = None
    high: float | None = None
    kind = "normal"

    def sample(self, rng: np.random.Generator) -> float:
        if self.low is None and self.high is None:
            return float(rng.normal(self.mean, self.std))
        from scipy.stats import norm

        a = -math.inf if self.low is None else (self.low - self.mean) / self.std
        b = math.inf if self.high is None else (self.high - self.mean) / self.std
        pa, pb = norm.cdf(a), norm.cdf(b)
        u = rng.uniform(pa, pb)
        x = self.mean + self.std * float(norm.ppf(u))
        lo = -math.inf if self.low is None else self.low
        hi = math.inf if self.high is None else self.high
        return float(min(max(x, lo), hi))

    def describe(self) -> dict:
        d: dict = {"dist": "normal", "mean": self.mean, "std": self.std}
        if self.low is not None:
            d["low"] = self.low
        if self.high is not None:
            d["high"] = self.high
        return d


@dataclass(frozen=True)
class Choice(Distribution):
    """One of ``values`` (any TOML values, e.g. command sequences), optional ``weights``."""

    values: tuple
    weights: tuple[float, ...] | None = None
    kind = "choice"

    def sample(self, rng: np.random.Generator) -> Any:
        if self.weights is None:
            k = int(rng.integers(len(self.values)))
        else:
            w = np.asarray(self.weights, dtype=float)
            k = int(rng.choice(len(self.values), p=w / w.sum()))
        return self.values[k]

    def describe(self) -> dict:
        d: dict = {"dist": "choice", "values": list(self.values)}
        if self.weights is not None:
            d["weights"] = list(self.weights)
        return d


@dataclass(frozen=True)
class Grid(Distribution):
    """Grid points (explicit ``values`` or ``low``/``high``/``num`` with linear/log scale)."""

    points: tuple
    log: bool = False
    kind = "grid"
    is_grid = True

    @property
    def size(self) -> int:
        """Number of grid points."""
        return len(self.points)

    def sample(self, rng: np.random.Generator) -> Any:  # pragma: no cover - not random
        raise TypeError("grid parameters are not sampled; use Campaign.parameters_of(run)")

    def describe(self) -> dict:
        return {"dist": "grid", "values": list(self.points)}

    @property
    def log_scale(self) -> bool:
        return self.log


def parse_distribution(value: Any, where: str) -> Distribution:
    """Parse one parameter entry of the spec (a table with ``dist`` or a bare value).

    Parameters
    ----------
    value : dict or scalar
        ``{dist = "uniform", low = .., high = ..}``, ``{dist = "normal", mean, std[, low,
        high]}``, ``{dist = "log-uniform", low, high}``, ``{dist = "choice", values[,
        weights]}``, ``{dist = "grid", values}`` or ``{dist = "grid", low, high, num[,
        scale = "linear" | "log"]}``, ``{dist = "seed"}`` (an integer seed per run); anything
        else is a fixed value.
    where : str
        Location for error messages, e.g. ``"parameters.actuator.zeta"``.

    Examples
    --------
    >>> parse_distribution({"dist": "log-uniform", "low": 0.3, "high": 3.0}, "p")
    LogUniform(low=0.3, high=3.0)
    >>> parse_distribution({"dist": "grid", "low": 1, "high": 4, "num": 3, "scale": "log"},
    ...                    "p").points
    (1.0, 2.0, 4.0)
    """
    if not isinstance(value, dict) or "dist" not in value:
        return Fixed(value)
    kind = value["dist"]
    if kind == "seed":
        _check_keys(value, {"dist"}, where)
        return Seed()
    if kind == "uniform":
        _check_keys(value, {"dist", "low", "high"}, where)
        lo, hi = _number(value, "low", where), _number(value, "high", where)
        if not lo < hi:
            raise CampaignSpecError(f"{where}: uniform needs low < high (got {lo}, {hi})")
        return Uniform(lo, hi)
    if kind in ("log-uniform", "loguniform", "log_uniform"):
        _check_keys(value, {"dist", "low", "high"}, where)
        lo = _number(value, "low", where, positive=True)
        hi = _number(value, "high", where, positive=True)
        if not lo < hi:
            raise CampaignSpecError(f"{where}: log-uniform needs 0 < low < high (got {lo}, {hi})")
        return LogUniform(lo, hi)
    if kind == "normal":
        _check_keys(value, {"dist", "mean", "std", "low", "high"}, where)
        mean = _number(value, "mean", where)
        std = _number(value, "std", where, positive=True)
        lo = _number(value, "low", where) if "low" in value else None
        hi = _number(value, "high", where) if "high" in value else None
        if lo is not None and hi is not None and not lo < hi:
            raise CampaignSpecError(f"{where}: normal truncation needs low < high")
        return Normal(mean, std, lo, hi)
    if kind == "choice":
        _check_keys(value, {"dist", "values", "weights"}, where)
        vals = value.get("values")
        if not isinstance(vals, list) or not vals:
            raise CampaignSpecError(f"{where}: choice needs a non-empty list 'values'")
        weights = value.get("weights")
        if weights is not None:
            if (not isinstance(weights, list) or len(weights) != len(vals)
                    or any(isinstance(w, bool) or not isinstance(w, int | float) or w < 0
                           for w in weights) or sum(weights) <= 0):
                raise CampaignSpecError(
                    f"{where}: choice 'weights' must be {len(vals)} non-negative numbers "
                    "with a positive sum"
                )
            weights = tuple(float(w) for w in weights)
        return Choice(tuple(vals), weights)
    if kind == "grid":
        if "values" in value:
            _check_keys(value, {"dist", "values"}, where)
            vals = value["values"]
            if not isinstance(vals, list) or not vals:
                raise CampaignSpecError(f"{where}: grid needs a non-empty list 'values'")
            return Grid(tuple(vals))
        _check_keys(value, {"dist", "low", "high", "num", "scale"}, where)
        lo, hi = _number(value, "low", where), _number(value, "high", where)
        num = value.get("num")
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise CampaignSpecError(f"{where}: grid 'num' must be an integer >= 1 (got {num!r})")
        scale = value.get("scale", "linear")
        if scale not in ("linear", "log"):
            raise CampaignSpecError(f"{where}: grid 'scale' must be 'linear' or 'log'")
        if num > 1 and not lo < hi:
            raise CampaignSpecError(f"{where}: grid needs low < high (got {lo}, {hi})")
        if scale == "log":
            if lo <= 0:
                raise CampaignSpecError(f"{where}: log grid needs low > 0 (got {lo})")
            pts = np.geomspace(lo, hi, num)
        else:
            pts = np.linspace(lo, hi, num)
        return Grid(tuple(float(round(p, 12)) for p in pts), log=scale == "log")
    raise CampaignSpecError(
        f"{where}: unknown dist {kind!r}; use uniform, normal, log-uniform, choice, grid "
        "or seed"
    )
