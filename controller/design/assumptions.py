"""Assumption checks of the design procedure (Assumptions 4.1-4.6; generic helpers for 5.x-7.x).

The measurements they use (numbers, never raising) are in
:mod:`vfa.controller.design.system_invariants` (transmission zeros, Definition 3.4; input
relative degrees and ``rank(C A^(r-1) B)``, Definition 3.5) and
:mod:`vfa.controller.design.pbh` (PBH tests).

Checks (raise :class:`~vfa.controller.errors.AssumptionError` naming the assumption,
``assumption=`` is settable so D2 reuses them for 5.x/6.x/7.x):

- :func:`check_controllable`, :func:`check_observable` (4.1)
- :func:`check_minimum_phase` (4.2), :func:`check_no_zero_at_origin` (4.3)
- :func:`check_markov_rank` (4.4, e.g. ``rank(CB) = m``), :func:`check_uniform_relative_degree`
- :func:`check_dimensions`, :func:`check_lambda_bound` (4.5), :func:`check_theta_bound` (4.6)
- :func:`check_rd1_assumptions` - Step 4.1 on a :class:`~vfa.controller.plants.plant.Plant`

Examples
--------
>>> import numpy as np
>>> from vfa.controller.design.assumptions import check_markov_rank
>>> B = np.array([[1.0, 2.0], [0.0, 0.0], [0.0, 0.0]]); C = np.eye(3)[:2]
>>> try:
...     check_markov_rank(np.zeros((3, 3)), np.array([[1.0, 2.0], [2.0, 4.0], [0, 0]]), C)
... except ValueError as e:
...     print(e)
Assumption 4.4 violated: rank(CB) = 1 < m = 2
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vfa.controller.design.pbh import pbh_margins
from vfa.controller.design.system_invariants import (
    RANK_RTOL,
    STABILITY_TOL,
    input_relative_degree,
    markov_rank,
    transmission_zeros,
)
from vfa.controller.errors import AssumptionError
from vfa.controller.plants.plant import Plant, to_jsonable

__all__ = [
    "AssumptionCheck",
    "AssumptionReport",
    "check_controllable",
    "check_observable",
    "check_minimum_phase",
    "check_no_zero_at_origin",
    "check_markov_rank",
    "check_uniform_relative_degree",
    "check_dimensions",
    "check_lambda_bound",
    "check_theta_bound",
    "check_rd1_assumptions",
]

# --------------------------------------------------------------------------------------
# Checks
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AssumptionCheck:
    """Outcome of one check: ``holds`` and what was measured."""

    assumption: str
    holds: bool
    detail: str
    value: float | None = None

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return to_jsonable(self.__dict__)


@dataclass(frozen=True)
class AssumptionReport:
    """All checks of a step (e.g. Step 4.1); ``ok`` when all hold."""

    checks: tuple[AssumptionCheck, ...]

    @property
    def ok(self) -> bool:
        """True when every check holds."""
        return all(c.holds for c in self.checks)

    def raise_first(self) -> None:
        """Raise :class:`AssumptionError` for the first failed check (if any)."""
        for c in self.checks:
            if not c.holds:
                raise AssumptionError(c.assumption, c.detail, c.value)

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {"ok": self.ok, "checks": [c.to_dict() for c in self.checks]}


def _fmt(z) -> str:
    z = complex(z)
    return f"{z.real:.4g}" if abs(z.imag) < 1e-12 else f"{z.real:.4g}{z.imag:+.4g}j"


def check_controllable(A, B, assumption: str = "4.1", what: str = "(A, B)") -> AssumptionCheck:
    """Controllability by the PBH test; raises :class:`AssumptionError` if violated.

    Examples
    --------
    >>> check_controllable(np.diag([-1.0, -2.0]), np.array([[1.0], [1.0]])).holds
    True
    """
    return _pbh_check(A, B, assumption, what, "controllable")


def check_observable(A, C, assumption: str = "4.1", what: str = "(A, C)") -> AssumptionCheck:
    """Observability by the PBH test; raises :class:`AssumptionError` if violated."""
    return _pbh_check(np.asarray(A).T, np.asarray(C).T, assumption, what, "observable")


def _pbh_check(A, B, assumption: str, what: str, word: str) -> AssumptionCheck:
    """PBH test of ``(A, B)``: ``word`` controllable (or, on ``(A^T, C^T)``, observable)."""
    pbh = pbh_margins(A, B)
    worst = min((s for _, s in pbh), default=1.0)
    bad = [lam for lam, s in pbh if s <= RANK_RTOL]
    if bad:
        raise AssumptionError(
            assumption,
            f"{what} is not {word}: un{word} mode(s) {', '.join(map(_fmt, bad))}",
            worst,
        )
    return AssumptionCheck(assumption, True, f"{what} {word} (PBH margin {worst:.3g})", worst)


def check_minimum_phase(
    A, B, C, D=None, assumption: str = "4.2", what: str = "{A, B, C}", margin: float = 0.0
) -> AssumptionCheck:
    """All transmission zeros have real part < ``-margin`` (stable transmission zeros).

    Examples
    --------
    >>> A = np.diag([-1.0, -2.0]); B = np.array([[1.0], [1.0]])
    >>> try:
    ...     check_minimum_phase(A, B, np.array([[-2.0, 3.0]]))  # zero at +1
    ... except ValueError as e:
    ...     print(str(e)[:56])
    Assumption 4.2 violated: {A, B, C} has unstable transmis
    """
    z = transmission_zeros(A, B, C, D)
    scale = max(1.0, np.linalg.norm(np.asarray(A, dtype=float), 2))
    bad = [zi for zi in z if zi.real >= -margin - STABILITY_TOL * scale]
    mu = float(max(z.real)) if z.size else -np.inf
    if bad:
        raise AssumptionError(
            assumption,
            f"{what} has unstable transmission zero(s) {', '.join(map(_fmt, bad))}",
            mu,
        )
    txt = ", ".join(map(_fmt, z)) if z.size else "none"
    return AssumptionCheck(assumption, True, f"{what} transmission zeros: {txt}", mu)


def check_no_zero_at_origin(A, B, C, D=None, assumption: str = "4.3",
                            what: str = "{Ap, Bp, Cpz, Dpz}") -> AssumptionCheck:
    """No transmission zero at ``s = 0`` (Assumption 4.3)."""
    z = transmission_zeros(A, B, C, D)
    scale = max(1.0, np.linalg.norm(np.asarray(A, dtype=float), 2))
    near = [zi for zi in z if abs(zi) <= 1e-8 * scale]
    if near:
        raise AssumptionError(assumption, f"{what} has a transmission zero at the origin", 0.0)
    dist = float(min(abs(z))) if z.size else np.inf
    return AssumptionCheck(assumption, True, f"{what}: no transmission zero at 0", dist)


def check_markov_rank(A, B, C, r: int = 1, assumption: str = "4.4",
                      what: str | None = None) -> AssumptionCheck:
    """``rank(C A^(r-1) B) = m`` (Assumption 4.4 for ``r = 1``: ``rank(CB) = m``).

    Examples
    --------
    >>> check_markov_rank(np.zeros((2, 2)), np.eye(2), np.eye(2)).holds
    True
    """
    m = np.asarray(B).shape[1]
    rk = markov_rank(A, B, C, r)
    name = what or ("CB" if r == 1 else ("CAB" if r == 2 else f"CA^{r - 1}B"))
    if rk < m:
        raise AssumptionError(assumption, f"rank({name}) = {rk} < m = {m}", rk)
    return AssumptionCheck(assumption, True, f"rank({name}) = {rk} = m", rk)


def check_uniform_relative_degree(A, B, C, r: int, assumption: str = "4.4",
                                  what: str = "{A, B, C}") -> AssumptionCheck:
    """Uniform input relative degree ``r`` (Definition 3.5 b)) incl. the rank condition.

    Examples
    --------
    >>> A = np.array([[0.0, 1.0], [0.0, 0.0]]); C = np.array([[1.0, 0.0]])
    >>> try:
    ...     check_uniform_relative_degree(A, np.array([[0.0], [1.0]]), C, 1)
    ... except ValueError as e:
    ...     print(e)
    Assumption 4.4 violated: {A, B, C} has input relative degree (2,), not uniform 1
    """
    rd = input_relative_degree(A, B, C)
    if any(rj != r for rj in rd):
        raise AssumptionError(assumption, f"{what} has input relative degree {rd}, not uniform {r}",
                              float(max(rd)))
    check_markov_rank(A, B, C, r, assumption)
    return AssumptionCheck(assumption, True, f"{what} has uniform relative degree {r}", r)


def check_dimensions(n: int, m: int, p: int, d: int | None = None, assumption: str = "4.1",
                     require_nonsquare: bool = False) -> AssumptionCheck:
    """Dimension conditions of Section 4.1: ``n > p >= m`` (``p > m`` if
    ``require_nonsquare``), and ``m >= d`` when the tracking dimension ``d`` is given."""
    if p < m:
        raise AssumptionError(assumption, f"p = {p} outputs < m = {m} inputs (need p >= m)")
    if n <= p:
        raise AssumptionError(assumption, f"n = {n} states <= p = {p} outputs (need n > p)")
    if require_nonsquare and p == m:
        raise AssumptionError(assumption, f"p = m = {p}: plant is square, need p > m")
    if d is not None and not (m >= d):
        raise AssumptionError(assumption, f"m = {m} < d = {d} tracked outputs (need m >= d)")
    return AssumptionCheck(assumption, True, f"n = {n}, m = {m}, p = {p}" +
                           ("" if d is None else f", d = {d}"))


def check_lambda_bound(Lambda, Lambda_max: float | None = None,
                       assumption: str = "4.5") -> AssumptionCheck:
    """Lambda* diagonal, full rank and ``||Lambda*|| < Lambda_max`` (Assumption 4.5)."""
    L = np.atleast_2d(np.asarray(Lambda, dtype=float))
    if np.linalg.norm(L - np.diag(np.diag(L))) > 0:
        raise AssumptionError(assumption, "Lambda* is not diagonal")
    if np.any(np.diag(L) == 0):
        raise AssumptionError(assumption, "Lambda* is singular")
    nrm = float(np.linalg.norm(L, 2))
    if Lambda_max is not None and not nrm < Lambda_max:
        raise AssumptionError(assumption, f"||Lambda*|| = {nrm:.4g} >= Lambda_max = {Lambda_max}",
                              nrm)
    return AssumptionCheck(assumption, True, f"||Lambda*|| = {nrm:.4g}", nrm)


def check_theta_bound(Theta, Theta_max: float | None = None,
                      assumption: str = "4.6") -> AssumptionCheck:
    """``||Theta*|| < Theta_max`` (Assumption 4.6; Phi(x) = x assumed, l_phi = 1)."""
    nrm = float(np.linalg.norm(np.atleast_2d(np.asarray(Theta, dtype=float)), 2))
    if Theta_max is not None and not nrm < Theta_max:
        raise AssumptionError(assumption, f"||Theta*|| = {nrm:.4g} >= Theta_max = {Theta_max}",
                              nrm)
    return AssumptionCheck(assumption, True, f"||Theta*|| = {nrm:.4g}", nrm)


def check_rd1_assumptions(plant: Plant, Lambda_max: float | None = None,
                          Theta_max: float | None = None,
                          uncertainty: bool = False) -> AssumptionReport:
    """Step 4.1 on the augmented plant {A, B, C} of (4.5): Assumptions 4.1, 4.2, 4.4 and
    the dimension conditions; 4.5/4.6 on the true Lambda*/Theta* only when
    ``uncertainty`` is set and they are given. Raises on the first violation.

    On the augmented plant, Assumption 4.3 (no zero at the origin of
    {Ap, Bp, Cpz, Dpz}) is equivalent to controllability of the integral state and is
    reported as part of 4.1/4.3.

    Examples
    --------
    >>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
    >>> check_rd1_assumptions(thesis_plant_4_43()).ok
    True
    """
    A, B, C = plant.A, plant.B, plant.C
    checks = [
        check_dimensions(plant.n, plant.m, plant.p, assumption="4.1"),
        check_controllable(A, B, assumption="4.1/4.3"),
        check_observable(A, C, assumption="4.1"),
        check_minimum_phase(A, B, C, assumption="4.2"),
        check_markov_rank(A, B, C, 1, assumption="4.4"),
    ]
    if uncertainty and plant.Lambda is not None:
        checks.append(check_lambda_bound(plant.Lambda, Lambda_max))
    if uncertainty and plant.Theta is not None:
        checks.append(check_theta_bound(plant.Theta, Theta_max))
    return AssumptionReport(tuple(checks))
