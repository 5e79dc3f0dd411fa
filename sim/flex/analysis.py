"""Analysis of the reduced-model design on the full-order aircraft (Figs. 4-7 to 4-9).

* Fig. 4-7: :func:`sigma_comparison` - ``sigma_max``/``sigma_min`` of the full and the reduced
  design model over frequency;
* Fig. 4-8: :func:`poles_zeros` - poles and transmission zeros of ``{A - L_rho C, Bbar,
  S_1 C}`` (the error system whose SPR property the design certifies);
* Fig. 4-9: :func:`full_order_loop` - the baseline controller designed on the reduced model
  closed around the **full-order** design model: closed-loop eigenvalues, the gang of six
  and the return-difference margins at the plant input, next to the ideal LQR on the reduced
  model (``L_u* = K (sI - A)^-1 B``).

The full-order plant's frequency response is evaluated modally
(:class:`vfa.controller.reduction.balanced.ModalResponse`), the controller's directly; the loop
``L_u = -K_c P`` is a :class:`~vfa.controller.analysis.loop_gain.LoopGain` whose ``freqresp`` uses
them (a dense solve of the ~800-state loop per frequency would cost minutes).

Examples
--------
>>> w = default_grid()
>>> bool(w[0] == 1e-4 and w[-1] == 1e4)
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vfa.controller.analysis.closed_loop import ControllerSS, observer_controller
from vfa.controller.analysis.loop_gain import LoopGain, lqr_loop
from vfa.controller.analysis.margins import input_loop_margins, return_difference_margins
from vfa.controller.design.system_invariants import transmission_zeros
from vfa.controller.plants.plant import Plant, to_jsonable
from vfa.controller.reduction.balanced import (
    LinearSystem,
    ModalResponse,
    sigma_bounds,
    without_unobservable,
)
from vfa.controller.reduction.output_selection import design_plant

from .design_model import DesignModels, sensor_model

#: Closed-loop eigenvalues with real part below this count as stable; the symmetric
#: altitude mode (density gradient, ~1e-10 1/s, untouched by antisymmetric inputs) is
#: marginal.
STABILITY_MARGIN = 1e-8

__all__ = ["STABILITY_MARGIN", "default_grid", "sigma_comparison", "poles_zeros",
           "full_order_plant", "FullOrderLoop", "full_order_loop", "gang_of_six"]


def default_grid(n: int = 400) -> np.ndarray:
    """Log frequency grid 1e-4 .. 1e4 rad/s."""
    return np.logspace(-4, 4, n)


def sigma_comparison(full: LinearSystem, reduced: LinearSystem, omega) -> dict:
    """Fig. 4-7 data: singular-value bounds of both models and their largest mismatch (dB)
    below 100 rad/s."""
    fmax, fmin = sigma_bounds(full, omega)
    rmax, rmin = sigma_bounds(reduced, omega)
    lo = np.asarray(omega) <= 100.0

    def db(a, b):
        return float(np.max(np.abs(20 * np.log10(a[lo] / b[lo])))) if np.any(lo) else 0.0
    return {"omega": np.asarray(omega), "full_max": fmax, "full_min": fmin, "reduced_max": rmax,
            "reduced_min": rmin, "max_err_db_max": db(rmax, fmax), "max_err_db_min": db(rmin, fmin)}


def poles_zeros(design) -> dict:
    """Fig. 4-8: poles and transmission zeros of ``{A - L_rho C, Bbar, S_1 C}``."""
    P = design.plant
    Acl = P.A - design.L_rho @ P.C
    return {"poles": np.linalg.eigvals(Acl),
            "zeros": transmission_zeros(Acl, design.Bbar, design.S1 @ P.C)}


def full_order_plant(dm: DesignModels, outputs) -> Plant:
    """The full-order design model with the selection's outputs and integral errors (4.5),
    without its structurally unobservable states (heading, north/east position: nothing
    depends on them, and their zero eigenvalues are not the loop's)."""
    sys, _ = without_unobservable(dm.design)
    return design_plant(sensor_model(sys, dm), outputs)


class _ModalLoop(LoopGain):
    """``L_u(s) = -K_c(s) P(s)`` with the plant's response evaluated modally."""

    def __init__(self, plant: Plant, ctrl: ControllerSS) -> None:
        n, m = plant.B.shape
        nk = ctrl.A.shape[0]
        super().__init__(
            np.block([[plant.A, np.zeros((n, nk))], [ctrl.B @ plant.C, ctrl.A]]),
            np.vstack([plant.B, np.zeros((nk, m))]),
            -np.hstack([ctrl.D @ plant.C, ctrl.C]), np.zeros((m, m)))
        self.P = ModalResponse(LinearSystem(plant.A, plant.B, plant.C,
                                            np.zeros((plant.p, m))))
        self.ctrl = ctrl

    def freqresp(self, omega: np.ndarray) -> np.ndarray:
        c = self.ctrl
        K = LinearSystem(c.A, c.B, c.C, c.D).freqresp(omega)
        return -np.einsum("wij,wjk->wik", K, self.P(omega))

    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)


def gang_of_six(Pl: np.ndarray, Kc: np.ndarray) -> dict[str, np.ndarray]:
    """Max singular values of ``So, To, PSi, CSo, Si, Ti`` and ``Lu`` from the stacked
    ``Pl(jw)`` (p x m) and ``Kc(jw)`` (m x p) of a negative-feedback loop (the formulas of
    :func:`vfa.controller.analysis.closed_loop.gang_of_six`)."""
    p, m = Pl.shape[1:]
    So = np.linalg.inv(np.eye(p)[None] + Pl @ Kc)
    Si = np.linalg.inv(np.eye(m)[None] + Kc @ Pl)
    mats = {"So": So, "To": Pl @ Kc @ So, "PSi": Pl @ Si, "CSo": Kc @ So, "Si": Si,
            "Ti": Kc @ Pl @ Si, "Lu": Kc @ Pl}
    return {k: np.linalg.svd(v, compute_uv=False)[:, 0] for k, v in mats.items()}


@dataclass(frozen=True, eq=False)
class FullOrderLoop:
    """The reduced-model baseline on the full-order plant, and the LQR on the reduced one."""

    closed_loop_eigs: np.ndarray
    stable: bool
    margins: object
    lqr_margins: object
    gang: dict
    lqr_gang: dict
    omega: np.ndarray

    def summary(self) -> dict:
        """JSON-ready numbers (no curves)."""
        ev = self.closed_loop_eigs
        return to_jsonable({
            "stable": self.stable, "max_real_eig": float(ev.real.max()),
            "max_abs_eig": float(np.abs(ev).max()), "n_closed_loop": int(ev.size),
            "baseline_full_order": None if self.margins is None
            else self.margins.to_summary()["margins"],
            "lqr_reduced": self.lqr_margins.to_summary()["margins"]})


def full_order_loop(design, dm: DesignModels, outputs, omega=None) -> FullOrderLoop:
    """Fig. 4-9 (module docstring) for an rd1 ``design`` on the reduced plant."""
    omega = default_grid() if omega is None else np.asarray(omega)
    Pr = design.plant
    ctrl = observer_controller(Pr.A, Pr.B, Pr.C, design.K, design.L_rho)
    Pf = full_order_plant(dm, outputs)
    loop = _ModalLoop(Pf, ctrl)
    eig = np.linalg.eigvals(np.block([[Pf.A + Pf.B @ ctrl.D @ Pf.C, Pf.B @ ctrl.C],
                                      [ctrl.B @ Pf.C, ctrl.A]]))
    stable = bool(eig.real.max() < STABILITY_MARGIN)
    mg = return_difference_margins(loop, omega) if stable else None
    Pl = loop.P(omega)
    Kc = -LinearSystem(ctrl.A, ctrl.B, ctrl.C, ctrl.D).freqresp(omega)
    lq = lqr_loop(Pr.A, Pr.B, design.K)
    Lq = lq.freqresp(omega)
    lqr_gang = {"Lu": np.linalg.svd(Lq, compute_uv=False)[:, 0],
                "Si": np.linalg.svd(np.linalg.inv(np.eye(Lq.shape[1])[None] + Lq),
                                    compute_uv=False)[:, 0]}
    return FullOrderLoop(closed_loop_eigs=eig, stable=stable, margins=mg,
                         lqr_margins=input_loop_margins(lq), gang=gang_of_six(Pl, Kc),
                         lqr_gang=lqr_gang, omega=omega)
