"""Output selection for a large plant: measurements that meet Assumptions 4.1-4.4
(thesis 4.3.2: "using sensitivity analysis on the reduced model ... we determined the 12
independent outputs that yields CB full rank").

:class:`SensorModel` is a reduced (or any) model with *candidate* measurements
``y_c = C_c x + D_c u`` (rates and accelerations at several points) and tracked outputs
``z = C_z x + D_z u``. A candidate with a direct term (``D_c`` row not ~0: an accelerometer,
or any output of a residualized model) is **integrated** ("after integrating non-strictly
proper outputs, we obtained a strictly proper LTI model"): its measurement is
``w_i = int y_i dt`` (state ``w_i' = C_i x + D_i u``), whose Markov parameter is ``D_i``;
a strictly proper candidate keeps ``y_i`` and contributes ``C_i B``. :func:`design_plant`
builds the augmented plant (4.5) of a selection (integral errors of ``z`` last).

:func:`select_outputs` is the sensitivity analysis: the row of ``C_p B_p`` of every
candidate is its sensitivity to the inputs; the rows are compared by direction (each row
normalized, so units do not matter) and added greedily, starting from ``required``, the one
that most increases ``sigma_min`` of the selection's normalized ``C_p B_p`` first, until
the rank is ``m`` and at least ``min_outputs`` are chosen. Candidates with no input
sensitivity (e.g. the symmetric outputs of a symmetric aircraft under antisymmetric inputs)
are skipped, so is one that repeats a chosen measurement (the yaw rate at a tail of a flat
wing is the root's), and one whose integrator would be uncontrollable: an integrator
is controllable at ``s = 0`` only while the DC gains of all integrators (integrated
candidates and the integral errors ``w_z``) are independent, so with ``m`` inputs and ``d``
tracked outputs at most ``m - d`` candidates can be integrated (none for the thesis'
``m = d = 2``: its 12 integrated outputs violate Assumption 4.1, see
``sim/flex/README.md``). The result is then checked: Assumption 4.4
``rank(C_p B_p) = m``, 4.2 stable transmission zeros of ``{A_p, B_p, C_p}``, 4.3 no
transmission zero at the origin of ``{A, B, C_z, D_z}``, 4.1 controllability and
observability of the augmented plant (:func:`check_rd1_assumptions`). A violation raises
:class:`~.errors.AssumptionError` naming it, e.g. ``Assumption 4.4 violated: rank(CpBp) =
1 < m = 2``.

Examples
--------
>>> import numpy as np
>>> A = np.diag([-1.0, -2.0, -3.0]); B = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
>>> sm = SensorModel(A, B, C=np.eye(3)[:2], D=np.zeros((2, 2)), names=("y1", "y2"),
...                  Cz=np.eye(3)[[0, 2]], Dz=np.zeros((2, 2)), z_names=("z1", "z2"))
>>> select_outputs(sm, min_outputs=2).names
('y1', 'y2')
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from vfa.controller.design.assumptions import (
    check_markov_rank,
    check_minimum_phase,
    check_no_zero_at_origin,
    check_rd1_assumptions,
)
from vfa.controller.design.system_invariants import transmission_zeros
from vfa.controller.errors import AssumptionError
from vfa.controller.plants.plant import Plant, augment_integral_error, to_jsonable
from vfa.controller.reduction.balanced import LinearSystem, minimal

__all__ = ["SensorModel", "OutputSelection", "design_plant", "sensitivities", "select_outputs",
           "D_RTOL"]

#: A candidate's direct term counts as nonzero above this fraction of the largest one.
D_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class SensorModel:
    """Plant ``(A, B)`` with candidate measurements ``(C, D, names)`` and tracked outputs
    ``(Cz, Dz, z_names)``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    names: tuple[str, ...]
    Cz: np.ndarray
    Dz: np.ndarray
    z_names: tuple[str, ...]
    input_names: tuple[str, ...] | None = None

    def row(self, name: str) -> int:
        if name not in self.names:
            raise ValueError(f"unknown candidate output {name!r}; candidates: "
                             f"{', '.join(self.names)}")
        return self.names.index(name)

    def integrated(self, name: str) -> bool:
        """True when candidate ``name`` has a direct term (it is measured integrated)."""
        scale = max(np.abs(self.D).max(), np.abs(self.C @ self.B).max(), 1e-300)
        return bool(np.abs(self.D[self.row(name)]).max() > D_RTOL * scale)

    def markov_row(self, name: str) -> np.ndarray:
        """The candidate's row of ``C_p B_p``: ``D_i`` if integrated, else ``C_i B``."""
        i = self.row(name)
        return self.D[i] if self.integrated(name) else self.C[i] @ self.B


def design_plant(sm: SensorModel, names: Sequence[str]) -> Plant:
    """The augmented plant (4.5) of the selection ``names`` (module docstring): states
    ``[x; w_<integrated>; w_<z>]``, outputs ``[y_<strict> | w_<integrated>; w_<z>]``."""
    n = sm.A.shape[0]
    integ = [s for s in names if sm.integrated(s)]
    strict = [s for s in names if not sm.integrated(s)]
    k = len(integ)
    rows_i = [sm.row(s) for s in integ]
    Ap = np.block([[sm.A, np.zeros((n, k))], [sm.C[rows_i], np.zeros((k, k))]])
    Bp = np.vstack([sm.B, sm.D[rows_i]])
    Cp = np.vstack([np.hstack([sm.C[[sm.row(s) for s in strict]], np.zeros((len(strict), k))]),
                    np.hstack([np.zeros((k, n)), np.eye(k)])])
    Cpz = np.hstack([sm.Cz, np.zeros((len(sm.z_names), k))])
    xs = tuple(f"x{i}" for i in range(n)) + tuple(f"w_{s}" for s in integ)
    ys = tuple(strict) + tuple(f"w_{s}" for s in integ)
    return augment_integral_error(
        Ap, Bp, Cp, Cpz, sm.Dz, state_names=xs + tuple(f"w_{z}" for z in sm.z_names),
        output_names=ys + tuple(f"w_{z}" for z in sm.z_names),
        input_names=sm.input_names, name=f"design plant, outputs {', '.join(names)}")


def sensitivities(sm: SensorModel) -> dict[str, dict]:
    """Every candidate's Markov row, its norm and whether it is integrated."""
    return {s: {"markov_row": sm.markov_row(s), "norm": float(np.linalg.norm(sm.markov_row(s))),
                "integrated": sm.integrated(s)} for s in sm.names}


def _sigma_min_normalized(rows: list[np.ndarray], m: int) -> float:
    R = np.array([r / np.linalg.norm(r) for r in rows if np.linalg.norm(r) > 0])
    if R.shape[0] < m:
        return 0.0
    return float(np.linalg.svd(R, compute_uv=False)[m - 1])


@dataclass(frozen=True, eq=False)
class OutputSelection:
    """A selection and its evidence.

    Attributes
    ----------
    names : tuple of str
        Selected candidates, in the order chosen.
    plant : Plant
        The augmented design plant (4.5).
    cb_singular_values : ndarray
        Of ``C_p B_p`` (unnormalized).
    zeros : ndarray
        Transmission zeros of ``{A_p, B_p, C_p}``.
    history : list of dict
        Per greedy step: the candidate added and ``sigma_min`` of the normalized ``C_p B_p``.
    checks : list of str
        The assumption checks passed.
    """

    names: tuple[str, ...]
    plant: Plant
    cb_singular_values: np.ndarray
    zeros: np.ndarray
    history: list = field(default_factory=list)
    checks: list = field(default_factory=list)

    def summary(self) -> dict:
        """JSON-ready record."""
        return to_jsonable({
            "outputs": list(self.names), "integrated": [s for s in self.plant.output_names
                                                        if s.startswith("w_")],
            "n": self.plant.n, "p": self.plant.p, "m": self.plant.m,
            "cb_singular_values": self.cb_singular_values,
            "zeros": [[z.real, z.imag] for z in self.zeros], "history": self.history,
            "checks": self.checks})


def _controllable_at_zero(sm: SensorModel, names) -> bool:
    """PBH at ``s = 0`` of the augmented plant: the integrators (integrated candidates and
    the integral errors ``w_z``) are controllable only while their DC gains from the ``m``
    inputs are independent, i.e. at most ``m`` of them in all."""
    P = design_plant(sm, list(names))
    M = np.hstack([P.A, P.B])
    sv = np.linalg.svd(M, compute_uv=False)
    return bool(sv[-1] > 1e-9 * sv[0]) if M.shape[0] <= M.shape[1] else False


def _independent(sm: SensorModel, names) -> bool:
    """The selection's measured outputs are linearly independent (rank C_p = p_p)."""
    P = design_plant(sm, list(names))
    return int(np.linalg.matrix_rank(P.C, tol=1e-9 * np.abs(P.C).max())) == P.p


def _greedy(sm: SensorModel, required, candidates, m: int, min_outputs: int) -> tuple:
    chosen, history = list(required), []
    scale = max(np.linalg.norm(sm.markov_row(c)) for c in candidates)
    pool = [c for c in candidates if c not in chosen
            and np.linalg.norm(sm.markov_row(c)) > 1e-6 * scale]
    while pool and (len(chosen) < min_outputs
                    or _sigma_min_normalized([sm.markov_row(s) for s in chosen], m) == 0.0):
        scores = [(_sigma_min_normalized([sm.markov_row(s) for s in chosen + [c]], m),
                   np.linalg.norm(sm.markov_row(c)), c) for c in pool
                  if _independent(sm, chosen + [c]) and _controllable_at_zero(sm, chosen + [c])]
        pool = [c for *_, c in scores]
        if not scores:
            break
        best = max(scores, key=lambda t: (t[0], t[1]))
        chosen.append(best[2])
        pool.remove(best[2])
        history.append({"added": best[2], "sigma_min_normalized": best[0]})
    return chosen, history


def _checks(sm: SensorModel, P: Plant, names) -> list[str]:
    d = len(sm.z_names)
    Ap, Bp, Cp = P.A[:-d, :-d], P.B[:-d], P.C[:-d, :-d]
    out = [check_markov_rank(Ap, Bp, Cp, 1, assumption="4.4", what="CpBp").detail,
           check_minimum_phase(Ap, Bp, Cp, assumption="4.2", what="{Ap, Bp, Cp}").detail]
    zmin = minimal(LinearSystem(sm.A, sm.B, sm.Cz, sm.Dz))
    out.append(check_no_zero_at_origin(zmin.A, zmin.B, zmin.C, zmin.D, assumption="4.3",
                                       what="{A, B, Cz, Dz} (minimal part)").detail)
    out += [c.detail for c in check_rd1_assumptions(P).checks]
    return out


def select_outputs(sm: SensorModel, candidates: Sequence[str] | None = None,
                   required: Sequence[str] = (), min_outputs: int = 0) -> OutputSelection:
    """The sensitivity analysis of the module docstring.

    Parameters
    ----------
    sm : SensorModel
    candidates : sequence of str, optional
        Candidates to choose from (default: all of ``sm.names``).
    required : sequence of str
        Always selected, first (e.g. the thesis' 12 outputs; the search then only checks).
    min_outputs : int
        Keep adding (best first) until at least this many are chosen.

    Raises
    ------
    AssumptionError
        A violated assumption of the final selection (4.1-4.4), named.
    """
    m = sm.B.shape[1]
    candidates = tuple(sm.names if candidates is None else candidates)
    for s in (*candidates, *required):
        sm.row(s)
    chosen, history = _greedy(sm, required, candidates, m, min_outputs)
    rows = np.array([sm.markov_row(s) for s in chosen]) if chosen else np.zeros((0, m))
    rank = int(np.linalg.matrix_rank(rows)) if chosen else 0
    if rank < m:
        raise AssumptionError("4.4", f"rank(CpBp) = {rank} < m = {m} with every candidate "
                              f"({', '.join(chosen) or 'none'})", rank)
    if not _controllable_at_zero(sm, chosen):
        k = sum(sm.integrated(c) for c in chosen) + len(sm.z_names)
        raise AssumptionError("4.1", f"{k} integrators (integrated outputs "
                              f"{[c for c in chosen if sm.integrated(c)]} and the integral "
                              f"errors of {list(sm.z_names)}) with m = {m} inputs: their DC "
                              "gains are dependent, the augmented plant is uncontrollable at "
                              "s = 0", k)
    P = design_plant(sm, chosen)
    d = len(sm.z_names)
    Ap, Bp, Cp = P.A[:-d, :-d], P.B[:-d], P.C[:-d, :-d]
    checks = _checks(sm, P, chosen)
    return OutputSelection(names=tuple(chosen), plant=P,
                           cb_singular_values=np.linalg.svd(Cp @ Bp, compute_uv=False),
                           zeros=transmission_zeros(Ap, Bp, Cp), history=history,
                           checks=checks)
