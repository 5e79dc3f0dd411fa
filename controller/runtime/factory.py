"""``make_controller(kind, design_or_tables, **options)`` - the one entry point.

``kind`` in ``baseline, rd1, rd2, rd3``. ``design_or_tables`` is

- a design record (D1's ``RD1Design``, D2's ``RdDesign``, or a :class:`~.gains.LawMatrices`):
  fixed gains;
- a design's JSON OUT dict (``record.to_dict()``): fixed gains;
- a schedule: D2's ``GainTable`` (``tables.json``; the design ``table_design=`` - default
  ``kind``, ``"rd1"`` for the baseline - over the ``etadot0 = 0`` slice), a
  :class:`~.gains.ScheduledMatrices`, any object with ``at(eta)`` and ``reference`` returning
  ``LawMatrices``, or a sequence of ``(eta, record)`` pairs; all interpolated linearly in the
  measured absolute dihedral ``eta`` [rad], clamped at the table ends.

``options``: ``config=`` (an ``RD1Config``/``RD2Config``/``RD3Config``) or its fields as
keywords (e.g. ``gamma_theta=0.1, sigma=1e-3, projection={"Theta": 40.0}``),
``projection=True`` (bounds from the design's a-priori bounds, see below), ``names=``
(``{"y_names": ..., "z_names": ..., "u_names": ...}``) and initial parameters
(``Theta0``/``Lambda0``, ``Omega0``/``psi0``, ``Omega0``/``Phi0``).

``projection=True`` (rd1 only) uses ``Theta_max`` and ``Lambda_max`` of the design's
``bounds``/``params`` (Assumptions 4.5, 4.6): ``Theta`` columns are bounded by
``Theta_max`` and ``Lambda`` (the estimate of :math:`\\Lambda^{*-1}`) by
``1 / Lambda_min`` if given, else not projected.

Examples
--------
>>> import numpy as np
>>> M = LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.array([[1.0], [0.0]]),
...                 C=np.eye(2), Bz=np.array([[0.0], [-1.0]]), K=np.ones((1, 2)),
...                 L=np.eye(2), S=np.eye(2), Rinv=np.eye(2), d=1)
>>> make_controller("rd1", M, gamma_theta=0.5).config.gamma_theta
0.5
>>> make_controller("baseline", [(0.1, M), (0.2, M)]).name
'baseline+sched'
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields
from typing import Any

import numpy as np

from .base import as_schedule
from .baseline import BaselineController
from .config import RD1Config, RD2Config, RD3Config
from .gains import (
    LawMatrices,
    ScheduledMatrices,
    law_matrices_from_dict,
    law_matrices_from_record,
    schedule_from_table,
)
from .rd1 import RD1Controller
from .rd2 import RD2Controller
from .rd3 import RD3Controller

__all__ = ["make_controller", "KINDS", "LawMatrices"]

KINDS = ("baseline", "rd1", "rd2", "rd3")
_CLASSES = {"baseline": BaselineController, "rd1": RD1Controller, "rd2": RD2Controller,
            "rd3": RD3Controller}
_CONFIGS = {"rd1": RD1Config, "rd2": RD2Config, "rd3": RD3Config}
_INIT = {"rd1": ("Theta0", "Lambda0"), "rd2": ("Omega0", "psi0"), "rd3": ("Omega0", "Phi0")}


def _schedule(design_or_tables: Any, table_design: str):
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


def make_controller(kind: str, design_or_tables: Any, **options: Any):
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
