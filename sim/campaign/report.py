"""Campaign summary (``summary.json``): success rates, settled errors, worst runs, regions.

Every row has an *outcome* (:func:`~.results.outcome`): ``success`` or ``failure`` (the
controller's outcome: a diverged run is a failure), ``not_judged`` (the run finished but
ended before any command segment was complete: metrics ``success`` null) or ``infra`` (an
infrastructure failure - ``error``, ``timeout``, ``worker_died`` - after its retries: not the
controller's outcome).

Per controller: number of runs, status counts, ``n_judged`` (success + failure),
``n_success``, ``n_failure``, ``n_not_judged``, ``n_infra``, the success rate
``n_success / n_judged`` with its Wilson 95% interval (:func:`~.stats.wilson_interval`) -
not-judged runs and infrastructure failures count neither way -, percentiles of
``settled_error_rel`` (settled error / command step, max over channels), of each channel's
``settled_error.<ch>`` and ``tracking_rms.<ch>`` over the judged runs that finished (status
ok); the ten worst judged runs with their parameters (diverged first, then unsuccessful,
then by settled error, largest first); ``infra_failures`` (every one: run, status, attempts,
message) and ``not_judged`` (count per reason). Top level: ``infra_failures`` and
``not_judged`` over all controllers. Paired outcomes count, for each pair of controllers,
the samples judged for both on which one succeeds and the other fails (all controllers see
the same samples). For each spec region (``[regions.*]``) the success rate inside the box is
compared with the thesis' reported outcome: ``agrees`` is true when the Wilson interval lies
on the thesis' side of 1/2, false when it lies on the other side, and ``null`` (undecided)
otherwise. ``relative_iae`` compares each controller's integral of ``|e|`` per channel with
the baseline's on the same sample (:mod:`.relative`), a measure that does not depend on the
5 % label. ``payoff`` is :func:`~.payoff.payoff`: per adaptive law success, harm, rescue
of the recoverable baseline failures, tracking cost against the clairvoyant, and the runs
outside the law's assumptions counted apart.

``meta`` holds the spec, the code version and ``content_hash`` = sha256 of the canonical JSON
of the summary without ``meta.content_hash``.

Examples
--------
>>> from vfa.sim.campaign.spec import parse_spec
>>> spec = parse_spec({"campaign": {"scenario": "x", "controllers": ["rd1"], "runs": 2,
...                    "seed": 0}})
>>> rows = [{"run": i, "controller": "rd1", "status": "ok", "success": i == 0,
...          "settled_error_rel": 0.04 * (i + 1), "noise.seed": 1} for i in range(2)]
>>> s = summarize(spec, rows, runner="m:f")
>>> s["controllers"]["rd1"]["success_rate"], s["controllers"]["rd1"]["n_success"]
(0.5, 1)
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
from pathlib import Path
from typing import Any

from .payoff import payoff
from .payoff_report import payoff_lines
from .relative import relative_iae
from .results import BASE_COLUMNS, JUDGED, code_version, finite, row_outcome, spec_meta
from .spec import CampaignSpec, sha256_of
from .stats import percentiles, wilson_interval

__all__ = ["markdown", "severity_key", "summarize", "worst_rows", "write_summary"]

_STATUS_RANK = {"error": 0, "timeout": 1, "worker_died": 2, "diverged": 3, "ok": 4}


def severity_key(row: dict) -> tuple:
    """Sort key: most severe first (failed status, then unsuccessful, then larger error)."""
    se = row.get("settled_error_rel", row.get("settled_error"))
    se_key = -math.inf if se is None else (-se if finite(se) else -math.inf)
    return (_STATUS_RANK.get(row["status"], 0), bool(row.get("success")), se_key, row["run"])


def _param_columns(spec: CampaignSpec, row: dict) -> dict:
    out = {}
    for n in [*spec.parameter_names, "noise.seed"]:
        for col in (f"param.{n}", n):  # a parameter that collides with a metric is param.*
            if col in row:
                out[n] = row[col]
                break
    return out


def worst_rows(spec: CampaignSpec, rows: list[dict], k: int = 10) -> list[dict]:
    """The ``k`` most severe judged rows as compact dicts with their parameters."""
    out = []
    judged = [r for r in rows if row_outcome(r) in JUDGED]
    for r in sorted(judged, key=severity_key)[:k]:
        out.append({
            "run": r["run"], "controller": r["controller"], "status": r["status"],
            "success": r.get("success"), "message": r.get("message", ""),
            "settled_error_rel": r.get("settled_error_rel"),
            "settled_error": {k.split(".", 1)[1]: v for k, v in r.items()
                              if k.startswith("settled_error.")} or r.get("settled_error"),
            "parameters": _param_columns(spec, r),
        })
    return out


def _rate(rows: list[dict]) -> dict:
    """Counts per outcome and the success rate over the judged rows."""
    outcomes = [row_outcome(r) for r in rows]
    n = sum(1 for o in outcomes if o in JUDGED)
    k = outcomes.count("success")
    lo, hi = wilson_interval(k, n)
    return {"n": len(rows), "n_judged": n, "n_success": k, "n_failure": n - k,
            "n_not_judged": outcomes.count("not_judged"), "n_infra": outcomes.count("infra"),
            "success_rate": (k / n) if n else None, "wilson95": [lo, hi]}


def _infra_list(rows: list[dict]) -> list[dict]:
    return [{"run": r["run"], "controller": r["controller"], "status": r["status"],
             "attempts": r.get("attempts", 1), "message": r.get("message", ""),
             "worker": r.get("worker", "")}
            for r in sorted(rows, key=lambda r: (r["run"], r["controller"]))
            if row_outcome(r) == "infra"]


def _not_judged(rows: list[dict]) -> dict:
    reasons: dict[str, int] = {}
    for r in rows:
        if row_outcome(r) == "not_judged":
            why = str(r.get("success_reason") or r.get("metric.success_reason")
                      or "metrics success is null")
            reasons[why] = reasons.get(why, 0) + 1
    return {"n": sum(reasons.values()), "reasons": dict(sorted(reasons.items()))}


def summarize(spec: CampaignSpec, rows: list[dict], *, runner: str,
              backend_note: str = "") -> dict:
    """Build the summary dict (see the module docstring)."""
    per: dict[str, Any] = {}
    by_ctrl = {c: [r for r in rows if r["controller"] == c] for c in spec.controllers}
    for c, rs in by_ctrl.items():
        statuses: dict[str, int] = {}
        for r in rs:
            statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        d = _rate(rs)
        d["status_counts"] = dict(sorted(statuses.items()))
        ok_rows = [r for r in rs if r["status"] == "ok" and row_outcome(r) in JUDGED]
        d["settled_error_rel"] = percentiles([r.get("settled_error_rel") for r in ok_rows])
        for col in sorted({k for r in rs for k in r}):
            if col == "settled_error" or col.startswith(("settled_error.", "tracking_rms")):
                d[col] = percentiles([r.get(col) for r in ok_rows])
        wt = [r.get("run_wall_time") for r in rs if finite(r.get("run_wall_time"))]
        d["run_wall_time"] = percentiles(wt, qs=(50, 95))
        d["worst_runs"] = worst_rows(spec, rs, 10)
        d["infra_failures"] = _infra_list(rs)
        d["not_judged"] = _not_judged(rs)
        per[c] = d
    ctrls = list(spec.controllers)
    paired = paired_outcomes(rows, ctrls)
    regions = {}
    for reg in spec.regions:
        inside = [r for r in rows if reg.contains(_param_columns(spec, r))]
        rd: dict[str, Any] = {"bounds": {n: [lo, hi] for n, lo, hi in reg.bounds},
                              "note": reg.note, "controllers": {}}
        thesis = dict(reg.thesis)
        for c in spec.controllers:
            cr = _rate([r for r in inside if r["controller"] == c])
            exp = thesis.get(c)
            if exp is None or cr["n"] == 0:
                agrees = None
            else:
                lo, hi = cr["wilson95"]
                above, below = lo > 0.5, hi < 0.5
                agrees = (True if above else False if below else None) if exp else \
                    (True if below else False if above else None)
            cr["thesis"] = exp
            cr["agrees"] = agrees
            rd["controllers"][c] = cr
        rd["paired"] = paired_outcomes(inside, ctrls)
        regions[reg.name] = rd
    worst_all = worst_rows(spec, rows, 10)
    infra = _infra_list(rows)
    by_status: dict[str, int] = {}
    for r in infra:
        by_status[r["status"]] = by_status.get(r["status"], 0) + 1
    summary = {
        "campaign": spec.name,
        "description": spec.description,
        "runs": spec.runs,
        "max_attempts": spec.max_attempts,
        "controllers": per,
        "infra_failures": {"n": len(infra), "by_status": dict(sorted(by_status.items())),
                           "runs": infra},
        "not_judged": _not_judged(rows),
        "paired": paired,
        "relative_iae": relative_iae(rows, ctrls),
        "payoff": payoff(rows, ctrls),
        "regions": regions,
        "worst_runs": worst_all,
        "columns": sorted({k for r in rows for k in r if k not in BASE_COLUMNS}),
        "meta": {
            "spec": spec_meta(spec, runner),
            "backend": spec.backend,
            "backend_note": backend_note,
            "code_version": code_version(),
            "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "command": "vfa campaign",
        },
    }
    summary = _clean(summary)
    payload = json.loads(json.dumps(summary, default=str))
    summary["meta"]["content_hash"] = sha256_of(payload)
    return summary


def paired_outcomes(rows: list[dict], ctrls: list[str]) -> dict:
    """For each pair ``a|b`` of controllers, over the samples judged for both: how many only
    ``a``, only ``b``, both or neither succeed (all controllers see the same samples).

    Examples
    --------
    >>> rows = [{"run": 0, "controller": "baseline", "status": "ok", "success": False},
    ...         {"run": 0, "controller": "rd3", "status": "ok", "success": True}]
    >>> paired_outcomes(rows, ["baseline", "rd3"])["baseline|rd3"]
    {'n': 1, 'only_baseline': 0, 'only_rd3': 1, 'both': 0, 'neither': 0}
    """
    success = {(r["run"], r["controller"]): row_outcome(r) == "success" for r in rows
               if row_outcome(r) in JUDGED}
    samples = sorted({r["run"] for r in rows})
    out = {}
    for i, a in enumerate(ctrls):
        for b in ctrls[i + 1:]:
            both = [s for s in samples if (s, a) in success and (s, b) in success]
            out[f"{a}|{b}"] = {
                "n": len(both),
                f"only_{a}": sum(success[(s, a)] and not success[(s, b)] for s in both),
                f"only_{b}": sum(success[(s, b)] and not success[(s, a)] for s in both),
                "both": sum(success[(s, a)] and success[(s, b)] for s in both),
                "neither": sum(not success[(s, a)] and not success[(s, b)] for s in both),
            }
    return out


def _clean(x: Any) -> Any:
    """Non-finite floats -> None (strict JSON), recursively."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def write_summary(summary: dict, out_dir: Path) -> Path:
    """Write ``summary.json`` atomically."""
    path = Path(out_dir) / "summary.json"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(summary, indent=2, sort_keys=False, default=str,
                              allow_nan=False) + "\n")
    os.replace(tmp, path)
    return path


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f}%"


def markdown(summary: dict) -> str:
    """A short human-readable report (``report.md``): rates, regions vs thesis, worst runs,
    infrastructure failures and runs not judged.

    Examples
    --------
    >>> md = markdown({"campaign": "c", "description": "", "runs": 1, "controllers": {
    ...     "rd1": {"n": 1, "n_judged": 1, "n_success": 1, "success_rate": 1.0,
    ...             "wilson95": [0.2, 1.0], "n_not_judged": 0, "n_infra": 0,
    ...             "status_counts": {"ok": 1}, "settled_error_rel": {"p50": 0.01,
    ...             "p95": 0.02}}}, "regions": {}, "worst_runs": [], "meta": {"backend":
    ...     "python", "backend_note": "", "content_hash": "ab"}})
    >>> "| rd1 | 1 | 1 | 1 | 100.0% | 20.0% - 100.0% | 0 | 0 |" in md
    True
    """
    lines = [f"# Campaign {summary['campaign']}", ""]
    if summary.get("description"):
        lines += [summary["description"], ""]
    meta = summary.get("meta", {})
    lines += [f"{summary['runs']} samples per controller, backend {meta.get('backend')}"
              + (f" ({meta['backend_note']})" if meta.get("backend_note") else "") + ".", ""]
    lines += ["Success rate = successes / judged runs. *Not judged*: the run ended before any "
              "command segment was complete (metrics success null). *Infra*: error, timeout "
              "or worker died after the retries - not the controller's outcome; neither "
              "counts in the rate.", ""]
    lines += ["| controller | runs | judged | successes | rate | Wilson 95% | not judged | "
              "infra | statuses | settled err/step p50 | p95 |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c, d in summary["controllers"].items():
        se = d.get("settled_error_rel", {})
        st = ", ".join(f"{k} {v}" for k, v in d.get("status_counts", {}).items())
        p50, p95 = se.get("p50"), se.get("p95")
        lines.append(
            f"| {c} | {d['n']} | {d.get('n_judged', d['n'])} | {d['n_success']} | "
            f"{_pct(d['success_rate'])} | "
            f"{_pct(d['wilson95'][0])} - {_pct(d['wilson95'][1])} | "
            f"{d.get('n_not_judged', 0)} | {d.get('n_infra', 0)} | {st} | "
            f"{'-' if p50 is None else f'{p50:.3g}'} | {'-' if p95 is None else f'{p95:.3g}'} |"
        )
    lines += payoff_lines(summary.get("payoff") or {})
    lines += _rescue_lines(summary)
    lines += _relative_lines(summary.get("relative_iae") or {})
    if summary.get("regions"):
        lines += ["", "## Thesis cases (regions)", "",
                  "| region | controller | judged | rate | Wilson 95% | thesis | agrees |",
                  "|---|---|---|---|---|---|---|"]
        for name, r in summary["regions"].items():
            for c, d in r["controllers"].items():
                th = {True: "tracks", False: "fails", None: "-"}[d.get("thesis")]
                ag = {True: "yes", False: "**NO**", None: "undecided"}[d.get("agrees")]
                lines.append(f"| {name} | {c} | {d.get('n_judged', d['n'])} | "
                             f"{_pct(d['success_rate'])} | "
                             f"{_pct(d['wilson95'][0])} - {_pct(d['wilson95'][1])} | {th} | "
                             f"{ag} |")
            if r.get("note"):
                lines.append(f"| | {r['note']} | | | | | |")
    if summary.get("worst_runs"):
        lines += ["", "## Worst runs (judged)", "", "| run | controller | status | message | "
                  "parameters |", "|---|---|---|---|---|"]
        for w in summary["worst_runs"]:
            ps = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                           for k, v in w["parameters"].items())
            lines.append(f"| {w['run']} | {w['controller']} | {w['status']} | "
                         f"{str(w.get('message', ''))[:80]} | {ps} |")
    infra = summary.get("infra_failures") or {}
    if infra.get("n"):
        shown = infra["runs"][:20]
        lines += ["", f"## Infrastructure failures ({infra['n']}; not controller outcomes, "
                  f"retried up to {summary.get('max_attempts', '?')} attempts)", "",
                  "| run | controller | status | attempts | message |", "|---|---|---|---|---|"]
        for w in shown:
            lines.append(f"| {w['run']} | {w['controller']} | {w['status']} | "
                         f"{w.get('attempts', 1)} | {str(w.get('message', ''))[:100]} |")
        if infra["n"] > len(shown):
            lines.append(f"| ... | {infra['n'] - len(shown)} more in summary.json | | | |")
    nj = summary.get("not_judged") or {}
    if nj.get("n"):
        lines += ["", f"## Not judged ({nj['n']} runs)", "", "| runs | reason |", "|---|---|"]
        for why, n in nj["reasons"].items():
            lines.append(f"| {n} | {why} |")
    lines += ["", f"content hash (summary.json): `{meta.get('content_hash', '')}`", ""]
    return "\n".join(lines)


def _rescue(paired: dict, ref: str = "baseline") -> list[tuple[str, int, int]]:
    """``(controller, k, n)``: on the ``n`` samples judged for both where ``ref`` fails,
    ``controller`` succeeds ``k`` times."""
    out = []
    for key, d in paired.items():
        a, b = key.split("|")
        if a == ref:
            out.append((b, d[f"only_{b}"], d[f"only_{b}"] + d["neither"]))
    return out


def _rescue_lines(summary: dict) -> list[str]:
    """Where the baseline fails, how often each other controller succeeds (whole campaign
    and per region)."""
    rows = [("all samples", c, k, n) for c, k, n in _rescue(summary.get("paired") or {})]
    for name, r in (summary.get("regions") or {}).items():
        rows += [(name, c, k, n) for c, k, n in _rescue(r.get("paired") or {})]
    if not rows:
        return []
    lines = ["", "## Where the baseline fails", "",
             "| samples | controller | succeeds | of baseline failures | rate |",
             "|---|---|---|---|---|"]
    for where, c, k, n in rows:
        lines.append(f"| {where} | {c} | {k} | {n} | {_pct(k / n) if n else '-'} |")
    return lines


def _ratio(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def _relative_lines(rel: dict) -> list[str]:
    """The ``relative_iae`` table (one row per controller and channel)."""
    if not rel:
        return []
    lines = ["", "## Integral of |e| relative to the baseline (same sample)", "",
             "ratio = integral of |z - z_cmd| dt over the run, controller / baseline, on the "
             "pairs where both stayed in the envelope; *better* also counts the samples where "
             "only the baseline left it.", "",
             "| controller | channel | pairs | both bounded | ratio p5 | p50 | p95 | better | "
             "worse | only baseline diverged | only controller diverged | both diverged |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c, per in rel.items():
        for ch, d in per.items():
            q = d["ratio"]
            lines.append(
                f"| {c} | {ch} | {d['n_pairs']} | {d['n_bounded']} | {_ratio(q.get('p5'))} | "
                f"{_ratio(q.get('p50'))} | {_ratio(q.get('p95'))} | {d['better']} | "
                f"{d['worse']} | {d['only_reference_diverged']} | "
                f"{d['only_controller_diverged']} | {d['both_diverged']} |")
    return lines


def write_markdown(summary: dict, out_dir: Path) -> Path:
    """Write ``report.md`` atomically."""
    path = Path(out_dir) / "report.md"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(markdown(summary))
    os.replace(tmp, path)
    return path
