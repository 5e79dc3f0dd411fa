"""Which controller a scenario runs: design (``vfa.controller``) + run-time law
(``vfa.controller.runtime.make_controller``).

* Linear plant (4.44), Figs. 4-5: the chapter-4 SPR/LTR design on the nominal (4.43) with
  the thesis' parameters (``CH4_THESIS_PARAMS``: Q = diag(1, 1, .01, .01, .01), R = 10,
  eps = 10, rho = 5, the unstated shift 0.2 inside R^-1, Q_I = 80 I; see the spec);
  ``baseline`` is that design without adaptation (L_rho observer), ``rd1`` adds (4.9)-(4.11).
* Nonlinear plant, Figs. 5-1 / 6-1: the design plant (5.31)/(6.89) of the reference trim,
  or a gain schedule (``tables.json`` of ``vfa tables``) when ``tables`` is given:
  ``rd1`` on the actuator-free plant ("pretends the actuator dynamics is not present"),
  ``rd2`` on the first-order-actuator plant (tau = 1 s), ``rd3`` on the second-order plant
  (omega_n = 1 rad/s, zeta = 0.7); ``baseline`` is the observer-based controller of the
  scenario's chapter (rd2 design for first-order actuators, rd3 for second order).

Examples
--------
>>> design_kind_for("baseline", actuator_order=2, plant_kind="nonlinear")
('rd3', 'second')
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .scenario import Scenario

__all__ = ["CONTROLLER_KINDS", "CH4_THESIS_PARAMS", "design_kind_for", "build_design",
           "schedule_from_tables", "build_controller"]

CONTROLLER_KINDS = ("baseline", "rd1", "rd2", "rd3")
#: Section 4.3.1 design parameters (spec: thesis-reproduction.md, chapter 4 table).
CH4_THESIS_PARAMS: dict[str, Any] = {
    "Q": [1.0, 1.0, 0.01, 0.01, 0.01], "R": 10.0, "eps": 10.0, "rho": 5.0, "shift": 0.2,
    "QI": 80.0,
}
_ACT = {"rd1": "none", "rd2": "first", "rd3": "second"}
#: The scenario/CLI option ``gamma`` sets every adaptation gain of the law to ``gamma I``.
GAMMA_FIELDS = {"rd1": ("gamma_theta", "gamma_lambda"), "rd2": ("gamma_omega", "gamma_psi"),
                "rd3": ("gamma_omega", "gamma_phi")}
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


def design_kind_for(kind: str, actuator_order: int, plant_kind: str) -> tuple[str, str]:
    """``(design name, design actuator model)`` for controller ``kind`` on a scenario."""
    if kind not in CONTROLLER_KINDS:
        raise ValueError(f"unknown controller {kind!r}; choose one of {list(CONTROLLER_KINDS)}")
    if plant_kind == "linear-4.44":
        if kind not in ("baseline", "rd1"):
            raise ValueError(f"controller {kind!r} needs actuator dynamics in the design; the "
                             "chapter-4 plant (4.44) has baseline and rd1 only")
        return "rd1", "none"
    if kind == "baseline":
        d = "rd2" if actuator_order == 1 else "rd3"
        return d, _ACT[d]
    return kind, _ACT[kind]


def _reference_point(sc: Scenario, model: Any | None) -> dict[str, Any]:
    from vfa.model import build_model

    from .plant import reference_trim

    m = model if model is not None else build_model(sc.plant.variant)
    tp, lin = reference_trim(m, sc.plant.eta0_deg, sc.plant.etadot0_deg_s)
    return {"A6": lin.A6, "B6": lin.B6, "x0": tp.x0, "eta0_deg": sc.plant.eta0_deg,
            "etadot0_deg_s": sc.plant.etadot0_deg_s}


def build_design(sc: Scenario, kind: str, *, tables: str | Path | None = None,
                 model: Any | None = None) -> Any:
    """The design record (or gain schedule) controller ``kind`` uses on scenario ``sc``."""
    import vfa.controller.tables  # noqa: F401  (registers rd2, rd3 into DESIGNS)
    from vfa.controller.designs import DESIGNS

    dname, act = design_kind_for(kind, sc.actuators.order, sc.plant.kind)
    if sc.plant.kind == "linear-4.44":
        from vfa.controller.plants import thesis_plant_4_43

        return DESIGNS["rd1"](thesis_plant_4_43(), **CH4_THESIS_PARAMS)
    if tables is not None:
        return schedule_from_tables(tables, dname)
    if dname not in DESIGNS:
        raise RuntimeError(f"design {dname!r} is not registered in vfa.controller.designs "
                           f"(have {sorted(DESIGNS)})")
    from vfa.controller.tables import design_point

    # the same per-point design as `vfa tables` (nominal actuators tau = 1 s / 1 rad/s, 0.7)
    return design_point(_reference_point(sc, model), (dname,))[dname]


def schedule_from_tables(path: str | Path, dname: str) -> list[tuple[float, Any]]:
    """``[(eta0 [rad], design record), ...]`` of design ``dname`` at the ``etadot0 = 0``
    points of a ``tables.json`` (``vfa tables``): the schedule in the measured dihedral."""
    from vfa.controller.designs import design_from_dict
    from vfa.controller.schedule import load_tables

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"--tables {str(p)!r} does not exist (run `vfa tables` first)")
    points = [{"eta0_deg": pt.eta0_deg, "etadot0_deg_s": pt.etadot0_deg_s,
               "designs": dict(pt.designs)} for pt in load_tables(p).points]
    pairs = []
    for pt in points:
        if abs(float(pt.get("etadot0_deg_s", 0.0))) > 1e-12:
            continue
        if dname not in pt.get("designs", {}):
            raise ValueError(f"{p}: point eta0 = {pt.get('eta0_deg')} deg has no {dname!r} "
                             f"design (has {sorted(pt.get('designs', {}))})")
        pairs.append((math.radians(float(pt["eta0_deg"])), design_from_dict(pt["designs"][dname])))
    if not pairs:
        raise ValueError(f"{p}: no etadot0 = 0 points to schedule on")
    return sorted(pairs, key=lambda e: e[0])


def build_controller(sc: Scenario, kind: str, *, tables: str | Path | None = None,
                     model: Any | None = None, design: Any | None = None, **opts: Any) -> Any:
    """Run-time controller ``kind`` for scenario ``sc`` (scenario ``[controller]`` options
    merged under ``opts``)."""
    try:
        from vfa.controller.runtime import make_controller
    except ImportError as exc:
        raise RuntimeError(f"the run-time controllers (vfa.controller.runtime.make_controller) "
                           f"are not available: {exc}") from None
    if design is None:
        design = build_design(sc, kind, tables=tables, model=model)
    options = {**sc.controller_options, **opts}
    own_gamma = {k: options.pop(f"gamma_{k}", None) for k in GAMMA_FIELDS}
    if kind == "rd3":
        for k, v in RD3_SIM_OPTIONS.items():
            options.setdefault(k, v)
    if own_gamma.get(kind) is not None and "gamma" not in opts:  # an explicit --gamma wins
        options["gamma"] = float(own_gamma[kind])
    if not options.get("sigma"):
        options.pop("sigma", None)
    if kind == "baseline":
        options = {k: v for k, v in options.items() if k == "names"}
    elif "gamma" in options:
        g = float(options.pop("gamma"))
        for f in GAMMA_FIELDS[kind]:
            options.setdefault(f, g)
    return make_controller(kind, design, **options)
