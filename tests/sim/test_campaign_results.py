"""Campaign results: table columns, summary statistics and hash, regions, plots."""

from __future__ import annotations

import csv
import json
import math

import pyarrow.parquet as pq
import pytest
from vfa.sim.campaign.job import Job, execute_job
from vfa.sim.campaign.report import summarize
from vfa.sim.campaign.results import records_to_rows
from vfa.sim.campaign.spec import parse_spec, sha256_of
from vfa.sim.campaign.stats import wilson_interval
from vfa.sim.campaign.write import write_all

SYN = "vfa.sim.campaign.synthetic:run"


def _spec(runs=30, regions=None):
    d = {"campaign": {"scenario": "none", "controllers": ["baseline", "rd1", "rd3"],
                      "runs": runs, "seed": 9, "backend": "python", "t_final": 15.0},
         "parameters": {"actuator": {
             "omega_n": {"dist": "log-uniform", "low": 0.3, "high": 3.0},
             "zeta": {"dist": "uniform", "low": 0.3, "high": 2.5}},
             "commands": {"dist": "choice", "values": [{"az": {"steps": [[1.0, 1.0]]}},
                                                       {"az": {"steps": [[2.0, -1.0]]}}]}}}
    if regions:
        d["regions"] = regions
    return parse_spec(d)


def _records(spec):
    recs = []
    for i in range(spec.runs):
        p = spec.parameters_of(i)
        for c in spec.controllers:
            recs.append(execute_job(Job(run=i, controller=c, params=p, scenario="none",
                                        backend="python", runner=SYN)))
    # one failed run of each kind, as the executor records them
    recs[0] = {**recs[0], "status": "error", "message": "ValueError: boom", "metrics": {}}
    recs[1] = {**recs[1], "status": "timeout", "message": "run exceeded", "metrics": {}}
    return recs


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    regions = {"fast": {"bounds": {"actuator.omega_n": [1.5, 3.0]},
                        "thesis": {"baseline": False, "rd3": True}}}
    spec = _spec(regions=regions)
    recs = _records(spec)
    out = tmp_path_factory.mktemp("res")
    files = write_all(out, spec, recs, runner=SYN, write_plots=True)
    return spec, recs, out, files


def test_table_has_one_row_per_run_with_required_columns(campaign):
    spec, recs, out, files = campaign
    assert {"runs.parquet", "runs.csv", "summary.json", "success_map.png",
            "settled_error_hist.png"} <= set(files)
    t = pq.read_table(out / "runs.parquet")
    assert t.num_rows == spec.runs * len(spec.controllers)
    cols = t.column_names
    assert cols[:4] == ["run", "controller", "status", "success"]
    for c in ("actuator.omega_n", "actuator.zeta", "commands", "noise.seed", "diverged",
              "settled_error", "tracking_rms", "run_wall_time", "settled_error_rel"):
        assert c in cols, c
    rows = t.to_pylist()
    by_key = {(r["run"], r["controller"]): r for r in rows}
    for rec in recs:
        row = by_key[(rec["run"], rec["controller"])]
        assert row["status"] == rec["status"]
        assert row["actuator.omega_n"] == rec["params"]["actuator.omega_n"]
        assert json.loads(row["commands"]) == rec["params"]["commands"]
        if rec["status"] == "ok":
            assert row["success"] == rec["metrics"]["success"]
            assert row["settled_error"] == rec["metrics"]["settled_error"]
            assert row["outcome"] == ("success" if row["success"] else "failure")
        elif rec["status"] == "diverged":
            assert row["success"] is False and row["outcome"] == "failure"
        else:  # an infrastructure failure: not the controller's outcome
            assert row["success"] is None and row["outcome"] == "infra"
    with open(out / "runs.csv", newline="") as fh:
        csv_rows = list(csv.DictReader(fh))
    assert len(csv_rows) == len(rows)
    assert [r["run"] for r in csv_rows] == [str(r["run"]) for r in rows]
    assert csv_rows[0]["status"] == "error" and csv_rows[0]["message"] == "ValueError: boom"


def test_summary_rates_intervals_and_hash(campaign):
    spec, recs, out, _ = campaign
    s = json.loads((out / "summary.json").read_text())
    for c in spec.controllers:
        mine = [r for r in recs if r["controller"] == c]
        judged = [r for r in mine if r["status"] in ("ok", "diverged")]
        k = sum(1 for r in mine if r["status"] == "ok" and r["metrics"]["success"])
        d = s["controllers"][c]
        assert (d["n"], d["n_judged"], d["n_success"]) == (len(mine), len(judged), k)
        assert d["n_infra"] == len(mine) - len(judged)
        # the rate is over the judged runs: infrastructure failures count neither way
        assert d["success_rate"] == pytest.approx(k / len(judged))
        assert d["wilson95"] == pytest.approx(list(wilson_interval(k, len(judged))))
        errs = sorted(r["metrics"]["settled_error"] for r in mine if r["status"] == "ok"
                      and math.isfinite(r["metrics"]["settled_error"]))
        assert d["settled_error"]["max"] == pytest.approx(errs[-1])
        assert len(d["worst_runs"]) == 10
    assert s["controllers"]["baseline"]["status_counts"] == {"error": 1, "ok": spec.runs - 1}
    assert [(w["run"], w["controller"], w["status"]) for w in s["infra_failures"]["runs"]] == \
        [(0, "baseline", "error"), (0, "rd1", "timeout")]
    assert s["worst_runs"][0]["status"] in ("ok", "diverged")  # judged runs only
    assert set(s["worst_runs"][0]["parameters"]) >= {"actuator.omega_n", "actuator.zeta"}
    # worst runs of a controller: failures first, then by decreasing settled error
    w = s["controllers"]["rd3"]["worst_runs"]
    errs = [x["settled_error_rel"] for x in w if x["status"] == "ok" and not x["success"]]
    assert errs == sorted(errs, reverse=True)
    # paired outcomes add up
    p = s["paired"]["baseline|rd3"]  # sample 0 of baseline is an infrastructure failure
    assert p["n"] == spec.runs - 1 and p["only_baseline"] + p["only_rd3"] + p["both"] + \
        p["neither"] == spec.runs - 1
    # content hash = sha256 of the canonical summary without the hash itself
    h = s["meta"].pop("content_hash")
    assert h == sha256_of(s)
    assert s["meta"]["spec"]["seed"] == 9 and "vfa" in s["meta"]["code_version"]


def test_region_agreement_with_thesis(campaign):
    spec, recs, out, _ = campaign
    s = json.loads((out / "summary.json").read_text())
    reg = s["regions"]["fast"]
    for c in spec.controllers:
        inside = [r for r in recs if r["controller"] == c
                  and 1.5 <= r["params"]["actuator.omega_n"] <= 3.0]
        k = sum(1 for r in inside if r["status"] == "ok" and r["metrics"]["success"])
        d = reg["controllers"][c]
        assert (d["n"], d["n_success"]) == (len(inside), k)
        lo, hi = wilson_interval(k, len(inside))
        exp = {"baseline": False, "rd3": True}.get(c)
        if exp is None:
            assert d["agrees"] is None
        elif exp:
            assert d["agrees"] == (True if lo > 0.5 else False if hi < 0.5 else None)
        else:
            assert d["agrees"] == (True if hi < 0.5 else False if lo > 0.5 else None)


def test_rows_flatten_per_channel_metrics():
    rec = {"run": 3, "controller": "rd3", "status": "ok", "message": "",
           "params": {"actuator.zeta": 0.5, "t_final": 60.0},
           "metrics": {"success": False, "diverged": False, "controller": "rd3",
                       "step_size": {"eta_deg": 1.0, "az": 0.5},
                       "settled_error": {"eta_deg": 0.02, "az": 0.2},
                       "t_final": 60.0},
           "wall_time": 1.0, "worker": "w"}
    div = {**rec, "run": 4, "status": "diverged",
           "metrics": {**rec["metrics"], "diverged": True, "settled_error": None}}
    rows = records_to_rows([rec, div])
    r = rows[0]
    assert r["settled_error.eta_deg"] == 0.02 and r["settled_error.az"] == 0.2
    assert r["settled_error_rel"] == pytest.approx(max(0.02 / 1.0, 0.2 / 0.5))
    assert r["metric.controller"] == "rd3"  # a metric colliding with a base column
    assert r["param.t_final"] == 60.0 and r["t_final"] == 60.0  # parameter vs metric
    assert rows[1]["settled_error_rel"] == math.inf and rows[1]["success"] is False
    s = summarize(parse_spec({"campaign": {"scenario": "x", "controllers": ["rd3"],
                                           "runs": 5, "seed": 0}}), rows, runner=SYN)
    assert s["controllers"]["rd3"]["settled_error_rel"]["n"] == 1
    assert s["worst_runs"][0]["run"] == 4  # diverged before unsuccessful


def test_relative_iae_pairs_samples_and_counts_divergence_apart():
    """Ratios are per sample (paired), diverged runs never enter a ratio, infra is left out."""
    from vfa.sim.campaign.relative import relative_iae

    def row(run, c, status="ok", **iae):
        return {"run": run, "controller": c, "status": status,
                **{f"integral_abs_error.{k}": v for k, v in iae.items()}}

    rows = [row(0, "baseline", az=2.0, eta_deg=10.0), row(0, "rd3", az=1.0, eta_deg=30.0),
            row(1, "baseline", az=4.0, eta_deg=5.0), row(1, "rd3", az=4.0, eta_deg=1.0),
            row(2, "baseline", "diverged"), row(2, "rd3", az=9.0, eta_deg=9.0),
            row(3, "baseline", az=1.0, eta_deg=1.0), row(3, "rd3", "diverged"),
            row(4, "baseline", "diverged"), row(4, "rd3", "diverged"),
            row(5, "baseline", "error"), row(5, "rd3", az=1.0, eta_deg=1.0)]
    rel = relative_iae(rows, ["baseline", "rd3"])
    az, eta = rel["rd3"]["az"], rel["rd3"]["eta_deg"]
    assert az["n_pairs"] == 5 and az["n_bounded"] == 2          # sample 5: infra, left out
    assert az["ratio"]["p50"] == pytest.approx(0.75)            # median of 0.5 and 1.0
    assert eta["ratio"]["p5"] == pytest.approx(0.2 + 0.05 * (3.0 - 0.2))
    assert (az["only_reference_diverged"], az["only_controller_diverged"],
            az["both_diverged"]) == (1, 1, 1)
    assert (az["better"], az["worse"]) == (2, 1)                 # 0.5 and sample 2 / sample 3
    assert (eta["better"], eta["worse"]) == (2, 2)
    assert relative_iae(rows, ["rd1", "rd3"]) == {}              # no baseline, no measure


def test_summary_reports_relative_iae_from_real_rows(campaign):
    """The summary carries the measure for every non-baseline controller, on every channel
    the runs report, and report.md shows it."""
    from vfa.sim.campaign.report import markdown

    spec, recs = campaign[0], campaign[1]
    s = summarize(spec, records_to_rows(recs), runner=SYN)
    assert set(s["relative_iae"]) == {"rd1", "rd3"}
    assert set(s["relative_iae"]["rd3"]) == {"y"}
    assert s["relative_iae"]["rd3"]["y"]["n_bounded"] > 0
    assert "## Integral of |e| relative to the baseline" in markdown(s)


def test_rescue_rate_per_region_counts_only_samples_inside(campaign):
    """Per region, the paired outcomes are over the samples inside the box only, and the
    report's "where the baseline fails" row is only_rd3 / (only_rd3 + neither)."""
    from vfa.sim.campaign.report import markdown

    spec, recs = campaign[0], campaign[1]
    rows = records_to_rows(recs)
    s = summarize(spec, rows, runner=SYN)
    judged = {(r["run"], r["controller"]): r["outcome"] == "success" for r in rows
              if r["outcome"] in ("success", "failure")}
    inside = {r["run"] for r in rows if r["actuator.omega_n"] >= 1.5}
    pairs = [i for i in inside if (i, "baseline") in judged and (i, "rd3") in judged]
    fails = [i for i in pairs if not judged[(i, "baseline")]]
    rescued = sum(judged[(i, "rd3")] for i in fails)
    d = s["regions"]["fast"]["paired"]["baseline|rd3"]
    assert d["n"] == len(pairs) and d["only_rd3"] + d["neither"] == len(fails)
    assert d["only_rd3"] == rescued
    assert f"| fast | rd3 | {rescued} | {len(fails)} |" in markdown(s)
