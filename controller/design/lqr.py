"""Baseline LQR state feedback (Step 4.3) and an LTR observer.

:func:`lqr_gain` solves :math:`A^T X + X A - X B R^{-1} B^T X + Q = 0`,
:math:`K = R^{-1} B^T X` (so :math:`A - BK` is Hurwitz, control :math:`u = -K x`).
:func:`design_lqr` wraps it for a :class:`~vfa.controller.plants.plant.Plant` and returns a
frozen :class:`LQRDesign` record with the input-loop margins of :math:`L_u^* = K (sI-A)^{-1} B`.

Weights follow the CLI convention: ``Q`` and ``R`` are scalars (times identity),
1-D arrays (the diagonal) or full matrices.

Examples
--------
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
>>> d = design_lqr(thesis_plant_4_43(), Q=[1, 1, 0.01, 0.01, 0.01], R=10)
>>> d.K.round(4).tolist()  # (4.45): [-0.9154, 0.2534, 0.1382, 0.5614, -0.0316]
[[-0.9157, 0.2534, 0.1382, 0.5616, -0.0316]]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from vfa.controller.design.options import reject_unused
from vfa.controller.design.riccati import care
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant import Plant, as_matrix, to_jsonable

__all__ = ["weight_matrix", "lqr_gain", "kalman_gain", "LQRDesign", "design_lqr", "ltr_observer"]


def weight_matrix(W: Any, size: int, name: str = "W") -> np.ndarray:
    """Scalar -> ``W I``; 1-D -> ``diag(W)``; 2-D -> as is (symmetrised). Checks size.

    Examples
    --------
    >>> weight_matrix(2.0, 2).tolist()
    [[2.0, 0.0], [0.0, 2.0]]
    """
    w = np.asarray(W, dtype=float)
    if w.ndim == 0:
        M = float(w) * np.eye(size)
    elif w.ndim == 1:
        if w.size != size:
            raise DesignError(f"weight {name} has {w.size} diagonal entries, expected {size}")
        M = np.diag(w)
    else:
        M = as_matrix(w, name, (size, size))
        M = 0.5 * (M + M.T)
    if not np.all(np.isfinite(M)):
        raise DesignError(f"weight {name} has non-finite entries")
    return M


def lqr_gain(A, B, Q, R) -> tuple[np.ndarray, np.ndarray]:
    """LQR gain ``K`` and Riccati solution ``X`` (continuous time).

    Raises :class:`DesignError` when no stabilising solution exists (e.g. (A, B) not
    stabilisable or (A, Q) with an unobservable mode on the imaginary axis).

    Examples
    --------
    >>> K, X = lqr_gain([[0.0]], [[1.0]], 1.0, 1.0)
    >>> round(float(K[0, 0]), 12)
    1.0
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n, m = B.shape
    Qm = weight_matrix(Q, n, "Q")
    Rm = weight_matrix(R, m, "R")
    if np.min(np.linalg.eigvalsh(Rm)) <= 0:
        raise DesignError("LQR weight R must be positive definite")
    if np.min(np.linalg.eigvalsh(Qm)) < -1e-12 * max(1.0, np.linalg.norm(Qm)):
        raise DesignError("LQR weight Q must be positive semidefinite")
    try:
        X = care(A, B, Qm, Rm)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"LQR Riccati equation has no stabilising solution: {exc}") from None
    K = np.linalg.solve(Rm, B.T @ X)
    eig = np.linalg.eigvals(A - B @ K)
    if not np.all(eig.real < 0):
        raise DesignError(f"LQR closed loop not Hurwitz (max Re = {max(eig.real):.3g})")
    return K, 0.5 * (X + X.T)


def kalman_gain(A, C, Qo, Ro) -> tuple[np.ndarray, np.ndarray]:
    """Observer gain ``L = Y C^T Ro^-1`` from the filter Riccati equation
    :math:`A Y + Y A^T - Y C^T R_o^{-1} C Y + Q_o = 0` (dual of :func:`lqr_gain`)."""
    Kt, Y = lqr_gain(np.asarray(A, dtype=float).T, np.asarray(C, dtype=float).T, Qo, Ro)
    return Kt.T, Y


def ltr_observer(A, B, C, q: float = 1e3, Q0: Any = 1.0, R0: Any = 1.0):
    """Doyle-Stein LTR observer: ``Qo = Q0 + q^2 B B^T``, ``Ro = R0`` (returns ``L, Y``).

    As ``q -> inf`` the input loop gain of the observer-based controller recovers the
    LQR loop gain (for minimum-phase {A, B, C}).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n = A.shape[0]
    p = np.asarray(C).shape[0]
    Qo = weight_matrix(Q0, n, "Q0") + q**2 * B @ B.T
    return kalman_gain(A, C, Qo, weight_matrix(R0, p, "R0"))


@dataclass(frozen=True, eq=False)
class LQRDesign:
    """Baseline LQR design (Step 4.3)."""

    plant: Plant
    K: np.ndarray
    X: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    closed_loop_eigs: np.ndarray
    margins: Any = None  # vfa.controller.analysis.margins.LoopMargins of L_u* = K (sI - A)^-1 B
    kind: str = field(default="lqr")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (keys ``kind, plant, K, X, Q, R, closed_loop_eigs, margins``)."""
        out = {
            "kind": self.kind,
            "plant": self.plant.to_dict(),
            "K": self.K,
            "X": self.X,
            "Q": self.Q,
            "R": self.R,
            "closed_loop_eigs": [[z.real, z.imag] for z in self.closed_loop_eigs],
        }
        if self.margins is not None:
            out.update(self.margins.to_summary())
        return to_jsonable(out)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LQRDesign:
        """Inverse of :meth:`to_dict`."""
        from vfa.controller.analysis.margins import LoopMargins

        eig = np.array([complex(a, b) for a, b in d["closed_loop_eigs"]])
        return cls(
            plant=Plant.from_dict(d["plant"]),
            K=np.array(d["K"], dtype=float),
            X=np.array(d["X"], dtype=float),
            Q=np.array(d["Q"], dtype=float),
            R=np.array(d["R"], dtype=float),
            closed_loop_eigs=eig,
            margins=LoopMargins.from_summary(d) if "margins" in d else None,
        )


def design_lqr(plant: Plant, Q: Any = 1.0, R: Any = 1.0, margins: bool = True,
               **unknown: Any) -> LQRDesign:
    """Baseline LQR on the augmented plant (Step 4.3); ``u = -K x``.

    Parameters
    ----------
    plant : Plant
        Augmented plant (4.5).
    Q, R : scalar, 1-D or 2-D array
        State and input weights (scalar = times identity; 1-D = diagonal).
    margins : bool
        Also compute the margins of ``L_u* = K (sI - A)^-1 B``.
    **unknown
        Refused: any other keyword (e.g. another design's ``eps``, ``rho``) raises
        :class:`DesignError` naming it (no option is silently ignored).

    Examples
    --------
    >>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
    >>> d = design_lqr(thesis_plant_4_43(), Q=[1, 1, 0.01, 0.01, 0.01], R=10)
    >>> round(d.margins.classical.pm_deg, 1)  # classical PM of the LQR loop
    101.1
    """
    if unknown:
        reject_unused("lqr", unknown)
    K, X = lqr_gain(plant.A, plant.B, Q, R)
    mg = None
    if margins:
        from vfa.controller.analysis.loop_gain import lqr_loop
        from vfa.controller.analysis.margins import input_loop_margins

        mg = input_loop_margins(lqr_loop(plant.A, plant.B, K))
    return LQRDesign(
        plant=plant,
        K=K,
        X=X,
        Q=weight_matrix(Q, plant.n, "Q"),
        R=weight_matrix(R, plant.m, "R"),
        closed_loop_eigs=np.linalg.eigvals(plant.A - plant.B @ K),
        margins=mg,
    )
