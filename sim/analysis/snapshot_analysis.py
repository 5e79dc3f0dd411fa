"""Frequency-domain analysis of snapshots of a run (Figs. 4-6b, 5-3, 6-4, 6-5).

At each instant (``nominal``: the law at its initial parameters on the design plant,
Section 5.4's "nom"; ``t=0``; chosen instants; the end of the run) the frozen-parameter
loop of :mod:`vfa.sim.analysis.snapshot` gives

* the **loop gain at the plant input** ``L_u`` and its return-difference margins;
* the **gang of six** (:func:`vfa.controller.analysis.gang_of_six.gang_of_six_matrices`; ``S_o`` at
  the measurements ``y``, e.g. ``q, eta, A_z``, and ``So_z``, its block on the tracked
  outputs ``z``: the counterpart of the integral loops the thesis shows);
* the **poles of the frozen closed loop**;
* the **input-to-``V_z`` response** of Fig. 6-4: from a disturbance on the first input
  (``u_e`` = the thesis' ``delta_e``) to ``V_z = int A_z`` of the closed loop,
  ``|P S_i[A_z, u_e](j w)| / w`` (when the plant measures ``A_z``).

Examples
--------
>>> snaps = run_snapshots(load_run("out/fig6-1b_rd3"), law, at=[300.0])  # doctest: +SKIP
>>> [s.label for s in snaps]  # doctest: +SKIP
['nominal', 't=0', 't=300', 't=600']
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np
from vfa.controller.analysis.gang_of_six import SigmaResponse, gang_of_six_matrices
from vfa.controller.analysis.loop_gain import default_omega
from vfa.controller.analysis.margins import LoopMargins, return_difference_margins
from vfa.controller.plants.plant import to_jsonable
from vfa.controller.plants.statespace import controller_statespace, loop_statespace
from vfa.controller.runtime import Law
from vfa.sim.analysis.snapshot import frozen_loop, nominal_scenario, snapshot_parts
from vfa.sim.loop.plant import SimPlant, build_plant
from vfa.sim.loop.replay import RunRecord, replay_states

__all__ = ["snapshot_statespace", "SnapshotAnalysis", "analyze_snapshot", "unstable_poles",
           "snapshot_instants",
           "run_snapshots", "VZ_OUTPUT"]

#: The measured output whose integral is the thesis' ``V_z`` (Fig. 6-4).
VZ_OUTPUT = "Az"


@dataclass(frozen=True, eq=False)
class SnapshotAnalysis:
    """One snapshot (module docstring).

    Attributes
    ----------
    label : str
        ``"nominal"``, ``"t=0"``, ``"t=300"`` ...
    t : float or None
        Time of the snapshot (None for ``nominal``).
    omega : ndarray
    loop_gain : ndarray (N, m, m)
        ``L_u(j omega)``.
    margins : LoopMargins or None
        None when the frozen loop has a pole in the open right half plane (margins of an
        unstable loop mean nothing); computed for a marginal loop (poles at 0 to round-off,
        e.g. frozen integrators the loop does not see).
    poles : ndarray
        Closed-loop eigenvalues.
    gang : dict
        Transfer -> :class:`~vfa.controller.analysis.gang_of_six.SigmaResponse`.
    vz : ndarray or None
        ``|V_z / u_e|(j omega)`` (Fig. 6-4), None without an ``A_z`` measurement.
    y_names, u_names : tuple of str
    """

    label: str
    t: float | None
    omega: np.ndarray
    loop_gain: np.ndarray
    margins: LoopMargins | None
    poles: np.ndarray
    gang: dict[str, SigmaResponse]
    vz: np.ndarray | None
    y_names: tuple[str, ...]
    u_names: tuple[str, ...]

    @property
    def stable(self) -> bool:
        """All closed-loop eigenvalues in the open left half plane."""
        return bool(np.max(self.poles.real) < 0)

    @property
    def n_marginal(self) -> int:
        """Closed-loop eigenvalues on the imaginary axis to round-off (:func:`unstable_poles`
        tolerance)."""
        return int(np.sum(np.abs(self.poles.real) <= _pole_tol(self.poles)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``label, t, stable, max_real_pole, poles, margins, gang_of_six, vz``."""
        out: dict[str, Any] = {
            "label": self.label, "t": self.t, "stable": self.stable,
            "marginal_poles": self.n_marginal,
            "max_real_pole": float(np.max(self.poles.real)),
            "poles": [[float(z.real), float(z.imag)] for z in self.poles],
            "margins": None, "gang_of_six": {k: r.to_dict() for k, r in self.gang.items()},
            "vz_over_u_e": None if self.vz is None else {"omega": self.omega, "mag": self.vz},
        }
        if self.margins is not None:
            out.update(self.margins.to_summary())
        return to_jsonable(out)


def _pole_tol(poles: np.ndarray) -> float:
    return 1e-10 * max(1.0, float(np.max(np.abs(poles)))) if poles.size else 0.0


def unstable_poles(poles: np.ndarray) -> np.ndarray:
    """The poles with ``Re > 1e-10 max(1, |p|)``: the open right half plane beyond
    round-off (a pole at 0 to round-off is marginal, not unstable).

    Examples
    --------
    >>> unstable_poles(np.array([0.0, -1.0, 1e-14, 0.2 + 1j])).tolist()
    [(0.2+1j)]
    """
    return poles[poles.real > _pole_tol(poles)]


def _vz(gang_psi: np.ndarray, omega: np.ndarray, y_names: Sequence[str]) -> np.ndarray | None:
    if VZ_OUTPUT not in y_names:
        return None
    return np.abs(gang_psi[:, list(y_names).index(VZ_OUTPUT), 0]) / np.maximum(omega, 1e-300)


def analyze_snapshot(plant: SimPlant, law: Law, xc: np.ndarray, label: str,
                     t: float | None = None, omega: np.ndarray | None = None
                     ) -> SnapshotAnalysis:
    """Analyse ``law`` frozen at ``xc`` on ``plant`` (module docstring)."""
    xc = np.asarray(xc, dtype=float)
    Ap, Bp, Cp, ctrl = snapshot_parts(plant, law, xc)
    loop = frozen_loop(Ap, Bp, Cp, law, xc, plant.eta_ref)
    poles = np.linalg.eigvals(loop.A - loop.B @ loop.C)
    w = default_omega(loop) if omega is None else np.asarray(omega, dtype=float)
    z_rows = [list(law.y_names).index(z) for z in law.z_names if z in law.y_names]
    mats = gang_of_six_matrices(Ap, Bp, Cp, ctrl, w, {"So_z": z_rows})
    gang = {k: SigmaResponse(w, np.linalg.svd(M, compute_uv=False), M.shape[1:])
            for k, M in mats.items()}
    ok = unstable_poles(poles).size == 0
    return SnapshotAnalysis(
        label=label, t=t, omega=w, loop_gain=loop.freqresp(w),
        margins=return_difference_margins(loop) if ok else None, poles=poles, gang=gang,
        vz=_vz(mats["PSi"], w, law.y_names), y_names=tuple(law.y_names), u_names=tuple(law.u_names))


def snapshot_instants(t: np.ndarray, at: Sequence[float]) -> list[int]:
    """Indices of the logged times: ``0``, the nearest to each of ``at``, the last.

    Raises
    ------
    ValueError
        An instant outside the run ``[0, t_end]``.

    Examples
    --------
    >>> snapshot_instants(np.arange(0.0, 10.5, 0.5), [3.2])
    [0, 6, 20]
    """
    idx = [0]
    for a in at:
        if not 0.0 <= a <= float(t[-1]) + 1e-9:
            raise ValueError(f"--at {a:g} s is outside the run [0, {float(t[-1]):g}] s")
        idx.append(int(np.argmin(np.abs(t - a))))
    idx.append(len(t) - 1)
    return sorted(set(idx))


def run_snapshots(run: RunRecord, law: Law, at: Sequence[float] = (),
                  build_dir: Any = None) -> list[SnapshotAnalysis]:
    """Nominal, ``t = 0``, the instants ``at`` and end-of-run snapshots of a run directory
    (the controller states come from :func:`vfa.sim.loop.replay.replay_states`)."""
    t, xc = replay_states(run, law, build_dir)
    sc = run.result.scenario
    out = [analyze_snapshot(build_plant(nominal_scenario(sc)), law, law.initial_state(),
                            "nominal")]
    for i in snapshot_instants(t, at):
        out.append(analyze_snapshot(run.result.plant, law, xc[i], f"t={t[i]:g}", float(t[i])))
    return out


def snapshot_statespace(plant: SimPlant, law: Law, xc: np.ndarray) -> dict[str, ct.StateSpace]:
    """The snapshot as named python-control systems: ``"plant"`` (inputs ``u_names``,
    outputs ``y_names``), ``"controller"`` (the frozen law, ``y -> u``), ``"loop"`` (``L_u``
    broken at the plant input) and ``"closed_loop"`` (``u = K y + r``: ``r -> y``; its poles
    are the snapshot's closed-loop eigenvalues).

    Examples
    --------
    >>> sys = snapshot_statespace(plant, law, law.initial_state())  # doctest: +SKIP
    >>> sys["controller"].input_labels  # doctest: +SKIP
    ['q', 'eta', 'Az']
    """
    Ap, Bp, Cp, ctrl = snapshot_parts(plant, law, xc)
    keep = [n for n in plant.state_names if n != "h"]
    P = ct.ss(Ap, Bp, Cp, np.zeros((Cp.shape[0], Bp.shape[1])), states=keep,
              inputs=list(law.u_names), outputs=list(law.y_names), name="plant")
    K = controller_statespace(ctrl, law.y_names, law.u_names, name=f"{law.name}_frozen")
    loop = frozen_loop(Ap, Bp, Cp, law, np.asarray(xc, dtype=float), plant.eta_ref)
    return {"plant": P, "controller": K, "loop": loop_statespace(loop, law.u_names),
            "closed_loop": ct.feedback(P, K, sign=1, name="closed_loop")}
