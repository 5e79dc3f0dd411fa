"""The gang of six of a MIMO loop (Fig. 4-9; Lavretsky & Wise ch. 5) as state-space systems.

Plant ``P = C_p (sI - A_p)^-1 B_p`` (``p x m``), frozen controller ``u = C_k x_k + D_k y``,
``x_k' = A_k x_k + B_k y``, written in negative feedback as
``K_c = -(C_k (sI - A_k)^-1 B_k + D_k)`` (``m x p``). The maps, with ``d_i`` added at the
plant input, ``d_o`` at the plant output and ``n`` to the measurement:

===== ================================ ===================================================
name  transfer                         closed-loop map
===== ================================ ===================================================
Lu    ``K_c P``                        loop gain at the plant input (loop broken there)
So    ``(I + P K_c)^-1``               ``d_o -> y`` (output sensitivity)
To    ``P K_c S_o``                    ``-n -> y`` (output complementary sensitivity)
CSo   ``K_c S_o``                      ``n -> -u`` (noise to control)
PSi   ``P S_i``                        ``d_i -> y`` (input disturbance to output)
Si    ``(I + K_c P)^-1``               ``d_i -> u + d_i`` (input sensitivity)
Ti    ``K_c P S_i``                    ``d_i -> -u`` (input complementary sensitivity)
===== ================================ ===================================================

python-control has a gang of four for SISO loops only (``control.gangof4_response``
raises ``ControlMIMONotImplemented``), so two things are written by hand here: the MIMO
assembly of the maps from the frequency responses ``P(j omega)``, ``K(j omega)`` (computed
by python-control), :func:`gang_of_six_matrices` / :func:`gang_of_six_response`, and named
state-space realizations on the closed loop
``A_cl = [[A_p + B_p D_k C_p, B_p C_k], [B_k C_p, A_k]]`` for export,
:func:`gang_of_six_systems` (signals ``d_o[q]``, ``y[q]``, ``d_i[delta_e]``, ``u[delta_e]``).

Examples
--------
>>> import numpy as np
>>> from vfa.controller.analysis.closed_loop import state_feedback_controller
>>> g = gang_of_six_systems([[-1.0]], [[1.0]], [[1.0]], state_feedback_controller([[1.0]]))
>>> round(complex(g["So"](0)).real, 12)   # 1 / (1 + 1/(s+1)) at s = 0
0.5
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import control as ct
import numpy as np
from vfa.controller.plants.plant import to_jsonable
from vfa.controller.plants.statespace import default_names

if TYPE_CHECKING:
    from vfa.controller.analysis.closed_loop import ControllerSS

__all__ = ["GANG", "GANG_TITLES", "SigmaResponse", "gang_of_six_systems", "sigma_response",
           "gang_of_six_matrices", "gang_of_six_response", "gang_of_six"]

#: The transfers, in plotting order.
GANG = ("Lu", "So", "To", "CSo", "PSi", "Si", "Ti")
#: Plot titles (thesis notation).
GANG_TITLES = {
    "Lu": "$L_u$ (loop gain at input)", "So": "$S_o$ (output sensitivity)",
    "To": "$T_o$ (complementary sensitivity)", "CSo": "$K_c S_o$ (noise to control)",
    "PSi": "$P S_i$ (input disturbance to output)", "Si": "$S_i$ (input sensitivity)",
    "Ti": "$T_i$ (input complementary sensitivity)",
    "So_int": "$S_o$, integral loops ($w_z \\to w_z$)",
    "So_z": "$S_o$ on the tracked outputs $z$",
}


def gang_of_six_systems(Ap, Bp, Cp, ctrl: ControllerSS, y_names: Sequence[str] | None = None,
                        u_names: Sequence[str] | None = None) -> dict[str, ct.StateSpace]:
    """The seven maps of the module table as named ``control.StateSpace`` systems.

    Parameters
    ----------
    Ap, Bp, Cp : array_like
        Plant ``(n, n)``, ``(n, m)``, ``(p, n)``.
    ctrl : ControllerSS
        Frozen controller with ``A, B, C, D`` (``u = C x_k + D y``; D may be non-zero).
    y_names, u_names : sequence of str, optional
        Names of the ``p`` measurements and ``m`` inputs.

    Returns
    -------
    dict
        ``{"Lu", "So", "To", "CSo", "PSi", "Si", "Ti"} -> control.StateSpace``.
    """
    Ap, Bp, Cp = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (Ap, Bp, Cp))
    Ak, Bk, Ck, Dk = (np.asarray(a, dtype=float) for a in (ctrl.A, ctrl.B, ctrl.C, ctrl.D))
    n, m = Bp.shape
    p, nk = Cp.shape[0], Ak.shape[0]
    if Dk.shape != (m, p) or Bk.shape != (nk, p) or Ck.shape != (m, nk):
        raise ValueError(f"controller shapes A {Ak.shape}, B {Bk.shape}, C {Ck.shape}, D "
                         f"{Dk.shape} do not fit a plant with m = {m} inputs, p = {p} outputs")
    yn, un = default_names(y_names, p, "y"), default_names(u_names, m, "u")
    Acl = np.block([[Ap + Bp @ Dk @ Cp, Bp @ Ck], [Bk @ Cp, Ak]])
    B_o, B_i = np.vstack([Bp @ Dk, Bk]), np.vstack([Bp, np.zeros((nk, m))])
    C_y, C_u = np.hstack([Cp, np.zeros((p, nk))]), np.hstack([Dk @ Cp, Ck])
    do, di = [f"d_o[{s}]" for s in yn], [f"d_i[{s}]" for s in un]
    yo, uo = [f"y[{s}]" for s in yn], [f"u[{s}]" for s in un]

    def ss(A, B, C, D, ins, outs, name):
        return ct.ss(A, B, C, D, inputs=ins, outputs=outs, name=name)

    A_l = np.block([[Ap, np.zeros((n, nk))], [Bk @ Cp, Ak]])
    return {
        "Lu": ss(A_l, B_i, -np.hstack([Dk @ Cp, Ck]), np.zeros((m, m)),
                 [f"v[{s}]" for s in un], [f"w[{s}]" for s in un], "Lu"),
        "So": ss(Acl, B_o, C_y, np.eye(p), do, yo, "So"),
        "To": ss(Acl, B_o, -C_y, np.zeros((p, p)), do, yo, "To"),
        "CSo": ss(Acl, B_o, -C_u, -Dk, do, uo, "CSo"),
        "PSi": ss(Acl, B_i, C_y, np.zeros((p, m)), di, yo, "PSi"),
        "Si": ss(Acl, B_i, C_u, np.eye(m), di, [f"u_p[{s}]" for s in un], "Si"),
        "Ti": ss(Acl, B_i, -C_u, np.zeros((m, m)), di, uo, "Ti"),
    }


@dataclass(frozen=True, eq=False)
class SigmaResponse:
    """Singular values of a transfer matrix on a frequency grid.

    Attributes
    ----------
    omega : ndarray (N,)
        Frequencies (rad/s).
    sigma : ndarray (N, k)
        Singular values, descending (``k = min(rows, cols)``).
    shape : tuple of int
        ``(rows, cols)`` of the transfer matrix.
    """

    omega: np.ndarray
    sigma: np.ndarray
    shape: tuple[int, int]

    @property
    def sigma_max(self) -> np.ndarray:
        """Largest singular value per frequency."""
        return self.sigma[:, 0]

    @property
    def sigma_min(self) -> np.ndarray:
        """Smallest singular value per frequency."""
        return self.sigma[:, -1]

    def peak(self) -> tuple[float, float]:
        """``(max sigma_max, its frequency)`` on the grid."""
        i = int(np.argmax(self.sigma_max))
        return float(self.sigma_max[i]), float(self.omega[i])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready ``{omega, sigma_max, sigma_min, shape, peak, w_peak}``."""
        pk, wpk = self.peak()
        return to_jsonable({"omega": self.omega, "sigma_max": self.sigma_max,
                            "sigma_min": self.sigma_min, "shape": list(self.shape),
                            "peak": pk, "w_peak": wpk})


def sigma_response(sys: ct.StateSpace, omega: np.ndarray) -> SigmaResponse:
    """Singular values of ``sys(j omega)`` (python-control's ``singular_values_response``).

    Examples
    --------
    >>> r = sigma_response(ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), np.array([0.0, 1.0]))
    >>> np.round(r.sigma_max, 6).tolist()
    [1.0, 0.707107]
    """
    omega = np.asarray(omega, dtype=float)
    fr = ct.singular_values_response(sys, omega)
    sigma = np.asarray(fr.frdata)[:, 0, :].real.T
    return SigmaResponse(omega, sigma, (sys.noutputs, sys.ninputs))


def _fresp(A, B, C, D, omega: np.ndarray) -> np.ndarray:
    """``C (j omega I - A)^-1 B + D`` stacked ``(N, rows, cols)`` (python-control)."""
    if np.asarray(A).size == 0:
        return np.broadcast_to(np.asarray(D, dtype=complex), (len(omega),) + np.shape(D)).copy()
    fr = ct.frequency_response(ct.ss(A, B, C, D), omega, squeeze=False)
    return np.moveaxis(np.asarray(fr.frdata), -1, 0)


def gang_of_six_matrices(Ap, Bp, Cp, ctrl: ControllerSS, omega: np.ndarray,
                         blocks: Mapping[str, Sequence[int]] | None = None
                         ) -> dict[str, np.ndarray]:
    """The seven maps of the module table as complex arrays ``(N, rows, cols)`` on ``omega``;
    ``blocks`` adds named blocks of ``S_o`` from and to the given outputs, e.g.
    ``{"So_int": w_z indices}`` ("only the integral loops" of Fig. 4-9).

    ``P(j omega)`` and the controller's ``K(j omega)`` are python-control frequency
    responses; the MIMO maps are assembled per frequency (``S_o = (I + P K_c)^-1`` by a
    linear solve, ``T_o = P K_c S_o`` ...), which keeps small sensitivities accurate to
    round-off (the closed-loop realizations of :func:`gang_of_six_systems` evaluate
    ``S = I + (...)`` with a cancellation where ``|S| << 1``).

    Examples
    --------
    >>> from vfa.controller.analysis.closed_loop import state_feedback_controller
    >>> g = gang_of_six_matrices([[-1.0]], [[1.0]], [[1.0]], state_feedback_controller([[1.0]]),
    ...                          np.array([0.0]))
    >>> complex(g["So"][0, 0, 0]), complex(g["To"][0, 0, 0])
    ((0.5+0j), (0.5+0j))
    """
    omega = np.asarray(omega, dtype=float)
    Ap, Bp, Cp = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (Ap, Bp, Cp))
    m, p = Bp.shape[1], Cp.shape[0]
    if np.shape(ctrl.D) != (m, p):
        raise ValueError(f"controller D {np.shape(ctrl.D)} does not fit a plant with m = {m} "
                         f"inputs, p = {p} outputs")
    P = _fresp(Ap, Bp, Cp, np.zeros((p, m)), omega)
    Kc = -_fresp(ctrl.A, ctrl.B, ctrl.C, ctrl.D, omega)
    Lo, Li = P @ Kc, Kc @ P
    So = np.linalg.solve(np.eye(p) + Lo, np.broadcast_to(np.eye(p), Lo.shape))
    Si = np.linalg.solve(np.eye(m) + Li, np.broadcast_to(np.eye(m), Li.shape))
    mats = {"Lu": Li, "So": So, "To": Lo @ So, "CSo": Kc @ So, "PSi": P @ Si, "Si": Si,
            "Ti": Li @ Si}
    for name, rows in (blocks or {}).items():
        idx = np.asarray(rows, dtype=int)
        mats[name] = So[:, idx][:, :, idx]
    return mats


def gang_of_six_response(Ap, Bp, Cp, ctrl: ControllerSS, omega: np.ndarray,
                         blocks: Mapping[str, Sequence[int]] | None = None
                         ) -> dict[str, SigmaResponse]:
    """Singular values of :func:`gang_of_six_matrices` (same arguments).

    Examples
    --------
    >>> from vfa.controller.analysis.closed_loop import state_feedback_controller
    >>> g = gang_of_six_response([[-1.0]], [[1.0]], [[1.0]], state_feedback_controller([[1.0]]),
    ...                          np.array([0.0]))
    >>> round(float(g["So"].sigma_max[0]), 12), round(float(g["To"].sigma_max[0]), 12)
    (0.5, 0.5)
    """
    omega = np.asarray(omega, dtype=float)
    mats = gang_of_six_matrices(Ap, Bp, Cp, ctrl, omega, blocks)
    return {k: SigmaResponse(omega, np.linalg.svd(M, compute_uv=False), M.shape[1:])
            for k, M in mats.items()}


def gang_of_six(Ap, Bp, Cp, ctrl: ControllerSS, omega: np.ndarray) -> dict[str, np.ndarray]:
    """Max singular value over ``omega`` of the gang of six and ``Lu`` (the minimum singular
    values and the named systems: :func:`gang_of_six_response`, :func:`gang_of_six_systems`).

    Examples
    --------
    >>> from vfa.controller.analysis.closed_loop import state_feedback_controller
    >>> g = gang_of_six([[-1.0]], [[1.0]], [[1.0]], state_feedback_controller([[1.0]]),
    ...                 np.array([0.0]))
    >>> round(float(g["So"][0]), 12), sorted(g)
    (0.5, ['CSo', 'Lu', 'PSi', 'Si', 'So', 'Ti', 'To'])
    """
    return {k: r.sigma_max for k, r in gang_of_six_response(Ap, Bp, Cp, ctrl, omega).items()}
