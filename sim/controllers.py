"""Which controller a scenario runs: design (``vfa.controller``) + law
(``vfa.controller.runtime.make_controller``), for any registered kind.

* Linear plant (``[plant] kind = "linear"``, e.g. (4.43)/(4.44) for Figs. 4-5): the kind's
  design on the scenario's PLANT.json with the parameters of its ``[design.<kind>]`` table
  (the design function's documented defaults without one). ``baseline`` is the
  observer-based controller of the plant's own design (rd1: the L_rho observer).
* Nonlinear VFA, Figs. 5-1 / 6-1: the design plant (5.31)/(6.89) of the reference trim with
  the tables' parameters (``vfa.controller.tables.design_point``), or a gain schedule
  (``tables.json`` of ``vfa tables``): ``rdN`` on the design plant with the actuator model of
  relative degree ``N`` (rd1: "pretends the actuator dynamics is not present", rd2: first
  order 1 s, rd3: second order 1 rad/s, 0.7); ``baseline`` is the observer-based controller
  of the scenario's chapter (actuator order 1: the rd2 design; 2: rd3; 0: rd1).

A design record (``vfa design ... --out D.json``, :func:`vfa.controller.designs.load_design`)
can be given instead: it is used as it is.

Examples
--------
>>> design_for("baseline", actuator_order=2, plant_kind="nonlinear")
'rd3'
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vfa.controller.designs import DESIGNS
from vfa.controller.runtime import KINDS, Law, make_controller
from vfa.controller.runtime.schedule import GainSchedule
from vfa.controller.schedule import load_tables
from vfa.controller.tables import design_point
from vfa.model import build_model

from .plant import load_plant_file, reference_trim
from .scenario import Scenario

__all__ = ["CONTROLLER_KINDS", "design_for", "build_design", "schedule_from_tables",
           "build_controller", "RD3_SIM_OPTIONS"]

#: The registered controller kinds (CLI choices).
CONTROLLER_KINDS = tuple(KINDS)
#: rd3 on the nonlinear VFA (sim/DEBUG_rd3.md): the Psi_2/Psi_3 rows on the integral errors
#: held at their true value 0 and a 0.1 1/s leak on e_y0 (runtime choices 9, 10); scenario
#: key ``gamma_rd3`` (default: the common ``gamma``) because rd3's adaptive loop gain is
#: gamma |xi|^2 behind the tuner lag (unstable at an equilibrium for gamma = 1000).
#: Every law has such a key (``gamma_rd1``, ``gamma_rd2``, ``gamma_rd3``): the law's own
#: gain, else the scenario's common ``gamma``. The tuner time scale g = 1 + mu |xi|^2
#: (6.83) with mu = 0.1 (the thesis' mu of (6.84) is ~4e5 gamma, too stiff for RK4; with
#: mu = 0 fig6-1b leaves the envelope at 69.5 s, with 0.1 all three Fig. 6-1 cases stay
#: bounded for 600 s, with 1 fig6-1c leaves it at 65.8 s: sim/NOTES.md section 9).
RD3_SIM_OPTIONS = {"known_wz_zero": True, "ey0_leak": 0.1, "mu_xi": 0.1, "mu_nu": 0.1}
#: Design of the VFA baseline per true actuator order.
_VFA_BASELINE = {0: "rd1", 1: "rd2", 2: "rd3"}


def design_for(kind: str, actuator_order: int, plant_kind: str) -> str:
    """The design controller ``kind`` uses on a scenario (see the module docstring)."""
    if kind not in KINDS:
        raise ValueError(f"unknown controller {kind!r}; choose one of {list(KINDS)}")
    r = KINDS[kind].relative_degree
    if r is not None:
        return f"rd{r}"
    return _VFA_BASELINE[actuator_order] if plant_kind == "nonlinear" else "rd1"


def _vfa_point(sc: Scenario, model: Any | None) -> dict[str, Any]:
    m = model if model is not None else build_model(sc.plant.variant)
    tp, lin = reference_trim(m, sc.plant.eta0_deg, sc.plant.etadot0_deg_s)
    return {"A6": lin.A6, "B6": lin.B6, "x0": tp.x0, "eta0_deg": sc.plant.eta0_deg,
            "etadot0_deg_s": sc.plant.etadot0_deg_s}


def build_design(sc: Scenario, kind: str, *, tables: str | Path | None = None,
                 model: Any | None = None) -> Any:
    """The design record (or gain schedule) controller ``kind`` uses on scenario ``sc``."""
    dname = design_for(kind, sc.actuators.order, sc.plant.kind)
    if sc.plant.kind == "linear":
        if tables is not None:
            raise ValueError("--tables schedules the VFA's gains; a linear plant has one design")
        params = sc.design_params.get(dname, {})
        return DESIGNS[dname](load_plant_file(sc), **params)
    if tables is not None:
        return schedule_from_tables(tables, dname)
    # the same per-point design as `vfa tables` (nominal actuators tau = 1 s / 1 rad/s, 0.7)
    return design_point(_vfa_point(sc, model), (dname,))[dname]


def schedule_from_tables(path: str | Path, dname: str) -> GainSchedule:
    """The schedule of design ``dname`` over the ``etadot0 = 0`` points of a ``tables.json``
    (``vfa tables``, content hash verified), in the measured dihedral (rad)."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"--tables {str(p)!r} does not exist (run `vfa tables` first)")
    table = load_tables(p)
    missing = [pt.eta0_deg for pt in table.points if dname not in pt.designs]
    if missing:
        raise ValueError(f"{p}: points eta0 = {missing} deg have no {dname!r} design")
    if not any(abs(pt.etadot0_deg_s) <= 1e-12 for pt in table.points):
        raise ValueError(f"{p}: no etadot0 = 0 points to schedule on")
    return GainSchedule.from_table(table, dname)


def law_options(sc: Scenario, kind: str, **opts: Any) -> dict[str, Any]:
    """The law options of ``kind`` on scenario ``sc``: ``[controller]`` merged under
    ``opts``, the law's own ``gamma_<kind>``, the VFA's rd3 defaults."""
    options = {**sc.controller_options, **opts}
    own = {k: options.pop(f"gamma_{k}", None) for k in KINDS}
    if own.get(kind) is not None and "gamma" not in opts:  # an explicit --gamma wins
        options["gamma"] = float(own[kind])
    if kind == "rd3" and sc.plant.kind == "nonlinear":
        for k, v in RD3_SIM_OPTIONS.items():
            options.setdefault(k, v)
    if not options.get("sigma"):
        options.pop("sigma", None)
    if KINDS[kind].config is None:
        options = {k: v for k, v in options.items() if k == "names"}
    return options


def build_controller(sc: Scenario, kind: str, *, tables: str | Path | None = None,
                     model: Any | None = None, design: Any | None = None, **opts: Any) -> Law:
    """Law ``kind`` for scenario ``sc`` (``design``: a record or schedule to use instead of
    the scenario's own design)."""
    if design is None:
        design = build_design(sc, kind, tables=tables, model=model)
    return make_controller(kind, design, **law_options(sc, kind, **opts))

