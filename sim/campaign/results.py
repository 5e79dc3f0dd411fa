"""Campaign results: one row per run in ``runs.parquet`` and ``runs.csv``.

Columns, in order: ``run`` (sample index), ``controller``, ``status`` (see
:data:`~.job.STATUSES`), ``success`` (metrics ``success`` for a finished run - true, false or
empty = not judged, see :mod:`vfa.sim.analysis.metrics` -, false for a diverged run, empty for an
infrastructure failure), ``outcome`` (:func:`outcome`: ``success``, ``failure``,
``not_judged`` or ``infra``), ``message``, ``run_wall_time`` (campaign-side wall time of the
run [s], including controller design / library loading), ``worker``, ``n_warnings``,
``attempts`` (attempt number of the final record); then every sampled parameter (the spec's
dotted names, e.g. ``actuator.omega_n``, plus ``noise.seed``) and every metric of
metrics.json, nested per-channel dicts flattened with dots (``diverged``,
``settled_error.eta_deg``, ``settled_error.az``, ``tracking_rms.az``, ...), plus the derived
``settled_error_rel`` = max over channels of ``settled_error / step_size`` (success means
``<= 0.05``; ``inf`` for a diverged run, empty when the run did not finish). A metric whose
name collides with a base column is written as ``metric.<name>``, a parameter colliding with
a metric as ``param.<name>``. Non-scalar values (command sequences) are JSON strings. Rows are
sorted by run index, then controller in spec order.

Examples
--------
>>> rows = records_to_rows([{"run": 0, "controller": "rd1", "status": "ok", "message": "",
...     "params": {"actuator.tau": 2.0}, "metrics": {"success": True, "step_size": {"az": 0.5},
...     "settled_error": {"az": 0.01}}, "wall_time": 0.5, "worker": "h:1"}])
>>> rows[0]["success"], rows[0]["actuator.tau"], rows[0]["settled_error.az"]
(True, 2.0, 0.01)
>>> rows[0]["settled_error_rel"]
0.02
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from .identity import campaign_identity, code_version
from .job import INFRA_STATUSES
from .spec import CampaignSpec

__all__ = [
    "BASE_COLUMNS",
    "JUDGED",
    "outcome",
    "row_outcome",
    "campaign_identity",
    "code_version",
    "records_to_rows",
    "spec_meta",
    "write_table",
]

BASE_COLUMNS = ("run", "controller", "status", "success", "outcome", "message",
                "run_wall_time", "worker", "n_warnings", "attempts")
#: Outcomes that judge the controller (the success rate is successes / these).
JUDGED = ("success", "failure")


def outcome(status: str, success: Any) -> str:
    """``success`` / ``failure`` (a judged controller outcome), ``not_judged`` (the run
    finished but ended before any command segment was complete: ``success`` null) or
    ``infra`` (an infrastructure failure: ``error``, ``timeout``, ``worker_died``).

    Examples
    --------
    >>> outcome("ok", True), outcome("diverged", False), outcome("ok", None)
    ('success', 'failure', 'not_judged')
    >>> outcome("worker_died", None)
    'infra'
    """
    if status in INFRA_STATUSES:
        return "infra"
    if status == "diverged":
        return "failure"
    if success is None:
        return "not_judged"
    return "success" if success else "failure"


def row_outcome(row: dict) -> str:
    """The ``outcome`` of a table row (computed from status/success when absent)."""
    return row.get("outcome") or outcome(row["status"], row.get("success"))


def spec_meta(spec: CampaignSpec, runner: str) -> dict:
    """The spec as recorded in ``campaign.json`` and the summary meta."""
    d = spec.to_dict()
    d["runner"] = runner
    return d


def _cell(v: Any) -> Any:
    if v is None or isinstance(v, bool | str):
        return v
    if isinstance(v, int):
        return float(v)
    if isinstance(v, float):
        return v
    if hasattr(v, "item") and getattr(v, "shape", None) == ():
        return _cell(v.item())
    return json.dumps(v, sort_keys=True)


def flatten(d: dict, prefix: str = "") -> dict:
    """Nested dicts -> one level with dotted keys.

    Examples
    --------
    >>> flatten({"a": {"b": 1, "c": {"d": 2}}, "e": 3})
    {'a.b': 1, 'a.c.d': 2, 'e': 3}
    """
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def settled_error_rel(metrics: dict, status: str) -> float | None:
    """max over channels of settled_error / step_size (inf when diverged, None if unknown).

    Accepts a scalar ``settled_error`` too (then taken as already relative when no step
    size is given).
    """
    if status == "diverged" or metrics.get("diverged"):
        return math.inf
    if status != "ok":
        return None
    se, steps = metrics.get("settled_error"), metrics.get("step_size")
    if isinstance(se, dict):
        vals = []
        for ch, v in se.items():
            ref = steps.get(ch) if isinstance(steps, dict) else steps
            if v is None:
                return math.inf
            if finite(ref) and ref > 0:
                vals.append(float(v) / float(ref))
        return max(vals) if vals else None
    if finite(se):
        return float(se) / float(steps) if finite(steps) and steps > 0 else float(se)
    return math.inf if se is None and metrics else None


def records_to_rows(records: list[dict]) -> list[dict]:
    """Flatten journal records into table rows (see the module docstring)."""
    metric_names: list[str] = []
    param_names: list[str] = []
    flat = [flatten(r.get("metrics", {}) or {}) for r in records]
    for r, fm in zip(records, flat, strict=True):
        for k in fm:
            if k not in metric_names:
                metric_names.append(k)
        for k in r.get("params", {}):
            if k not in param_names:
                param_names.append(k)
    metric_names.sort()
    mcol = {k: (f"metric.{k}" if k in BASE_COLUMNS else k) for k in metric_names}
    taken = set(BASE_COLUMNS) | set(mcol.values()) | {"settled_error_rel"}
    pcol = {p: (f"param.{p}" if p in taken else p) for p in param_names}
    rows = []
    for r, fm in zip(records, flat, strict=True):
        m = r.get("metrics", {}) or {}
        status = str(r["status"])
        if status == "ok":
            success = None if m.get("success") is None else bool(m["success"])
        else:
            success = False if status == "diverged" else None
        row: dict[str, Any] = {
            "run": int(r["run"]),
            "controller": str(r["controller"]),
            "status": status,
            "success": success,
            "outcome": outcome(status, success),
            "message": str(r.get("message", "")),
            "run_wall_time": (None if r.get("wall_time") is None else float(r["wall_time"])),
            "worker": str(r.get("worker", "")),
            "n_warnings": int((r.get("warnings") or {}).get("count", 0)),
            "attempts": int(r.get("attempt", 1)),
        }
        p = r.get("params", {})
        for name in param_names:
            v = p.get(name)
            row[pcol[name]] = int(v) if name == "noise.seed" and v is not None else _cell(v)
        row["settled_error_rel"] = settled_error_rel(m, row["status"])
        for name in metric_names:
            row[mcol[name]] = _cell(fm.get(name))
        rows.append(row)
    return rows


def _atomic(path: Path, write: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def write_table(rows: list[dict], out_dir: Path) -> tuple[Path, Path]:
    """Write ``runs.parquet`` and ``runs.csv`` (atomically) and return their paths."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    columns: list[str] = []
    for r in rows:
        for k in r:
            if k not in columns:
                columns.append(k)
    data = {}
    for c in columns:
        vals = [r.get(c) for r in rows]
        kinds = {type(v) for v in vals if v is not None}
        if c in ("run", "noise.seed", "param.noise.seed", "n_warnings", "attempts"):
            arr = pa.array(vals, type=pa.int64())
        elif kinds <= {bool} and kinds:
            arr = pa.array(vals, type=pa.bool_())
        elif kinds <= {float, int} and kinds:
            arr = pa.array([None if v is None else float(v) for v in vals], type=pa.float64())
        elif not kinds:
            arr = pa.array(vals, type=pa.float64())
        else:
            arr = pa.array([None if v is None else str(v) for v in vals], type=pa.string())
        data[c] = arr
    table = pa.table(data)
    pq_path, csv_path = out_dir / "runs.parquet", out_dir / "runs.csv"
    _atomic(pq_path, lambda p: pq.write_table(table, p))
    _atomic(csv_path, lambda p: pacsv.write_csv(table, p))
    return pq_path, csv_path


def finite(v: Any) -> bool:
    """Whether ``v`` is a finite number."""
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
