"""The large-model workflow of thesis 4.3.2 on the N-panel aircraft, stage by stage, timed.

1. ``model``: build the N-panel model (``vulture_parameters(N)``), trim it at 34.6 ft/s,
   66,000 ft with a flat wing (jig preloads), linearize exactly (the evaluation model);
2. ``reduction``: the design model (inputs ``T_diff`` lbf, ``de_diff`` deg; outputs: every
   candidate sensor and ``phi, beta``; rate and acceleration input terms dropped) restricted
   to its antisymmetric subspace (:mod:`.design_model`: the symmetric modes are exactly
   uncontrollable from these inputs), its unstable part separated, the stable part balanced
   and truncated to ``order`` states in all (Appendix C), Fig. 4-7's singular-value
   comparison;
3. ``selection``: the measured outputs
(:func:`vfa.controller.reduction.output_selection.select_outputs`
   among :func:`~.design_model.candidate_outputs`: the rate gyros that see the inputs) and the
   augmented design plant (4.5);
4. ``design``: rd1 (SPR/LTR) with the thesis' parameters (outputs penalised 1.45, inputs 1,
   ``mu* = 0.01``, ``eps = 50``, ``rho = 10``) and its certificate; when that design is not
   certified, the certified one with the smallest certifiable ``eps`` (``eps_rule =
   "min_certified"``, same ``mu``, ``rho``) is the one used downstream (both are reported);
   the squaring-up uses the LQR variant (C.20) of Lemma 4.2 (``squaring_lqr=True``: without
   it the pseudo-inputs leave a transmission zero at ~0 on these plants);
5. ``analysis``: poles/zeros of ``{A - L_rho C, Bbar, S_1 C}`` (Fig. 4-8), the baseline on
   the full-order plant vs the LQR on the reduced one: stability, gang of six, margins at the
   input (Fig. 4-9);
6. ``closed_loop`` (optional): the bank-to-turn runs on the full-order evaluation model
   (:mod:`.closed_loop`);
7. ``campaign`` (optional): the uncertain case over a list of ``Lambda*`` on Dask
   (:mod:`.campaign`).

:func:`run_workflow` returns a :class:`WorkflowResult` with every object, ``timing`` (seconds
per stage) and :meth:`WorkflowResult.summary` (sizes, margins, tracking results).

Examples
--------
>>> res = run_workflow(WorkflowConfig(n_panels=7, closed_loop=False))  # doctest: +SKIP
>>> res.summary()["sizes"]["full_order"]  # doctest: +SKIP
28
"""

from __future__ import annotations

import dataclasses
import math
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from vfa.controller.design.certificates import check_spr
from vfa.controller.design.rd1_record import RD1Design
from vfa.controller.design.spr import design_spr
from vfa.controller.plants.plant import to_jsonable
from vfa.controller.reduction.balanced import Reduction, balanced_reduction
from vfa.controller.reduction.output_selection import OutputSelection, select_outputs
from vfa.model.flex import (
    FlexLinearization,
    FlexModel,
    FlexTrim,
    build_flex_model,
    linearize_flex,
    standard_groups,
    three_wing_parameters,
    trim_flex,
    vulture_parameters,
)
from vfa.model.flex.three_wing import three_wing_trim
from vfa.model.provenance import code_version

from .analysis import FullOrderLoop, default_grid, full_order_loop, poles_zeros, sigma_comparison
from .design_model import DesignModels, candidate_outputs, design_models, sensor_model

__all__ = ["WorkflowConfig", "WorkflowResult", "run_workflow", "build_stage", "STAGES",
           "AIRFRAMES", "design_rule"]

STAGES = ("model", "reduction", "selection", "design", "certificate", "analysis",
          "closed_loop", "campaign")


@dataclass(frozen=True)
class WorkflowConfig:
    """Parameters of :func:`run_workflow` (defaults: the thesis' where it gives them).

    Attributes
    ----------
    n_panels : int
        Panels of the stand-in (345 panels = 700 states).
    V0, h0 : float
        Flight condition (thesis: 34.6 ft/s, 66,000 ft).
    order : int
        Reduced order incl. the unstable part (thesis: 80), capped at the minimal order.
    method : {"truncate", "residualize"}
    required_outputs : tuple of str
    min_outputs : int
    Q_output, R : float
        LQR penalty on each measured output, in degrees (``Q = Q_output C_deg^T C_deg``:
        rates in deg/s, integral errors in deg s), and on each input (lbf, deg).
    mu, eps, rho : float
        rd1 design parameters of the thesis.
    closed_loop : bool
        Run stage 6.
    closed_loop_options : dict
        Passed to :func:`vfa.sim.flex.closed_loop.run_btt` (``t_final``, ``dt``, ...).
    campaign_lambdas : tuple of float
        ``Lambda*`` values of the Dask campaign (stage 7; empty: not run).
    campaign_workers : int
        Its embedded Dask workers (0: in-process).
    """

    n_panels: int = 345
    V0: float = 34.6
    h0: float = 66_000.0
    order: int = 80
    method: str = "truncate"
    required_outputs: tuple[str, ...] = ("p_root", "r_root")
    min_outputs: int = 6
    Q_output: float = 1.45
    R: float = 1.0
    mu: float = 0.01
    eps: float = 50.0
    rho: float = 10.0
    closed_loop: bool = True
    closed_loop_options: dict = field(default_factory=dict)
    campaign_lambdas: tuple[float, ...] = ()
    campaign_workers: int = 2

    def as_dict(self) -> dict:
        return to_jsonable(dataclasses.asdict(self))


@dataclass(eq=False)
class WorkflowResult:
    """Everything the stages produced (``None`` for stages not run)."""

    config: WorkflowConfig
    model: FlexModel | None = None
    trim: FlexTrim | None = None
    lin: FlexLinearization | None = None
    models: DesignModels | None = None
    reduction: Reduction | None = None
    sigma: dict | None = None
    selection: OutputSelection | None = None
    thesis_design: Any = None
    design: RD1Design | None = None
    pz: dict | None = None
    loop: FullOrderLoop | None = None
    closed_loop: Any = None
    plant_model: Any = None
    prepared: dict = field(default_factory=dict)
    campaign: dict | None = None
    timing: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """Sizes, margins, certificates and tracking results (JSON-ready)."""
        out: dict[str, Any] = {"config": self.config.as_dict(),
                               "code_version": code_version("vfa.sim.flex")}
        if self.model is not None:
            out["sizes"] = {"n_panels": self.model.params.n_panels,
                            "full_order": self.model.n_x, "raw_inputs": self.model.n_u,
                            "candidate_outputs": len(self.model.sensor_names)}
            out["trim"] = {**self.trim.values, "residual": self.trim.residual,
                           "iterations": self.trim.iterations}
            ev = self.lin.eigenvalues()
            out["full_model"] = {"max_real_eig": float(ev.real.max()),
                                 "max_abs_eig": float(np.abs(ev).max()),
                                 "unstable": [[z.real, z.imag] for z in ev[ev.real > 1e-9]]}
        if self.reduction is not None:
            out["reduction"] = self.reduction.summary()
            out["reduction"]["antisymmetric_order"] = self.models.antisymmetric.n
            out["reduction"]["mirror_defect"] = self.models.symmetry_residual
            out["reduction"]["fig4_7_max_err_db_below_100rad_s"] = {
                "sigma_max": self.sigma["max_err_db_max"],
                "sigma_min": self.sigma["max_err_db_min"]}
        if self.selection is not None:
            out["selection"] = self.selection.summary()
        out.update(self._design_summary())
        if self.closed_loop is not None:
            out["closed_loop"] = self.closed_loop.summary()
        if self.campaign is not None:
            out["campaign"] = self.campaign
        out["timing"] = dict(self.timing)
        return to_jsonable(out)

    def _design_summary(self) -> dict:
        out: dict[str, Any] = {}
        for key, d in (("design_thesis_parameters", self.thesis_design),
                       ("design", self.design)):
            if d is None:
                continue
            out[key] = {"eps": d.params.get("eps"), "rho": d.params.get("rho"),
                        "mu": d.params.get("mu"), "certified": bool(d.spr.certified),
                        "notes": list(d.notes),
                        "margins_reduced": None if d.margins is None
                        else d.margins.to_summary()["margins"],
                        "fastest_observer_pole": float(np.abs(np.linalg.eigvals(
                            d.plant.A - d.L_rho @ d.plant.C)).max())}
        if self.pz is not None:
            out["fig4_8"] = {"max_real_pole": float(self.pz["poles"].real.max()),
                             "zeros": [[z.real, z.imag] for z in self.pz["zeros"]]}
        if self.loop is not None:
            out["full_order_loop"] = self.loop.summary()
        return out


@contextmanager
def _timed(timing: dict, stage: str):
    t0 = time.perf_counter()
    yield
    timing[stage] = timing.get(stage, 0.0) + time.perf_counter() - t0


#: The airframes of :func:`build_stage`: their parameters and default flight condition
#: ``(V0 ft/s, h0 ft)``. ``three-wing`` is the 3-wing VFA of :mod:`vfa.model` in 3-panel form,
#: trimmed by the 3-wing model's rule (:func:`vfa.model.flex.three_wing.three_wing_trim`).
AIRFRAMES = {"vulture": (34.6, 66_000.0), "three-wing": (30.0, 40_000.0)}


def build_stage(n_panels: int, V0: float | None = None, h0: float | None = None,
                airframe: str = "vulture", eta0: float = math.radians(10.0),
                **changes) -> tuple[FlexModel, FlexTrim, FlexLinearization, dict]:
    """Stage 1 (model, trim, linearization) with its timing (``build``, ``trim``,
    ``linearize``); ``V0, h0`` default to the airframe's (:data:`AIRFRAMES`), ``eta0`` (rad)
    is the held dihedral of the ``three-wing`` trim."""
    if airframe not in AIRFRAMES:
        raise ValueError(f"unknown airframe {airframe!r}; choose one of {sorted(AIRFRAMES)}")
    V0 = AIRFRAMES[airframe][0] if V0 is None else V0
    h0 = AIRFRAMES[airframe][1] if h0 is None else h0
    if airframe == "three-wing" and n_panels != 3:
        raise ValueError(f"the three-wing airframe is the 3-panel model: use --panels 3, got "
                         f"{n_panels}")
    timing: dict = {}
    with _timed(timing, "build"):
        params = (three_wing_parameters() if airframe == "three-wing"
                  else vulture_parameters(n_panels))
        m = build_flex_model(dataclasses.replace(params, **changes) if changes else params)
    with _timed(timing, "trim"):
        tp = (three_wing_trim(m, eta0, V0, h0) if airframe == "three-wing" else
              trim_flex(m, V0, h0, groups=standard_groups(m.layout), free=("alpha", "T", "de")))
    with _timed(timing, "linearize"):
        lin = linearize_flex(m, tp)
    return m, tp, lin, timing


def design_rule(P, cfg: WorkflowConfig) -> RD1Design:
    """The workflow's design of plant ``P``: rd1 with the thesis' numbers (stage 4), the
    thesis' eps when it certifies, else the smallest certifiable eps."""
    d = _design(P, cfg, eps=cfg.eps)
    return d if d.spr.certified else _design(P, cfg, eps_rule="min_certified")


def _design(P, cfg: WorkflowConfig, **rule) -> RD1Design:
    C_deg = P.C * (180.0 / np.pi)          # the outputs in deg, deg/s, deg s (thesis units)
    Q = cfg.Q_output * C_deg.T @ C_deg
    return design_spr(P, Q=Q, R=cfg.R, mu=cfg.mu, rho=cfg.rho, squaring_lqr=True, **rule)


def run_workflow(cfg: WorkflowConfig) -> WorkflowResult:
    """All stages of the module docstring."""
    res = WorkflowResult(config=cfg)
    m, tp, lin, t_model = build_stage(cfg.n_panels, cfg.V0, cfg.h0)
    res.model, res.trim, res.lin = m, tp, lin
    res.timing.update({f"model_{k}": v for k, v in t_model.items()})
    res.timing["model"] = sum(t_model.values())
    with _timed(res.timing, "reduction"):
        res.models = dm = design_models(m, lin)
        res.reduction = balanced_reduction(dm.antisymmetric, order=cfg.order,
                                           method=cfg.method)
    with _timed(res.timing, "reduction_sigma"):
        res.sigma = sigma_comparison(dm.antisymmetric, res.reduction.reduced,
                                     default_grid(200))
    with _timed(res.timing, "selection"):
        res.selection = select_outputs(sensor_model(res.reduction.reduced, dm),
                                       candidates=candidate_outputs(dm),
                                       required=cfg.required_outputs,
                                       min_outputs=cfg.min_outputs)
    P = res.selection.plant
    with _timed(res.timing, "design"):
        res.thesis_design = _design(P, cfg, eps=cfg.eps)
        res.design = (res.thesis_design if res.thesis_design.spr.certified
                      else _design(P, cfg, eps_rule="min_certified"))
    res.timing["certificate"] = _certificate_time(res.design)
    with _timed(res.timing, "analysis"):
        res.pz = poles_zeros(res.design)
        res.loop = full_order_loop(res.design, dm, res.selection.names)
    if cfg.closed_loop:
        from .closed_loop import run_btt

        with _timed(res.timing, "closed_loop"):
            res.closed_loop = run_btt(res, **cfg.closed_loop_options)
    if cfg.campaign_lambdas:
        from .campaign import lambda_campaign

        keep = ("t_final", "dt", "tip_ft", "build_dir")
        opts = {k: v for k, v in cfg.closed_loop_options.items() if k in keep}
        with _timed(res.timing, "campaign"):
            res.campaign = lambda_campaign(res, cfg.campaign_lambdas,
                                           workers=cfg.campaign_workers, **opts)
    return res


def _certificate_time(design: RD1Design) -> float:
    """Time of re-checking the design's SPR certificate alone (``check_spr``)."""
    P = design.plant
    t0 = time.perf_counter()
    check_spr(P.A, design.L_rho, P.C, design.Bbar1, design.S, design.P)
    return time.perf_counter() - t0
