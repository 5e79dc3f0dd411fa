"""Model reduction of large plants (thesis 4.3.2 and Appendix C, "Summary of Balanced
Realization").

The procedure of the thesis for the 707-state Vulture model:

0. drop the structurally unobservable states (:func:`without_unobservable`: nothing the
   outputs see depends on them, e.g. heading and position);
1. **separate the unstable modes** (:func:`stable_unstable_split`): an ordered real Schur
   form ``Z^T A Z = [[A11, A12], [0, A22]]`` (``A11``: eigenvalues with real part below
   ``-margin``), decoupled by the Sylvester equation ``A11 X - X A22 + A12 = 0``: the plant
   is the sum of a stable part ``{A11, B1 - X B2, C1}`` and an unstable (and marginal) part
   ``{A22, B2, C1 X + C2}``; the unstable part is then made minimal (SLICOT TB01PD), which
   drops the modes the inputs cannot reach or the outputs cannot see (heading, position);
2. **balance the stable part** and rank its states by the Hankel singular values
   ``sigma_i = lambda_i(P Q)^(1/2)`` (SLICOT AB09AD: square-root balance & truncate);
3. **remove the weak states**: ``method="truncate"`` deletes them (AB09AD), ``"residualize"``
   is (C.68)-(C.69), their singular perturbation ``A_r = A11 - A12 A22^-1 A21, ...`` (AB09ND),
   which keeps the DC gain and gives every output a direct term ``D_r``;
4. **add the unstable part back**.

The order is chosen by ``order`` or by the cut-off ``hsv_cutoff`` (the thesis: 415 selected
80 states). :func:`sigma_bounds` gives the largest and smallest singular values of
``G(j omega)`` (Fig. 4-7) for any :class:`LinearSystem`, evaluated through the
eigendecomposition of the stable part (O(n) per frequency) and a direct solve for the small
unstable part.

Examples
--------
>>> import numpy as np
>>> A = np.diag([-1.0, -10.0, -100.0, 0.5]); B = np.ones((4, 1)); C = np.ones((1, 4))
>>> red = balanced_reduction(LinearSystem(A, B, C, np.zeros((1, 1))), order=2)
>>> red.reduced.n, red.n_unstable, len(red.hsv)
(2, 1, 3)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import slycot
from slycot.exceptions import SlycotResultWarning
from vfa.controller.plants.plant import StateSpaceDims, to_jsonable

__all__ = ["LinearSystem", "Reduction", "observable_states", "without_unobservable",
           "stable_unstable_split", "minimal",
           "hankel_singular_values", "balanced_reduction", "ModalResponse", "sigma_bounds",
           "METHODS"]

#: Ways of removing the weak balanced states.
METHODS = ("truncate", "residualize")


@dataclass(frozen=True, eq=False)
class LinearSystem(StateSpaceDims):
    """``x' = A x + B u``, ``y = C x + D u`` (``n, m, p`` from :class:`StateSpaceDims`)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def __post_init__(self) -> None:
        A = np.asarray(self.A, dtype=float)
        A = A.reshape(0, 0) if A.size == 0 else np.atleast_2d(A)
        n = A.shape[0]
        B, C = np.asarray(self.B, dtype=float), np.asarray(self.C, dtype=float)
        B = B if B.ndim == 2 else B.reshape(n, -1)
        C = C if C.ndim == 2 else C.reshape(-1, n)
        D = np.asarray(self.D, dtype=float).reshape(C.shape[0], B.shape[1])
        if A.shape != (n, n):
            raise ValueError(f"A must be square, got {A.shape}")
        for k, v in (("A", A), ("B", B), ("C", C), ("D", D)):
            object.__setattr__(self, k, v)

    def freqresp(self, omega) -> np.ndarray:
        """``G(j w)`` for every ``w`` in ``omega``: shape ``(len(omega), p, m)`` (direct)."""
        I = np.eye(self.n)
        return np.array([self.C @ np.linalg.solve(1j * w * I - self.A, self.B) + self.D
                         for w in np.asarray(omega, dtype=float)])

    def to_dict(self) -> dict:
        return to_jsonable({"A": self.A, "B": self.B, "C": self.C, "D": self.D})


def observable_states(A: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Indices of the states with a path to the outputs in the graph of ``(A, C)`` (exact
    zeros): the others (heading, north/east position, ...) are structurally unobservable.

    Examples
    --------
    >>> A = np.array([[0.0, 0.0], [1.0, 0.0]])      # x1' = x0: x1 drives nothing
    >>> observable_states(A, np.array([[1.0, 0.0]])).tolist()
    [0]
    """
    seen = set(np.flatnonzero(np.any(C != 0, axis=0)).tolist())
    frontier = list(seen)
    while frontier:
        i = frontier.pop()
        for j in np.flatnonzero(A[i] != 0):
            if j not in seen:
                seen.add(int(j))
                frontier.append(int(j))
    return np.array(sorted(seen), dtype=int)


def without_unobservable(sys: LinearSystem) -> tuple[LinearSystem, np.ndarray]:
    """``sys`` restricted to :func:`observable_states` (the same input-output map) and the
    kept indices."""
    keep = observable_states(sys.A, sys.C)
    return LinearSystem(sys.A[np.ix_(keep, keep)], sys.B[keep], sys.C[:, keep], sys.D), keep


def stable_unstable_split(sys: LinearSystem, margin: float = 1e-8
                          ) -> tuple[LinearSystem, LinearSystem, np.ndarray]:
    """``(stable, unstable, T)``: the additive decomposition of step 1 (module docstring) and
    the map ``[x_s; x_u] = T x`` of its coordinates."""
    T, Z, k = sla.schur(sys.A, output="real", sort=lambda re, im: re < -margin)
    A11, A12, A22 = T[:k, :k], T[:k, k:], T[k:, k:]
    X = sla.solve_sylvester(A11, -A22, -A12) if 0 < k < sys.n else np.zeros((k, sys.n - k))
    Bt, Ct = Z.T @ sys.B, sys.C @ Z
    stable = LinearSystem(A11, Bt[:k] - X @ Bt[k:], Ct[:, :k], np.zeros((sys.p, sys.m)))
    unstable = LinearSystem(A22, Bt[k:], Ct[:, :k] @ X + Ct[:, k:], sys.D)
    Tinv = np.block([[np.eye(k), -X], [np.zeros((sys.n - k, k)), np.eye(sys.n - k)]])
    return stable, unstable, Tinv @ Z.T


def minimal(sys: LinearSystem, rtol: float = 1e-9) -> LinearSystem:
    """Minimal realization (uncontrollable and unobservable parts removed, SLICOT TB01PD)
    with the rank tolerance ``rtol`` times the largest norm of ``A``, ``B``, ``C`` (the
    symmetric modes of a symmetric aircraft are uncontrollable from antisymmetric inputs
    only to round-off, ~1e-17 of the scale)."""
    if sys.n == 0:
        return sys
    tol = rtol * max(np.linalg.norm(sys.A), np.linalg.norm(sys.B), np.linalg.norm(sys.C))
    w = max(sys.m, sys.p)
    B = np.zeros((sys.n, w))
    B[:, :sys.m] = sys.B
    C = np.zeros((w, sys.n))
    C[:sys.p] = sys.C
    Ar, Br, Cr, nr = slycot.tb01pd(sys.n, sys.m, sys.p, sys.A.copy(), B, C, job="M",
                                   equil="N", tol=tol)
    return LinearSystem(Ar[:nr, :nr], Br[:nr, :sys.m], Cr[:sys.p, :nr], sys.D)


def hankel_singular_values(stable: LinearSystem) -> np.ndarray:
    """Hankel singular values of a stable system, largest first (SLICOT AB09AD)."""
    if stable.n == 0:
        return np.zeros(0)
    with warnings.catch_warnings():   # "order n > minimal order": all n values are wanted
        warnings.simplefilter("ignore", SlycotResultWarning)
        *_, hsv = slycot.ab09ad("C", "B", "N", stable.n, stable.m, stable.p, stable.A.copy(),
                                stable.B.copy(), stable.C.copy(), nr=stable.n, tol=0.0)
    return np.asarray(hsv, dtype=float)


@dataclass(frozen=True, eq=False)
class Reduction:
    """A reduced model and how it was obtained.

    Attributes
    ----------
    reduced : LinearSystem
        Unstable part (first ``n_unstable`` states) and the reduced stable part.
    full_order, n_unstable, n_stable : int
        Order of the original model, of its minimal unstable part and of the kept stable part.
    hsv : ndarray
        Hankel singular values of the stable part.
    method : str
    hsv_cutoff : float or None
    unstable_eigenvalues : ndarray
        Eigenvalues of the minimal unstable part.
    """

    reduced: LinearSystem
    full_order: int
    n_unstable: int
    n_stable: int
    hsv: np.ndarray
    method: str
    hsv_cutoff: float | None = None
    unstable_eigenvalues: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def summary(self) -> dict:
        """JSON-ready sizes and singular values."""
        return to_jsonable({
            "full_order": self.full_order, "reduced_order": self.reduced.n,
            "n_unstable": self.n_unstable, "n_stable": self.n_stable, "method": self.method,
            "hsv_cutoff": self.hsv_cutoff, "hsv": self.hsv,
            "unstable_eigenvalues": [[z.real, z.imag] for z in self.unstable_eigenvalues]})


def _order(hsv: np.ndarray, order: int | None, cutoff: float | None, n_u: int,
           hsv_rtol: float) -> int:
    if (order is None) == (cutoff is None):
        raise ValueError("give exactly one of order (reduced order incl. the unstable part) "
                         "and hsv_cutoff")
    if cutoff is not None:
        ns = int(np.sum(hsv > cutoff))
    elif order < n_u:
        raise ValueError(f"order {order} is below the {n_u} unstable modes that must be kept")
    else:
        ns = order - n_u
    return min(ns, int(np.sum(hsv > hsv_rtol * hsv[0])) if hsv.size else 0)


def _ab09ad(stable: LinearSystem, nr: int):
    """SLICOT AB09AD (square-root balance & truncate) to ``nr`` states: ``(nr, Ar, Br, Cr,
    hsv)``, the order capped at the minimal one (its warning is then expected)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SlycotResultWarning)
        return slycot.ab09ad("C", "B", "N", stable.n, stable.m, stable.p, stable.A.copy(),
                             stable.B.copy(), stable.C.copy(), nr=nr, tol=0.0)


def _empty(p: int, m: int) -> LinearSystem:
    return LinearSystem(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0)), np.zeros((p, m)))


def _reduce_stable(stable: LinearSystem, n_u: int, order: int | None, cutoff: float | None,
                   method: str, hsv_rtol: float) -> tuple[LinearSystem, np.ndarray]:
    """Steps 2-3 on the stable part: the reduced stable part and its Hankel singular values.

    Truncation to a given ``order`` balances once (AB09AD returns the singular values with
    the truncated model; a second call only when the minimal-order cap lowers the order);
    otherwise the singular values come first (:func:`hankel_singular_values`)."""
    p, m = stable.p, stable.m
    if stable.n == 0:
        _order(np.zeros(0), order, cutoff, n_u, hsv_rtol)
        return _empty(p, m), np.zeros(0)
    if method == "truncate" and order is not None and order > n_u:
        want = min(order - n_u, stable.n)
        nr, Ar, Br, Cr, hsv = _ab09ad(stable, want)
        hsv = np.asarray(hsv, dtype=float)
        ns = _order(hsv, order, cutoff, n_u, hsv_rtol)
        if ns != nr:
            nr, Ar, Br, Cr, _ = _ab09ad(stable, ns)
        return LinearSystem(Ar[:nr, :nr], Br[:nr], Cr[:, :nr], np.zeros((p, m))), hsv
    hsv = hankel_singular_values(stable)
    ns = _order(hsv, order, cutoff, n_u, hsv_rtol)
    if ns == 0:
        return _empty(p, m), hsv
    if method == "truncate":
        nr, Ar, Br, Cr, _ = _ab09ad(stable, ns)
        return LinearSystem(Ar[:nr, :nr], Br[:nr], Cr[:, :nr], np.zeros((p, m))), hsv
    nr, Ar, Br, Cr, Dr, *_ = slycot.ab09nd("C", "B", "N", stable.n, m, p, stable.A.copy(),
                                           stable.B.copy(), stable.C.copy(), np.zeros((p, m)),
                                           alpha=0.0, nr=ns, tol1=0.0, tol2=0.0)
    return LinearSystem(Ar[:nr, :nr], Br[:nr], Cr[:, :nr], Dr), hsv


def balanced_reduction(sys: LinearSystem, order: int | None = None,
                       hsv_cutoff: float | None = None, method: str = "truncate",
                       margin: float = 1e-8, hsv_rtol: float = 1e-10) -> Reduction:
    """Steps 1-4 of the module docstring.

    Parameters
    ----------
    sys : LinearSystem
        The design model (control-rate and acceleration terms already dropped).
    order : int, optional
        Reduced order including the unstable part.
    hsv_cutoff : float, optional
        Keep the stable states whose Hankel singular value exceeds it (instead of ``order``).
    method : {"truncate", "residualize"}
    margin : float
        Eigenvalues with real part >= ``-margin`` belong to the unstable part.
    hsv_rtol : float
        Never keep a stable state whose Hankel singular value is below ``hsv_rtol`` times
        the largest (numerically uncontrollable or unobservable: the order is capped at the
        minimal one).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    stable, unstable, _ = stable_unstable_split(without_unobservable(sys)[0], margin)
    unstable = minimal(unstable)
    red_s, hsv = _reduce_stable(stable, unstable.n, order, hsv_cutoff, method, hsv_rtol)
    nu = unstable.n
    A = sla.block_diag(unstable.A, red_s.A)
    B = np.vstack([unstable.B, red_s.B])
    C = np.hstack([unstable.C, red_s.C])
    return Reduction(reduced=LinearSystem(A, B, C, unstable.D + red_s.D), full_order=sys.n,
                     n_unstable=nu, n_stable=red_s.n, hsv=hsv, method=method,
                     hsv_cutoff=hsv_cutoff, unstable_eigenvalues=np.linalg.eigvals(unstable.A))


class ModalResponse:
    """``G(j w)`` of a large system at any frequencies: the stable part through its
    eigendecomposition (O(n p m) per frequency), the small unstable/marginal part by a
    direct solve, after dropping the structurally unobservable states.

    Examples
    --------
    >>> sys = LinearSystem(np.diag([-1.0, 0.0]), np.ones((2, 1)), np.ones((1, 2)), [[0.0]])
    >>> complex(ModalResponse(sys)([1.0])[0, 0, 0]).real
    0.5
    """

    def __init__(self, sys: LinearSystem, margin: float = 1e-8) -> None:
        self.stable, self.unstable, _ = stable_unstable_split(without_unobservable(sys)[0],
                                                              margin)
        self.lam, V = np.linalg.eig(self.stable.A)
        self.CV, self.VB = self.stable.C @ V, np.linalg.solve(V, self.stable.B)

    def __call__(self, omega) -> np.ndarray:
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        G = self.unstable.freqresp(omega)
        if self.lam.size:
            G = G + np.array([(self.CV / (1j * w - self.lam)) @ self.VB for w in omega])
        return G


def sigma_bounds(sys: LinearSystem, omega, margin: float = 1e-8
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Largest and smallest singular value of ``G(j w)`` over ``omega`` (Fig. 4-7)."""
    s = np.linalg.svd(ModalResponse(sys, margin)(omega), compute_uv=False)
    return s[:, 0], s[:, -1]
