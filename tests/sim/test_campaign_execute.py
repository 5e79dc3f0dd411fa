"""Campaign execution on a LocalCluster: determinism across worker counts, resume, faults.

The mechanics tests use the synthetic runner (``vfa.sim.campaign.synthetic``: a cheap
closed loop whose outcome depends on every sampled parameter) so that they stay fast;
the real simulator is exercised by ``test_campaign_real_simulator_python_backend``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from vfa.sim.campaign.errors import CampaignError
from vfa.sim.campaign.execute import run_campaign
from vfa.sim.campaign.journal import read_journal
from vfa.sim.campaign.spec import parse_spec

SYN = "vfa.sim.campaign.synthetic:run"
VOLATILE = {"wall_time", "worker", "run_wall_time", "wall_time_s", "wall_per_sim_second"}


def _spec(runs=8, faults=None, t_final=30.0, timeout=30.0, seed=5, max_attempts=3):
    d = {"campaign": {"scenario": "none", "controllers": ["baseline", "rd3"], "runs": runs,
                      "seed": seed, "backend": "python", "t_final": t_final,
                      "timeout": timeout, "max_attempts": max_attempts},
         "parameters": {"actuator": {
             "omega_n": {"dist": "log-uniform", "low": 0.3, "high": 3.0},
             "zeta": {"dist": "uniform", "low": 0.3, "high": 2.5}}}}
    if faults:
        d["test_faults"] = faults
    return parse_spec(d)


def _stable(records):
    out = {}
    for k, r in records.items():
        r = {a: b for a, b in r.items() if a not in VOLATILE}
        r["metrics"] = {a: b for a, b in r.get("metrics", {}).items() if a not in VOLATILE}
        out[k] = r
    return out


def _rows(path):
    import pyarrow.parquet as pq

    t = pq.read_table(path).to_pylist()
    return {(r["run"], r["controller"]): {k: v for k, v in r.items() if k not in VOLATILE}
            for r in t}


def test_results_identical_for_one_and_two_workers_and_after_resume(tmp_path):
    spec = _spec(runs=8)
    one = run_campaign(spec, tmp_path / "w1", workers=1, progress=False, runner=SYN,
                       write_plots=False)
    two = run_campaign(spec, tmp_path / "w2", workers=2, progress=False, runner=SYN,
                       write_plots=False)
    assert one.n_new == two.n_new == 16 and not one.interrupted
    j1, j2 = (read_journal(p / "journal.jsonl") for p in (tmp_path / "w1", tmp_path / "w2"))
    assert _stable(j1) == _stable(j2)
    assert _rows(tmp_path / "w1" / "runs.parquet") == _rows(tmp_path / "w2" / "runs.parquet")
    # both controllers saw the same sample (paired design)
    assert j1[(3, "baseline")]["params"] == j1[(3, "rd3")]["params"]

    # interrupted after 5 records, then resumed: same results, nothing redone
    part = run_campaign(spec, tmp_path / "ir", workers=2, progress=False, runner=SYN,
                        write_plots=False, stop_after=5)
    assert part.interrupted and part.n_new == 5
    assert not (tmp_path / "ir" / "runs.parquet").exists()  # no results from a partial run
    done = set(read_journal(tmp_path / "ir" / "journal.jsonl"))
    import io

    msg = io.StringIO()
    rest = run_campaign(spec, tmp_path / "ir", workers=2, progress=False, runner=SYN,
                        write_plots=False, stream=msg)
    assert rest.n_skipped == len(done) >= 5 and rest.n_new == 16 - len(done)
    assert f"{len(done)} of 16 runs already recorded (skipped)" in msg.getvalue()
    assert {(r["run"], r["controller"]) for r in rest.records}.isdisjoint(done)
    assert _stable(read_journal(tmp_path / "ir" / "journal.jsonl")) == _stable(j1)
    assert _rows(tmp_path / "ir" / "runs.parquet") == _rows(tmp_path / "w1" / "runs.parquet")

    # extending the campaign (more runs) reuses everything already there
    more = run_campaign(spec.with_overrides(runs=9), tmp_path / "w1", workers=1,
                        progress=False, runner=SYN, write_plots=False)
    assert more.n_skipped == 16 and more.n_new == 2

    # another spec identity (other seed) is refused, nothing written
    with pytest.raises(CampaignError, match="another campaign"):
        run_campaign(_spec(runs=8, seed=6), tmp_path / "w1", workers=1, progress=False,
                     runner=SYN, write_plots=False)


def test_faults_are_rows_not_crashes(tmp_path):
    # max_attempts = 2: every infrastructure failure is retried once (keeps the test short)
    spec = _spec(runs=6, t_final=5.0, timeout=2.0, max_attempts=2,
                 faults={"raise": [1], "exit_once": [2], "exit_always": [3], "hang": [4]})
    out = run_campaign(spec, tmp_path, workers=2, progress=False, runner=SYN,
                       write_plots=False)
    assert not out.interrupted and out.n_new == 12 and out.n_retries == 6
    j = read_journal(tmp_path / "journal.jsonl")
    for c in spec.controllers:
        assert j[(0, c)]["status"] == "ok" and j[(5, c)]["status"] == "ok"
        assert j[(0, c)]["attempt"] == 1
        assert j[(1, c)]["status"] == "error" and j[(1, c)]["attempt"] == 2
        assert "injected exception" in j[(1, c)]["message"]
        # the worker died on the first try, was replaced, Dask's rerun succeeded
        assert j[(2, c)]["status"] == "ok" and j[(2, c)]["attempt"] == 1
        assert (tmp_path / ".faults" / f"exit_once-2-{c}").exists()
        assert j[(3, c)]["status"] == "worker_died" and j[(3, c)]["attempt"] == 2
        assert "died twice" in j[(3, c)]["message"]
        assert j[(4, c)]["status"] == "timeout" and j[(4, c)]["attempt"] == 2
        assert "2 s wall-clock limit" in j[(4, c)]["message"]
    # retrying a worker-killing run gives the same numbers as an undisturbed one
    clean = run_campaign(_spec(runs=6, t_final=5.0, timeout=2.0), tmp_path / "clean",
                         workers=1, progress=False, runner=SYN, write_plots=False)
    cj = read_journal(clean.out_dir / "journal.jsonl")
    assert _stable(cj)[(2, "rd3")]["metrics"] == _stable(j)[(2, "rd3")]["metrics"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    rd3 = summary["controllers"]["rd3"]
    assert rd3["status_counts"] == {"error": 1, "ok": 3, "timeout": 1, "worker_died": 1}
    # infrastructure failures are listed apart, not counted in the success rate
    assert (rd3["n_judged"], rd3["n_infra"]) == (3, 3)
    assert [(w["run"], w["status"], w["attempts"]) for w in rd3["infra_failures"]] == \
        [(1, "error", 2), (3, "worker_died", 2), (4, "timeout", 2)]
    assert all(w["status"] == "ok" for w in rd3["worst_runs"])
    assert summary["infra_failures"]["n"] == 6


def test_cli_errors_write_nothing_and_interrupt_resumes(tmp_path):
    from vfa.sim.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text('[campaign]\nscenario = "fig6-1a"\ncontrollers = ["rd1"]\nruns = 2\n'
                   'seed = 1\n[parameters.actuator]\nomega = 1.0\n')
    assert main(["campaign", str(bad), "--out", str(tmp_path / "o1")]) == 2
    assert not (tmp_path / "o1").exists()

    spec = tmp_path / "syn.toml"
    spec.write_text('[campaign]\nscenario = "none"\ncontrollers = ["rd1", "rd3"]\nruns = 400\n'
                    'seed = 1\nbackend = "python"\nt_final = 100.0\n'
                    '[parameters.actuator]\ntau = { dist = "uniform", low = 0.5, high = 5 }\n')
    out = tmp_path / "o2"
    cmd = [sys.executable, "-m", "vfa.sim.cli", "campaign", str(spec), "--out", str(out),
           "--workers", "2", "--no-plots", "--runner", SYN]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    journal = out / "journal.jsonl"
    t0 = time.time()
    while time.time() - t0 < 60:
        if journal.exists() and journal.read_text().count("\n") >= 20:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "rerun the same command to resume" in err
    n_done = len(read_journal(journal))
    assert 20 <= n_done < 800
    # --allow-code-change: an edit of the tree by someone else between the two processes
    # must not make this test flaky (identity checks: test_campaign_reliability.py)
    res = subprocess.run(cmd + ["--quiet", "--allow-code-change"], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert f"{n_done} of 800 runs already recorded (skipped)" in res.stderr
    assert f"800 runs ({800 - n_done} new, {n_done} skipped)" in res.stdout
    assert len(read_journal(journal)) == 800
    assert (out / "runs.csv").read_text().count("\n") == 801


def test_campaign_real_simulator_python_backend(tmp_path):
    """A tiny campaign through the vfa simulator (python backend, 3 s runs)."""
    spec = parse_spec({
        "campaign": {"scenario": "fig4-5b", "controllers": ["baseline", "rd1"], "runs": 3,
                     "seed": 1, "backend": "python", "t_final": 3.0, "timeout": 120.0},
        "parameters": {"actuator": {"tau": {"dist": "uniform", "low": 0.05, "high": 0.2}},
                       "lambda_scale": {"dist": "uniform", "low": 0.5, "high": 1.5}}})
    out = run_campaign(spec, tmp_path, workers=2, progress=False, write_plots=True)
    j = read_journal(tmp_path / "journal.jsonl")
    assert len(j) == 6
    for r in j.values():
        assert r["status"] in ("ok", "diverged"), r["message"]
        assert r["metrics"]["t_final"] == 3.0
    assert "summary.json" in out.files and "settled_error_hist.png" in out.files
    # 3 s runs end before fig4-5b's first command step (10 s): not judged, and said so
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["not_judged"]["n"] == 6
    assert all("before the first command segment" in why
               for why in summary["not_judged"]["reasons"])
    assert all(d["n_judged"] == 0 and d["success_rate"] is None
               for d in summary["controllers"].values())
    assert "success_map.png" not in out.files  # nothing judged to map
    # the same runs in this process (no Dask) give the same metrics: worker-independent
    from vfa.sim.campaign.adapter import run as run_one

    for (i, c) in [(0, "baseline"), (2, "rd1")]:
        mine = run_one("fig4-5b", spec.parameters_of(i), c, "python", {})
        theirs = j[(i, c)]["metrics"]
        assert {k: v for k, v in mine.items() if k not in VOLATILE} == \
            {k: v for k, v in theirs.items() if k not in VOLATILE}


@pytest.mark.skipif(not os.environ.get("VFA_SLOW"), reason="slow (set VFA_SLOW=1); the "
                    "benchmark runs it too")
def test_campaign_40_runs_determinism_slow(tmp_path):
    from vfa.sim.campaign.bench import determinism_check

    report = determinism_check(tmp_path, runs=40, t_final=60.0)
    assert report["identical_1_vs_2_workers"] and report["identical_after_resume"]


def test_existing_scheduler(tmp_path):
    """--scheduler: the campaign runs on a cluster it did not start (and leaves it running)."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster:
        out = run_campaign(_spec(runs=3, t_final=5.0), tmp_path,
                           scheduler=cluster.scheduler_address, progress=False, runner=SYN,
                           write_plots=False)
        assert out.n_new == 6
        with Client(cluster.scheduler_address) as c:
            assert len(c.scheduler_info()["workers"]) == 1
    with pytest.raises(CampaignError, match="--workers"):
        run_campaign(_spec(runs=1), tmp_path / "x", scheduler="tcp://127.0.0.1:1", workers=2,
                     progress=False, runner=SYN, write_plots=False)
    assert not (tmp_path / "x").exists()


def test_journal_tolerates_a_torn_last_line(tmp_path):
    p = tmp_path / "journal.jsonl"
    p.write_text('{"run": 0, "controller": "rd1", "status": "ok"}\n{"run": 1, "contr')
    assert set(read_journal(p)) == {(0, "rd1")}
    from vfa.sim.campaign.journal import Journal

    with Journal(p) as j:
        j.append({"run": 2, "controller": "rd1", "status": "ok"})
    assert set(read_journal(p)) == {(0, "rd1"), (2, "rd1")}
    assert Path(p).read_text().splitlines()[-1].startswith('{"controller": "rd1"')
