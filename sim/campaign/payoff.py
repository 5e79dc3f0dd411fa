"""Does adaptation pay? Each adaptive law against the baseline and the clairvoyant, per sample.

Every sample of a campaign is flown by every controller (paired design). For an adaptive law
``L`` on sample ``s`` the *class* (:func:`classify`) combines three outcomes
(:func:`~.results.outcome`): the baseline's, the law's and the clairvoyant's
(:mod:`vfa.sim.loop.clairvoyant`; a sample is *recoverable* when the clairvoyant succeeds):

=============== ===========================================================================
``outside``     the law's assumptions fail on the sample's true plant (run record
                ``assumptions.failed``, :mod:`vfa.sim.analysis.law_assumptions`): counted apart,
                never in the rates below
``not_judged``  the baseline's or the law's run is not judged or an infrastructure failure
``kept``        baseline and law succeed
``harm``        the baseline succeeds, the law does not
``rescue``      the baseline fails, the sample is recoverable, the law succeeds
``missed``      the baseline fails, the sample is recoverable, the law fails
``beyond``      the baseline and the clairvoyant fail, the law succeeds
``lost``        the baseline and the clairvoyant fail, so does the law
``open_ok``     the baseline fails, the law succeeds, recoverability unknown (no clairvoyant
                in the campaign, or its run not judged)
``open_fail``   the baseline and the law fail, recoverability unknown
=============== ===========================================================================

Per law (:func:`payoff`): ``success`` (successes / judged runs inside the assumptions),
``harm`` = harm / (kept + harm) - the share of the aircraft the baseline keeps that the law
loses -, ``rescue`` = rescue / (rescue + missed) - the share of the recoverable baseline
failures the law recovers - and ``tracking_cost``: per channel the ratio of the law's
integral of ``|z - z_cmd|`` to the clairvoyant's on the samples where both succeed
(percentiles, the worst, and how many are within :data:`COST_TARGET`).

Examples
--------
>>> classify("success", "failure", "success")
'harm'
>>> classify("failure", "success", "success"), classify("failure", "success", "failure")
('rescue', 'beyond')
>>> classify("failure", "success", None)
'open_ok'
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .relative import PREFIX
from .results import finite, row_outcome
from .stats import percentiles, wilson_interval

__all__ = ["CLASSES", "COST_TARGET", "REFERENCES", "classify", "laws_of", "payoff", "per_sample",
           "write_payoff_table"]

#: The two references (not laws): their runs define harm and recoverability.
REFERENCES = ("baseline", "clairvoyant")
#: Sample classes (module docstring), in report order.
CLASSES = ("kept", "harm", "rescue", "missed", "beyond", "lost", "open_ok", "open_fail",
           "outside", "not_judged")
#: Tracking-cost bound against the clairvoyant (issue target: <= 1.5 x).
COST_TARGET = 1.5
_JUDGED = ("success", "failure")


def classify(baseline: str | None, law: str | None, clairvoyant: str | None,
             outside: bool = False) -> str:
    """The class of one sample for one law from the three outcomes (``"success"``,
    ``"failure"``, ``"not_judged"``, ``"infra"`` or None = no such run); ``outside``: the
    law's assumptions fail on the sample."""
    if outside:
        return "outside"
    if baseline not in _JUDGED or law not in _JUDGED:
        return "not_judged"
    ok = law == "success"
    if baseline == "success":
        return "kept" if ok else "harm"
    if clairvoyant == "success":
        return "rescue" if ok else "missed"
    if clairvoyant == "failure":
        return "beyond" if ok else "lost"
    return "open_ok" if ok else "open_fail"


def _outside(row: dict | None) -> str | None:
    if row is None:
        return None
    why = row.get("assumptions.failed")
    return why if isinstance(why, str) and why else None


def laws_of(controllers: list[str]) -> list[str]:
    """The campaign's adaptive laws (every controller but the references)."""
    return [c for c in controllers if c not in REFERENCES]


def per_sample(rows: list[dict], controllers: list[str]) -> list[dict]:
    """One record per (sample, law): ``run``, ``law``, ``class``, the three outcomes,
    ``outside`` (the failed assumption or None) and the sample's parameters (the law row's
    columns that are not metrics: every ``param`` column passed through)."""
    by = {(r["run"], r["controller"]): r for r in rows}
    runs = sorted({r["run"] for r in rows})
    out = []
    for law in laws_of(controllers):
        for s in runs:
            lr = by.get((s, law))
            if lr is None:
                continue
            b, c = by.get((s, "baseline")), by.get((s, "clairvoyant"))
            why = _outside(lr)
            ob, ol = (row_outcome(b) if b else None), row_outcome(lr)
            oc = row_outcome(c) if c else None
            out.append({"run": s, "law": law,
                        "class": classify(ob, ol, oc, outside=why is not None),
                        "baseline": ob, "outcome": ol, "clairvoyant": oc, "outside": why})
    return out


def _share(k: int, n: int) -> dict[str, Any]:
    lo, hi = wilson_interval(k, n)
    return {"k": k, "n": n, "rate": (k / n) if n else None, "wilson95": [lo, hi]}


def _cost(rows: list[dict], samples: list[int], law: str) -> dict[str, Any]:
    by = {(r["run"], r["controller"]): r for r in rows}
    chans = sorted({k[len(PREFIX):] for r in rows for k in r if k.startswith(PREFIX)})
    out: dict[str, Any] = {}
    for ch in chans:
        q = []
        for s in samples:
            a = by[(s, law)].get(PREFIX + ch)
            b = by.get((s, "clairvoyant"), {}).get(PREFIX + ch)
            if finite(a) and finite(b) and b > 0:
                q.append(float(a) / float(b))
        out[ch] = {"n": len(q), "ratio": percentiles(q, qs=(50, 95)),
                   "max": max(q) if q else None,
                   "within_target": sum(x <= COST_TARGET for x in q)}
    return out


def payoff(rows: list[dict], controllers: list[str]) -> dict[str, Any]:
    """``{"laws": {law: ...}, "recoverable": ..., "cost_target"}``. Per adaptive law: class
    counts, ``success``, ``harm``, ``rescue`` (each ``{k, n, rate, wilson95}``; ``rescue``
    None without a clairvoyant), ``tracking_cost`` (per channel, against the clairvoyant
    where both succeed) and ``outside`` (count per failed assumption - the text before
    its first ``:`` -, successes among them). ``recoverable``: the baseline's failures and
    how many the clairvoyant recovers (None without a clairvoyant). ``{}`` without a baseline.

    Examples
    --------
    >>> rows = [{"run": 0, "controller": c, "status": "ok", "success": ok} for c, ok in
    ...         (("baseline", True), ("rd2", False), ("clairvoyant", True))]
    >>> p = payoff(rows, ["baseline", "rd2", "clairvoyant"])["laws"]["rd2"]
    >>> p["harm"]["k"], p["harm"]["n"], p["classes"]["harm"]
    (1, 1, 1)
    """
    if "baseline" not in controllers:
        return {}
    has_c = "clairvoyant" in controllers
    samples = per_sample(rows, controllers)
    by_law: dict[str, Any] = {}
    for law in laws_of(controllers):
        mine = [s for s in samples if s["law"] == law]
        cls = {k: sum(s["class"] == k for s in mine) for k in CLASSES}
        inside = [s for s in mine if s["class"] not in ("outside",)]
        judged = [s for s in inside if s["outcome"] in _JUDGED]
        reasons: dict[str, int] = {}
        for s in mine:
            if s["outside"]:  # by assumption; the run's numbers stay in payoff.parquet
                why = s["outside"].split(":")[0]
                reasons[why] = reasons.get(why, 0) + 1
        both = [s["run"] for s in inside if s["outcome"] == "success"
                and s["clairvoyant"] == "success"]
        by_law[law] = {
            "n": len(mine), "classes": cls,
            "success": _share(sum(s["outcome"] == "success" for s in judged), len(judged)),
            "harm": _share(cls["harm"], cls["kept"] + cls["harm"]),
            "rescue": _share(cls["rescue"], cls["rescue"] + cls["missed"]) if has_c else None,
            "tracking_cost": _cost(rows, both, law) if has_c else {},
            "outside": {"n": cls["outside"], "reasons": dict(sorted(reasons.items())),
                        "n_success": sum(s["class"] == "outside" and s["outcome"] == "success"
                                         for s in mine)},
        }
    recoverable = None
    if has_c:
        judged_b = {r["run"]: row_outcome(r) for r in rows if r["controller"] == "baseline"}
        judged_c = {r["run"]: row_outcome(r) for r in rows if r["controller"] == "clairvoyant"}
        fails = [s for s, o in judged_b.items() if o == "failure"]
        recoverable = {"baseline_failures": len(fails),
                       "recoverable": sum(judged_c.get(s) == "success" for s in fails),
                       "unrecoverable": sum(judged_c.get(s) == "failure" for s in fails)}
    return {"laws": by_law, "recoverable": recoverable, "cost_target": COST_TARGET}


def write_payoff_table(rows: list[dict], controllers: list[str], spec_params: list[str],
                       out_dir: Path) -> Path | None:
    """Write ``payoff.parquet``: :func:`per_sample` with the sampled parameters (``None``
    when the campaign has no baseline or no adaptive law)."""
    if "baseline" not in controllers or not laws_of(controllers):
        return None
    import pyarrow as pa
    import pyarrow.parquet as pq

    params = {r["run"]: r for r in rows if r["controller"] == "baseline"}
    recs = per_sample(rows, controllers)
    cols: dict[str, list] = {k: [r[k] for r in recs] for k in
                             ("run", "law", "class", "baseline", "outcome", "clairvoyant",
                              "outside")}
    for n in spec_params:
        col = [params.get(r["run"], {}).get(n, params.get(r["run"], {}).get(f"param.{n}"))
               for r in recs]
        cols[n] = [float(v) if finite(v) else None for v in col]
    table = pa.table({k: pa.array(v, type=pa.int64() if k == "run" else
                                  (pa.float64() if k in spec_params else pa.string()))
                      for k, v in cols.items()})
    path = Path(out_dir) / "payoff.parquet"
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path
