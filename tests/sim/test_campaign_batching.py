"""Campaign batching (``vfa.sim.campaign.batching``, ``vfa campaign --batch``): the journal,
runs table, summary and report of a campaign are the same with and without batching; a
batch task really advances its runs in the batched loop; runs it cannot take get the
single path's records."""

from __future__ import annotations

import csv
import io
import json

import pytest
import vfa.sim.campaign.batching as batching
from vfa.sim.campaign.execute import plan_jobs, run_campaign
from vfa.sim.campaign.journal import read_journal
from vfa.sim.campaign.spec import parse_spec

#: What differs between two runs of the same campaign with or without batching: times,
#: worker names, the creation time and the content hash of the summary that holds them.
VOLATILE = {"wall_time", "worker", "run_wall_time", "wall_time_s", "wall_per_sim_second",
            "created", "content_hash"}

SPEC = {"campaign": {"name": "batching", "scenario": "fig4-5a",
                     "controllers": ["baseline", "rd1"], "runs": 8, "seed": 11,
                     "backend": "compiled", "noise_seeds": "per-run"},
        # run lengths 6..14 s (all different: every batch has runs that finish early), and
        # Lambda* = -1 on runs 1 and 5 (both controllers leave the envelope mid-run)
        "parameters": {"t_final": {"dist": "uniform", "low": 6.0, "high": 14.0},
                       "lambda_scale": {"dist": "grid", "values": [1.0, -1.0, 0.3, 1.5]}}}


def _stable(v):
    if isinstance(v, dict):
        return {k: _stable(x) for k, x in v.items() if k not in VOLATILE}
    if isinstance(v, list):
        return [_stable(x) for x in v]
    return v


def _outputs(d):
    recs = {f"{k}": _stable({a: b for a, b in r.items() if a != "campaign"})
            for k, r in read_journal(d / "journal.jsonl").items()}
    with open(d / "runs.csv", newline="") as fh:
        rows = [{k: v for k, v in row.items() if k not in VOLATILE}
                for row in csv.DictReader(fh)]
    summary = _stable(json.loads((d / "summary.json").read_text()))
    report = [line for line in (d / "report.md").read_text().splitlines()
              if "content hash" not in line and "wall" not in line.lower()]
    return recs, rows, summary, report


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory):
    spec = parse_spec(SPEC)
    d = tmp_path_factory.mktemp("batching")
    out = {}
    for batch in (1, 4):
        res = run_campaign(spec, d / f"b{batch}", workers=1, progress=False,
                           write_plots=False, stream=io.StringIO(), batch=batch)
        assert not res.interrupted and res.n_new == 16
        out[batch] = _outputs(res.out_dir)
    return out


def test_campaign_reports_identical_with_and_without_batching(campaigns):
    one, four = campaigns[1], campaigns[4]
    recs = one[0]
    assert {r["status"] for r in recs.values()} == {"ok", "diverged"}
    assert len({r["metrics"]["t_end"] for r in recs.values()}) >= 6  # different lengths
    for a, b in zip(one, four, strict=True):
        assert a == b


def test_a_batch_task_runs_in_the_batched_loop(monkeypatch):
    """The batchable runs of a task never reach the single path; a run whose setup fails
    (here: an unknown controller) gets the single path's error record."""
    spec = parse_spec(SPEC)
    from vfa.sim.campaign.adapter import prepare_backend

    prep = prepare_backend(spec)
    ctx = dict(prep.context)
    batching.prepare_batched(spec, ctx, 4)
    jobs = [j for j in plan_jobs(spec, runner="vfa.sim.campaign.adapter:run",
                                 backend="compiled", context=ctx, fault_dir=None)
            if j.controller == "rd1"][:4]
    single = batching.execute_job
    seen = []
    monkeypatch.setattr(batching, "execute_job", lambda job: seen.append(job.key) or single(job))
    recs = batching.execute_batch(jobs)
    assert seen == [] and [r["run"] for r in recs] == [0, 1, 2, 3]
    assert [r["status"] for r in recs] == ["ok", "diverged", "ok", "ok"]
    from dataclasses import replace

    bad = replace(jobs[2], controller="nope")
    recs = batching.execute_batch([jobs[0], jobs[1], bad])
    assert seen == [(2, "nope")] and recs[2]["status"] == "error"


def test_plan_batches_keeps_faults_and_clairvoyant_single():
    spec = parse_spec({**SPEC, "campaign": {**SPEC["campaign"],
                                           "controllers": ["rd1", "clairvoyant"]}})
    jobs = plan_jobs(spec, runner="vfa.sim.campaign.adapter:run", backend="compiled",
                     context={}, fault_dir=None)
    tasks = batching.plan_batches(jobs, 4)
    assert [len(t) for t in tasks if t[0].controller == "rd1"] == [4, 4]
    assert all(len(t) == 1 for t in tasks if t[0].controller == "clairvoyant")
    assert all(len(t) == 1 for t in batching.plan_batches(jobs, 1))


def test_batch_below_one_is_refused_before_anything_is_written(tmp_path):
    from vfa.sim.campaign.errors import CampaignError

    with pytest.raises(CampaignError, match="--batch must be an integer >= 1"):
        run_campaign(parse_spec(SPEC), tmp_path / "o", batch=0, progress=False)
    assert not (tmp_path / "o").exists()
