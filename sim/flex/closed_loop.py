"""The bank-to-turn closed loop on the full-order evaluation model (thesis Figs. 4-10 to 4-12).

The simulator's pieces, unchanged: the law (``make_controller``: ``baseline`` and the
adaptive ``rd1`` with projection (4.56), ``Gamma = 0.01 I``), the closed-loop Functions
(:func:`vfa.sim.loop.closed_loop.closed_loop` on the plant of :mod:`.plant`), the run inputs, both
backends (:func:`vfa.sim.loop.compiled.run_compiled_loop` generates and compiles C) and the result
record; only the step is replaced by the exponential one of :mod:`.exponential` (the
full-order plant and the certified observer are far too stiff for RK4 at any useful step).

Cases (the command: roll steps, sideslip held at zero; plant units, rad):

* ``nominal``: ``Lambda* = I``, ``Theta* = 0``, the aircraft at trim;
* ``uncertain``: ``Lambda* = lambda_star I`` (thesis: a power surge of 1.5), a dihedral
  drift ``Theta*^T Phi(x_p)`` on the wing-shape functions of :mod:`.plant` (thesis: "a
  parabolic function with suitable coefficients"; ours: :data:`THETA_T`, lbf/ft and deg/ft),
  the wing starting with a parabolic dihedral of ``tip_ft`` (thesis: 10 ft at the outer wing).

Examples
--------
>>> from vfa.sim.flex.closed_loop import COMMAND_DEG
>>> COMMAND_DEG[0]
(5.0, 1.0)
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from vfa.controller.plants.plant import to_jsonable
from vfa.controller.runtime import make_controller
from vfa.model.provenance import write_json_atomic
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.compiled import run_compiled_loop
from vfa.sim.loop.plant import SimPlant
from vfa.sim.loop.run_inputs import run_inputs
from vfa.sim.loop.simulate import SimResult, result_from_run, run_python_loop
from vfa.sim.scenarios.scenario import parse_scenario

from .actuators import THESIS_OMEGA_N, THESIS_ZETA, thesis_actuators
from .exponential import ETDGroups, check_h, etd_step
from .plant import FullOrderPlant, full_order_plant_model, parabolic_dihedral

__all__ = ["COMMAND_DEG", "THETA_T", "BTTResult", "PreparedCase", "flex_scenario", "sim_plant",
           "case_plant", "build_loop", "prepare_case", "run_case", "run_btt", "tracking_metrics"]

#: Roll-angle steps (t s, deg): three steps of the bank-to-turn manoeuvre.
COMMAND_DEG = ((5.0, 1.0), (30.0, -1.0), (55.0, 0.0))
#: Theta*^T (rows: T_diff [lbf], de_diff [deg]; columns: dihedral_sym, dihedral_anti [ft]).
THETA_T = ((0.4, 0.4), (0.1, 0.1))


def flex_scenario(plant_file: Path, t_final: float, dt: float, log_dt: float = 0.05):
    """A linear-plant scenario on the design plant file (its tracked ``phi, beta``)."""
    steps = [[t, math.radians(v)] for t, v in COMMAND_DEG if t < t_final]
    return parse_scenario({
        "name": "flex-btt", "t_final": t_final, "dt": dt, "log_dt": log_dt,
        "plant": {"kind": "linear", "file": str(plant_file)},
        "commands": {"phi": {"steps": steps}, "beta": {}},
        "actuators": {"order": 2, "omega_n": THESIS_OMEGA_N, "zeta": THESIS_ZETA},
        "description": "bank-to-turn on the full-order N-panel model (thesis 4.3.2)"},
        source="flex-btt")


def sim_plant(pm: FullOrderPlant, lam: float, theta_t, x0_phys: np.ndarray | None = None
              ) -> SimPlant:
    """The plant with its run parameters (``Lambda* = lam I``, ``Theta*^T``) and start."""
    p = pm.param_layout.pack({"Lambda": lam * np.eye(pm.m), "ThetaT": np.asarray(theta_t),
                              "omega_n": THESIS_OMEGA_N, "zeta": THESIS_ZETA,
                              "env_lo": pm.envelope.lo, "env_hi": pm.envelope.hi})
    nx = len(pm.plant_states)
    x0 = np.zeros(nx + pm.actuator.n_states)
    if x0_phys is not None:
        mf = pm.modal
        x0[: mf.V.shape[0]] = mf.Vinv @ x0_phys[mf.core]
        x0[mf.V.shape[0]: nx] = x0_phys[mf.ignorable]
    return SimPlant(model=pm, p=p, x0=x0, meta={"plant": "flex full-order evaluation model"})


def build_loop(pm: FullOrderPlant, law, dt: float):
    """The closed loop of ``pm`` and ``law`` with the exponential step for ``dt`` (the law's
    :class:`~vfa.controller.runtime.law.LinearPart`, its observer ``A_o``, is the dense
    group)."""
    if law.sample is not None or law.exponential or law.linear is None:
        raise ValueError(f"law {law.name!r} has held or exponential components or no constant "
                         "linear observer part; the flex step supports fixed-gain baseline "
                         "and rd1 laws")
    cl = closed_loop(pm, law)
    cl_N = closed_loop(dataclasses.replace(pm, modal_linear=False), law.rest_law())
    nx = len(pm.plant_states) + pm.actuator.n_states
    xm = nx + law.layout.indices([law.linear.component])
    groups = ETDGroups.build(pm.modal, 0, xm, np.asarray(law.linear.A, dtype=float), dt)
    return dataclasses.replace(cl, step=etd_step(cl_N.rhs, cl.state_layout.size, groups)), \
        groups


@dataclass(eq=False)
class PreparedCase:
    """Everything one run needs, built once: the scenario, law, plant, closed loop (with
    its exponential step) and the run inputs (``ri.p`` carries ``Lambda*`` and ``Theta*``:
    run-time parameters of the compiled library)."""

    scenario: object
    law: object
    plant: SimPlant
    loop: object
    inputs: object
    plant_model: FullOrderPlant

    def with_case(self, res, case: str, lam_star: float = 1.5,
                  tip_ft: float = 10.0) -> PreparedCase:
        """The same law and compiled loop on another case (only the run parameters and the
        initial state change: no new closed loop, no new library)."""
        plant = case_plant(res, self.plant_model, case, lam_star, tip_ft)
        ri = run_inputs(self.scenario, plant, self.law)
        return dataclasses.replace(self, plant=plant, inputs=ri)

    def run(self, backend: str, build_dir=None) -> SimResult:
        """Run it on ``backend`` (``compiled``: generated C, built once per content hash)."""
        cl, ri = self.loop, self.inputs
        out = (run_compiled_loop(cl, ri, build_dir) if backend == "compiled"
               else run_python_loop(cl, ri))
        return result_from_run(self.scenario, self.law, self.plant, cl, ri, out, backend)


def case_plant(res, pm: FullOrderPlant, case: str, lam_star: float = 1.5,
               tip_ft: float = 10.0) -> SimPlant:
    """The simulator plant of ``case``: ``nominal`` or ``uncertain`` (module docstring)."""
    if case == "nominal":
        return sim_plant(pm, 1.0, np.zeros((2, 2)))
    if case == "uncertain":
        return sim_plant(pm, lam_star, THETA_T, parabolic_dihedral(res.model, tip_ft))
    raise ValueError(f"unknown case {case!r}; cases: nominal, uncertain")


def prepare_case(res, kind: str, case: str, t_final: float, dt: float,
                 lam_star: float = 1.5, tip_ft: float = 10.0,
                 plant_file: Path | None = None,
                 pm: FullOrderPlant | None = None, design=None,
                 law_options: dict | None = None) -> PreparedCase:
    """One run's pieces: ``kind`` in ``baseline, rd1``; ``case`` in ``nominal, uncertain``
    (``pm``: the plant model to use; built from ``res`` when omitted. Build it once per
    workflow: its modal form is an eigendecomposition whose last bits may differ between
    calls, and any difference is a different library). ``design``: another design than
    ``res.design`` (e.g. the clairvoyant's); ``law_options``: added to the law's options
    (e.g. ``gamma``).
    """
    d = res.design if design is None else design
    if pm is None:
        pm = full_order_plant_model(res.model, res.models, res.selection.names,
                                    thesis_actuators())
    plant = case_plant(res, pm, case, lam_star, tip_ft)
    opts = {} if kind == "baseline" else {"projection": {"Theta": 10.0, "Lambda": 10.0}}
    law = make_controller(kind, d, **opts, **(law_options or {}))
    if plant_file is None:
        plant_file = Path(tempfile.mkdtemp(prefix="vfa-flex-")) / "plant_reduced.json"
        write_json_atomic(plant_file, d.plant.to_dict())
    sc = flex_scenario(plant_file, t_final, dt)
    cl, groups = build_loop(pm, law, dt)
    ri = run_inputs(sc, plant, law)
    check_h(groups, ri.h)
    return PreparedCase(scenario=sc, law=law, plant=plant, loop=cl, inputs=ri, plant_model=pm)


def run_case(res, kind: str, case: str, t_final: float, dt: float, backend: str,
             lam_star: float = 1.5, tip_ft: float = 10.0, build_dir=None,
             plant_file: Path | None = None) -> SimResult:
    """One run: ``kind`` in ``baseline, rd1``; ``case`` in ``nominal, uncertain``."""
    return prepare_case(res, kind, case, t_final, dt, lam_star, tip_ft,
                        plant_file).run(backend, build_dir)


def tracking_metrics(r: SimResult) -> dict:
    """Tracking and actuator numbers of one run (degrees, lbf)."""
    e = np.degrees(r.z[:, 0] - r.z_cmd[:, 0])
    late = r.t >= COMMAND_DEG[0][0] + 10.0
    return to_jsonable({
        "diverged": r.diverged, "reason": r.reason, "t_end": r.t_end,
        "rms_roll_error_deg": float(np.sqrt(np.mean(e**2))),
        "max_roll_error_deg_after_15s": float(np.abs(e[late]).max()) if np.any(late) else None,
        "max_abs_beta_deg": float(np.degrees(np.abs(r.z[:, 1]).max())),
        "max_abs_T_diff_lbf": float(np.abs(r.delta[:, 0]).max()),
        "max_abs_de_diff_deg": float(np.abs(r.delta[:, 1]).max()),
        "max_abs_tail_rate_deg_s": float(np.abs(r.delta_rate[:, 1]).max()),
        "wall_time_s": r.wall_time, "cpu_time_s": r.extra.get("cpu_time"),
        "real_time_factor": r.t_end / max(r.wall_time, 1e-12), "dt": r.dt,
        "backend": r.extra.get("backend")})


@dataclass(eq=False)
class BTTResult:
    """The runs of :func:`run_btt` keyed by ``(case, kind)``."""

    runs: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return to_jsonable({"options": self.options,
                            "runs": {f"{case}/{kind}": tracking_metrics(r)
                                     for (case, kind), r in self.runs.items()}})


def run_btt(res, t_final: float = 80.0, dt: float = 0.01, backend: str = "compiled",
            cases=("nominal", "uncertain"), kinds=("baseline", "rd1"), build_dir=None,
            lam_star: float = 1.5, tip_ft: float = 10.0) -> BTTResult:
    """Stage 6 of the workflow: every case with every law."""
    out = BTTResult(options={"t_final": t_final, "dt": dt, "backend": backend,
                             "lambda_star": lam_star, "tip_ft": tip_ft,
                             "theta_T": THETA_T, "command_deg": COMMAND_DEG})
    pm = full_order_plant_model(res.model, res.models, res.selection.names, thesis_actuators())
    res.plant_model = pm               # the campaign reuses it (and so the compiled libraries)
    with tempfile.TemporaryDirectory(prefix="vfa-flex-") as tmp:
        pf = Path(tmp) / "plant_reduced.json"
        write_json_atomic(pf, res.design.plant.to_dict())
        for kind in kinds:
            base = prepare_case(res, kind, cases[0], t_final, dt, lam_star, tip_ft, pf, pm)
            res.prepared[kind] = base      # the campaign reuses the loop (and its library)
            for case in cases:
                prep = base if case == cases[0] else base.with_case(res, case, lam_star, tip_ft)
                out.runs[(case, kind)] = prep.run(backend, build_dir)
    return out
