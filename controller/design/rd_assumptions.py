"""Assumptions of the relative-degree-``r`` design (Steps 5.1 / 6.1 and chapter 7).

Uniform relative degree ``r`` of :math:`\\{A, B_r, C\\}` (Assumption 5.3 / 6.3 / 7.3),
minimality (5.1 / 6.1 / 7.1), stable transmission zeros (5.2 / 6.2 / 7.2), the dimension
condition ``n - n_z - r m >= p - m`` (Assumption 5.2 / 6.8) and ``B1`` in
``span{B_r, ..., A^(r-1) B_r}`` (Assumption 5.4 / 6.4 / 7.4), each reported under the label
the thesis gives it for that ``r`` (:data:`ASSUMPTION_LABELS`, chapter-7 labels for
``r >= 4``).

Examples
--------
>>> assumption_labels(3)
('6.1', '6.2', '6.3', '6.8')
"""

from __future__ import annotations

import numpy as np
from vfa.controller.design.assumptions import (
    AssumptionCheck,
    AssumptionReport,
    check_controllable,
    check_dimensions,
    check_minimum_phase,
    check_observable,
    check_uniform_relative_degree,
)
from vfa.controller.design.system_invariants import numerical_rank, transmission_zeros
from vfa.controller.errors import AssumptionError
from vfa.controller.plants.plant import Plant

__all__ = ["ASSUMPTION_LABELS", "assumption_labels", "check_rd_assumptions"]

#: Thesis assumption labels per relative degree: (minimal, zeros, relative degree, dims).
ASSUMPTION_LABELS: dict[int, tuple[str, str, str, str]] = {
    2: ("5.1", "5.2", "5.3", "5.2"),
    3: ("6.1", "6.2", "6.3", "6.8"),
}


def assumption_labels(r: int) -> tuple[str, str, str, str]:
    """Labels (minimal, zeros, relative degree, dimensions) of the assumptions for ``r``."""
    return ASSUMPTION_LABELS.get(r, ("7.1", "7.2", "7.3", "7.3 (n - n_z - r m >= p - m)"))


def check_rd_assumptions(plant: Plant, r: int) -> AssumptionReport:
    """Step 5.1 / 6.1 / (7.x): uniform relative degree ``r`` of {A, B_r, C} (incl.
    ``rank(C A^(r-1) B_r) = m``), minimality, stable transmission zeros, the dimension
    condition ``n - n_z - r m >= p - m`` (Assumption 5.2 / 6.8) and, when ``plant.B1`` is
    given, that ``B1`` lies in ``span{B_r, ..., A^(r-1) B_r}`` (Assumption 5.4 / 6.4 / 7.4).
    Raises :class:`AssumptionError` naming the first violated assumption.

    Examples
    --------
    >>> from vfa.controller.plants.vfa_plant import corrected_5_31
    >>> check_rd_assumptions(corrected_5_31(), 2).ok
    True
    """
    lab_min, lab_z, lab_rd, lab_dim = assumption_labels(r)
    A, B, C = plant.A, plant.B, plant.C
    n, m, p = plant.n, plant.m, plant.p
    checks = [check_dimensions(n, m, p, assumption=lab_dim)]
    checks.append(check_uniform_relative_degree(A, B, C, r, assumption=lab_rd,
                                                what="{A, B_r, C}"))
    checks.append(check_controllable(A, B, assumption=lab_min, what="(A, B_r)"))
    checks.append(check_observable(A, C, assumption=lab_min, what="(A, C)"))
    checks.append(check_minimum_phase(A, B, C, assumption=lab_z, what="{A, B_r, C}"))
    nz = transmission_zeros(A, B, C).size
    if n - nz - r * m < p - m:
        raise AssumptionError(lab_dim, f"n - n_z - r m = {n} - {nz} - {r * m} < p - m = {p - m}"
                              " (no room for the pseudo-inputs)")
    checks.append(AssumptionCheck(lab_dim, True, f"n - n_z - r m = {n - nz - r * m} >= p - m"))
    if plant.B1 is not None and r > 1:
        lab4 = {2: "5.4", 3: "6.4"}.get(r, "7.4")
        K = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(r)])
        rk, rk1 = numerical_rank(K), numerical_rank(np.hstack([K, plant.B1]))
        if rk1 > rk:
            raise AssumptionError(lab4, f"B1 is not spanned by B_r, ..., A^{r - 1} B_r "
                                  f"(rank {rk} -> {rk1})")
        checks.append(AssumptionCheck(lab4, True, "B1 in span{B_r, ..., A^(r-1) B_r}"))
    return AssumptionReport(tuple(checks))
