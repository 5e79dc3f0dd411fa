"""Oracle factory: ``make_oracle(kind, design_or_tables, **options)`` builds the NumPy law
of sessions 1-3 (``tests/oracles``: baseline, rd1, rd2, rd3 written directly from the thesis
in NumPy), an implementation independent of the product's CasADi laws
(``vfa.controller.runtime``), with the same options as ``make_controller``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields
from typing import Any

import numpy as np
from vfa.controller.runtime.config import RD1Config, RD2Config, RD3Config
from vfa.controller.runtime.schedule import GainSchedule

from .base import as_schedule
from .baseline import BaselineController
from .gains import (  # noqa: F401
    FixedMatrices,
    LawMatrices,
    ScheduledMatrices,
    law_matrices_from_dict,
    law_matrices_from_record,
    schedule_from_table,
)
from .rd1 import RD1Controller
from .rd2 import RD2Controller
from .rd3 import RD3Controller

__all__ = ["make_oracle", "KINDS", "LawMatrices"]

KINDS = ("baseline", "rd1", "rd2", "rd3")
_CLASSES = {"baseline": BaselineController, "rd1": RD1Controller, "rd2": RD2Controller,
            "rd3": RD3Controller}
_CONFIGS = {"rd1": RD1Config, "rd2": RD2Config, "rd3": RD3Config}
GAMMA = {"rd1": ("gamma_theta", "gamma_lambda"), "rd2": ("gamma_omega", "gamma_psi"),
         "rd3": ("gamma_omega", "gamma_phi")}
_INIT = {"rd1": ("Theta0", "Lambda0"), "rd2": ("Omega0", "psi0"), "rd3": ("Omega0", "Phi0")}


def _schedule(design_or_tables: Any, table_design: str):
    if isinstance(design_or_tables, GainSchedule):          # the product's schedule record
        g = design_or_tables
        return (ScheduledMatrices(g.grid, g.points) if g.scheduled
                else FixedMatrices(g.reference))
    if hasattr(design_or_tables, "points") and hasattr(design_or_tables, "designs"):
        return schedule_from_table(design_or_tables, table_design)
    if isinstance(design_or_tables, dict):
        return as_schedule(law_matrices_from_dict(design_or_tables))
    if isinstance(design_or_tables, Sequence) and not isinstance(design_or_tables, str):
        pairs = sorted(((float(e), law_matrices_from_record(r)) for e, r in design_or_tables),
                       key=lambda p: p[0])
        return ScheduledMatrices(tuple(e for e, _ in pairs), tuple(r for _, r in pairs))
    return as_schedule(design_or_tables)


def _rd1_projection(ref) -> dict[str, float]:
    b = dict(ref.bounds or {})
    th = b.get("Theta_max")
    if th is None:
        raise ValueError("projection=True needs Theta_max in the design bounds (Assumption 4.6);"
                         " pass projection={'Theta': bound, ...} instead")
    out = {"Theta": float(th)}
    lam_min = b.get("Lambda_min")
    if lam_min:
        out["Lambda"] = 1.0 / float(lam_min)
    return out


def make_oracle(kind: str, design_or_tables: Any, **options: Any):
    """Build a run-time controller (see the module docstring).

    Raises
    ------
    ValueError
        Unknown ``kind``, unknown option, or a design lacking what the law needs.
    """
    if kind not in _CLASSES:
        raise ValueError(f"unknown controller kind {kind!r}; expected one of {KINDS}")
    table_design = options.pop("table_design", "rd1" if kind == "baseline" else kind)
    gains = _schedule(design_or_tables, table_design)
    names = options.pop("names", None)
    if kind == "baseline":
        if options:
            raise ValueError(f"baseline controller takes no options, got {sorted(options)}")
        return BaselineController(gains, names=names)
    init = {k: options.pop(k) for k in _INIT[kind] if k in options}
    if "gamma" in options:  # every adaptation gain of the law = gamma I
        g = float(options.pop("gamma"))
        for f in GAMMA[kind]:
            options.setdefault(f, g)
    cfg_cls = _CONFIGS[kind]
    cfg = options.pop("config", None)
    proj = options.get("projection")
    if proj is True:
        if kind != "rd1":
            raise ValueError("projection=True (bounds from the design) is only defined for rd1;"
                             " pass projection={component: bound}")
        options["projection"] = _rd1_projection(gains.reference)
    elif proj is False or proj is None:
        options.pop("projection", None)
    allowed = {f.name for f in fields(cfg_cls)}
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise ValueError(f"unknown {kind} option(s) {unknown}; allowed: {sorted(allowed)}")
    if cfg is None:
        cfg = cfg_cls(**options)
    elif options:
        from dataclasses import replace

        cfg = replace(cfg, **options)
    init = {k: (None if v is None else np.asarray(v, dtype=float)) for k, v in init.items()}
    return _CLASSES[kind](gains, cfg, names=names, **init)
