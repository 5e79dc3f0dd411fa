"""Closed-loop analysis: frozen controllers, snapshots, gang of six, SPR phase check.

- :func:`observer_controller` - the baseline observer-based controller (4.7)-(4.8) as a
  state-space ``ControllerSS`` (``x_k' = A_k x_k + B_k y``, ``u = C_k x_k + D_k y``);
- :func:`frozen_adaptive_controller` - the adaptive law (4.9) with frozen ``Lambda(t)``,
  ``Theta(t)`` ("snapshot", Section 4.3.1 / Fig. 4-6);
- :func:`snapshot` - closed-loop eigenvalues and input-loop margins of a linear plant
  with a frozen controller;
- :func:`state_feedback_controller` - the LQR ``u = -K x`` as a static controller;
- the gang of six of Fig. 4-9: :mod:`vfa.controller.analysis.gang_of_six` (python-control, kept
  out of this module so the run-time path does not import it);
- :func:`spr_frequency_check` - SPR necessary condition in frequency:
  ``G(jw) + G(jw)^H > 0`` (SISO: phase within +-90 deg, Figs. 4-2, 4-3).

Examples
--------
>>> import numpy as np
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
>>> from vfa.controller.design.lqr import design_lqr
>>> P = thesis_plant_4_43(); K = design_lqr(P, margins=False).K
>>> ctrl = observer_controller(P.A, P.B, P.C, K, np.zeros((5, 2)) + 0.0)
>>> ctrl.C.shape
(1, 5)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vfa.controller.analysis.loop_gain import LoopGain, default_omega
from vfa.controller.analysis.margins import LoopMargins, input_loop_margins
from vfa.controller.plants.plant import to_jsonable

__all__ = [
    "ControllerSS",
    "observer_controller",
    "frozen_adaptive_controller",
    "SnapshotResult",
    "snapshot",
    "state_feedback_controller",
    "SPRFrequencyCheck",
    "spr_frequency_check",
]


@dataclass(frozen=True, eq=False)
class ControllerSS:
    """Linear controller ``x_k' = A x_k + B y``, ``u = C x_k + D y`` (the actual ``u``)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return to_jsonable({"A": self.A, "B": self.B, "C": self.C, "D": self.D})


def observer_controller(A, B, C, K, L, Cu=None) -> ControllerSS:
    """Baseline (4.7)-(4.8) without command: ``x_m' = (A - BK - LC) x_m + L y``,
    ``u = Cu x_m`` with ``Cu = -K`` by default.

    ``Cu`` lets the adaptive snapshot change the control output while the observer
    keeps using ``u_bl = -K x_m`` (4.8)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    C = np.asarray(C, dtype=float)
    K = np.asarray(K, dtype=float)
    L = np.asarray(L, dtype=float)
    Cu = -K if Cu is None else np.asarray(Cu, dtype=float)
    return ControllerSS(A - B @ K - L @ C, L, Cu, np.zeros((Cu.shape[0], C.shape[0])))


def frozen_adaptive_controller(A, B, C, K, L, Lambda_hat, Theta_hat) -> ControllerSS:
    """(4.9) with frozen estimates: ``u = Lambda^T u_bl - Theta^T x_mp``, ``u_bl = -K x_m``.

    ``Lambda_hat`` (m x m) estimates ``Lambda*^-1`` (transposed as in (4.9));
    ``Theta_hat`` is ``(n_p, m)`` or ``(n, m)`` (padded with zero rows for the
    integral-error states, Corollary 4.1), with ``Phi(x) = x``."""
    K = np.asarray(K, dtype=float)
    m, n = K.shape
    Lam = np.atleast_2d(np.asarray(Lambda_hat, dtype=float))
    if Lam.shape == (1, 1) and m > 1:
        Lam = Lam[0, 0] * np.eye(m)
    Th = np.asarray(Theta_hat, dtype=float).reshape(-1, m)
    Thn = np.zeros((n, m))
    Thn[: Th.shape[0]] = Th
    Cu = -Lam.T @ K - Thn.T
    return observer_controller(A, B, C, K, L, Cu=Cu)


@dataclass(frozen=True, eq=False)
class SnapshotResult:
    """Closed-loop eigenvalues, stability and input-loop margins of a snapshot."""

    eigs: np.ndarray
    stable: bool
    max_re: float
    margins: LoopMargins | None

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        out = {"eigs": [[z.real, z.imag] for z in self.eigs], "stable": self.stable,
               "max_re": self.max_re}
        if self.margins is not None:
            out.update(self.margins.to_summary())
        return to_jsonable(out)


def snapshot(Ap, Bp, Cp, ctrl: ControllerSS, margins: bool = True,
             omega: np.ndarray | None = None) -> SnapshotResult:
    """Close the loop ``y = Cp x``, ``u = C_k x_k + D_k y`` around ``x' = Ap x + Bp u``.

    Margins are of the loop broken at the plant input,
    ``L_u(s) = -(C_k (sI - A_k)^-1 B_k + D_k) Cp (sI - Ap)^-1 Bp`` (computed only
    when the closed loop is stable; otherwise ``margins`` is None).
    """
    Ap = np.asarray(Ap, dtype=float)
    Bp = np.asarray(Bp, dtype=float)
    Cp = np.asarray(Cp, dtype=float)
    n, m = Bp.shape
    nk = ctrl.A.shape[0]
    Acl = np.block([[Ap + Bp @ ctrl.D @ Cp, Bp @ ctrl.C], [ctrl.B @ Cp, ctrl.A]])
    eig = np.linalg.eigvals(Acl)
    mx = float(np.max(eig.real))
    mg = None
    if margins and mx < 0:
        Al = np.block([[Ap, np.zeros((n, nk))], [ctrl.B @ Cp, ctrl.A]])
        Bl = np.vstack([Bp, np.zeros((nk, m))])
        Cl = -np.hstack([ctrl.D @ Cp, ctrl.C])
        mg = input_loop_margins(LoopGain(Al, Bl, Cl, np.zeros((m, m))), omega)
    return SnapshotResult(eig, mx < 0, mx, mg)


def _fr(A, B, C, D, w):
    return C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D


def state_feedback_controller(K) -> ControllerSS:
    """The LQR ``u = -K x`` as a static controller (no states) on the measurement
    ``y = x`` (plant ``C = I``): the reference loop of Figs. 4-4 and 4-9.

    Examples
    --------
    >>> state_feedback_controller([[1.0, 2.0]]).D.tolist()
    [[-1.0, -2.0]]
    """
    K = np.atleast_2d(np.asarray(K, dtype=float))
    m, n = K.shape
    return ControllerSS(np.zeros((0, 0)), np.zeros((0, n)), np.zeros((m, 0)), -K)


@dataclass(frozen=True, eq=False)
class SPRFrequencyCheck:
    """``min_eig_hermitian``: min over omega of lambda_min(G + G^H) (> 0 necessary for
    SPR); ``max_abs_phase_deg`` (SISO only, < 90 necessary); ``omega`` and ``phase_deg``."""

    min_eig_hermitian: float
    w_min: float
    max_abs_phase_deg: float | None
    omega: np.ndarray
    phase_deg: np.ndarray | None

    @property
    def passes(self) -> bool:
        """The necessary frequency condition holds on the grid."""
        return self.min_eig_hermitian > 0


def spr_frequency_check(Acl, B, SC, omega: np.ndarray | None = None) -> SPRFrequencyCheck:
    """Frequency-domain SPR test of ``G(s) = S C (sI - Acl)^-1 B`` (e.g. the error model
    ``{A - L C, B, S_1 C}`` of (4.12), or with ``A + B Lambda* Theta*^T``)."""
    Acl = np.asarray(Acl, dtype=float)
    B = np.asarray(B, dtype=float)
    SC = np.atleast_2d(np.asarray(SC, dtype=float))
    if omega is None:
        omega = default_omega(LoopGain(Acl, B, SC, np.zeros((SC.shape[0], B.shape[1]))))
    mins = np.empty(len(omega))
    ph = np.empty(len(omega)) if B.shape[1] == 1 and SC.shape[0] == 1 else None
    for i, w in enumerate(omega):
        G = _fr(Acl, B, SC, np.zeros((SC.shape[0], B.shape[1])), w)
        mins[i] = np.min(np.linalg.eigvalsh(G + G.conj().T))
        if ph is not None:
            ph[i] = np.degrees(np.angle(G[0, 0]))
    k = int(np.argmin(mins))
    return SPRFrequencyCheck(float(mins[k]), float(omega[k]),
                             None if ph is None else float(np.max(np.abs(ph))), omega, ph)
