"""``make_controller(kind, design_or_tables, **options)`` - the one entry point to a law.

``kind`` is a registered kind (:mod:`.registry`). ``design_or_tables`` is a design record
(``RD1Design``, ``RdDesign``, a :class:`~.gains.LawMatrices` or a record's JSON dict: fixed
gains) or a schedule (a :class:`~.schedule.GainSchedule`, a ``GainTable`` of ``tables.json``
with ``table_design=`` (default: the kind, ``rd1`` for the baseline), or ``(eta, record)``
pairs), interpolated linearly in the measured absolute dihedral.

``options``: ``config=`` (the kind's configuration record) or its fields as keywords (e.g.
``gamma_theta=0.1, sigma=1e-3, projection={"Theta": 40.0}``), ``projection=True`` (rd1:
bounds from the design's a-priori bounds ``Theta_max``, ``Lambda_min``), ``gamma=`` (every
adaptation gain of the law), ``names=`` and the kind's initial values (``Theta0``, ...).
Unknown options are refused, naming the allowed ones.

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
>>> make_controller("rd1", M, rhoo=9)
Traceback (most recent call last):
...
ValueError: unknown rd1 option(s) ['rhoo']; allowed: ['Lambda0', 'Theta0', 'adapt', 'config', \
'gamma', 'gamma_lambda', 'gamma_theta', 'lambda_sign', 'names', 'proj_eps', 'projection', \
'regressor', 'sigma', 'table_design']
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any

import numpy as np
from vfa.model.sxlock import sx_locked

from .gains import LawMatrices
from .law import Law
from .registry import KINDS
from .schedule import as_schedule

__all__ = ["make_controller", "LawMatrices"]


def _rd1_projection(ref: LawMatrices) -> dict[str, float]:
    b = dict(ref.bounds or {})
    th = b.get("Theta_max")
    if th is None:
        raise ValueError("projection=True needs Theta_max in the design bounds (Assumption 4.6);"
                         " pass projection={'Theta': bound, ...} instead")
    out = {"Theta": float(th)}
    if b.get("Lambda_min"):
        out["Lambda"] = 1.0 / float(b["Lambda_min"])
    return out


def _config(kind, options: dict[str, Any], ref: LawMatrices):
    """The kind's configuration record from ``options`` (consumed)."""
    cfg = options.pop("config", None)
    if "gamma" in options:
        g = float(options.pop("gamma"))
        for f in kind.gamma_fields:
            options.setdefault(f, g)
    proj = options.get("projection")
    if proj is True:
        if kind.name != "rd1":
            raise ValueError("projection=True (bounds from the design) is only defined for rd1;"
                             " pass projection={component: bound}")
        options["projection"] = _rd1_projection(ref)
    elif proj is False or proj is None:
        options.pop("projection", None)
    if kind.config is None:
        return None
    return replace(cfg, **options) if cfg is not None else kind.config(**options)


@sx_locked
def make_controller(kind: str, design_or_tables: Any, **options: Any) -> Law:
    """Build the law ``kind`` (see the module docstring).

    Raises
    ------
    ValueError
        Unknown kind or option, or a design lacking what the law needs.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown controller kind {kind!r}; expected one of {list(KINDS)}")
    k = KINDS[kind]
    allowed = {"names", "table_design", *k.initial_values}
    if k.config is not None:
        allowed |= {"config", "gamma", *(f.name for f in fields(k.config))}
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise ValueError(f"unknown {kind} option(s) {unknown}; allowed: {sorted(allowed)}")
    table_design = options.pop("table_design", "rd1" if k.relative_degree is None else kind)
    schedule = as_schedule(design_or_tables, table_design)
    names = options.pop("names", None)
    init = {n: np.asarray(options.pop(n), dtype=float) for n in k.initial_values
            if n in options and options[n] is not None}
    for n in k.initial_values:
        options.pop(n, None)
    cfg = _config(k, options, schedule.reference)
    if k.config is None:
        return k.build(schedule, names=names)
    return k.build(schedule, cfg, names, **init)
