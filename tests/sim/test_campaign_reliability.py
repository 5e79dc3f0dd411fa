"""Issue 11 ("Reliability first"): Ctrl-C, campaign identity and lock, resume refusals,
step-size check, retries of infrastructure failures, runs that cannot be judged.

Mechanics use the synthetic runner (``vfa.sim.campaign.synthetic``) so that they stay
fast; the step-size tests go through the real simulator with 1-s runs.
"""

from __future__ import annotations

import fcntl
import io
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
from vfa.sim.campaign.spec import load_spec, parse_spec

SYN = "vfa.sim.campaign.synthetic:run"
VOLATILE = {"wall_time", "worker", "run_wall_time", "wall_time_s", "wall_per_sim_second"}
SCENARIOS = Path(__file__).resolve().parents[2] / "sim" / "scenarios"


def _spec(runs=2, seed=5, scenario="none", t_final=2.0, faults=None, **camp):
    d = {"campaign": {"name": "rel", "scenario": scenario, "controllers": ["baseline", "rd3"],
                      "runs": runs, "seed": seed, "backend": "python", "t_final": t_final,
                      "timeout": 60.0, **camp},
         "parameters": {"actuator": {"tau": {"dist": "uniform", "low": 0.5, "high": 5.0}}}}
    if faults:
        d["test_faults"] = faults
    return parse_spec(d)


def _run(spec, out, **kw):
    kw.setdefault("workers", 1)
    return run_campaign(spec, out, progress=False, runner=SYN, write_plots=False,
                        stream=io.StringIO(), **kw)


def _stable(records):
    """Records without wall times, worker names and the identity (which includes the code
    version: the tree may be edited between two processes of a test)."""
    out = {}
    for k, r in records.items():
        r = {a: b for a, b in r.items() if a not in VOLATILE and a != "campaign"}
        r["metrics"] = {a: b for a, b in r.get("metrics", {}).items() if a not in VOLATILE}
        out[k] = r
    return out


def _rows(path):
    import pyarrow.parquet as pq

    return {(r["run"], r["controller"]): {k: v for k, v in r.items() if k not in VOLATILE}
            for r in pq.read_table(path).to_pylist()}


def _wait(cond, timeout):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.05)
    return cond()


def _live_in_group(pgid):
    """Pids of live (not zombie) processes in process group ``pgid`` (Linux /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(d.name))
    return out


# ------------------------------------------------------------------- item 4: Ctrl-C
CTRL_C_SPEC = """[campaign]
name = "ctrlc"
scenario = "none"
controllers = ["baseline", "rd3"]
runs = 24
seed = 3
backend = "python"
t_final = 20.0
timeout = 300.0
[parameters.actuator]
tau = { dist = "uniform", low = 0.5, high = 5 }
"""


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_ctrl_c_to_the_process_group_stops_within_5_s_and_resume_is_identical(tmp_path):
    spec = tmp_path / "ctrlc.toml"
    # run 12 hangs on its first try (both controllers: both workers stuck in a run)
    spec.write_text(CTRL_C_SPEC + "[test_faults]\nhang_once = [12]\n")
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "vfa.sim.cli", "campaign", str(spec), "--out", str(out),
           "--workers", "2", "--no-plots", "--quiet", "--runner", SYN]
    # its own session: the test (not a terminal) decides who gets the SIGINT
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        markers = [out / ".faults" / f"hang_once-12-{c}" for c in ("baseline", "rd3")]
        _wait(lambda: all(m.exists() for m in markers) or proc.poll() is not None, 120)
        assert proc.poll() is None, proc.communicate()
        n_before = len(read_journal(out / "journal.jsonl"))
        assert n_before >= 1
        # item 5(d): a second campaign on the same --out fails at once (the first is busy)
        second = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        assert second.returncode == 2, second.stderr
        assert "in use by another campaign" in second.stderr
        assert "Traceback" not in second.stderr
        # Ctrl-C in a terminal: SIGINT to the whole process group (parent and workers)
        os.killpg(proc.pid, signal.SIGINT)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=120)
        elapsed = time.monotonic() - t0
    finally:
        if proc.poll() is None:  # the test started this group: end it on failure
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert elapsed < 5.0, (elapsed, err)
    assert proc.returncode == 130, err
    assert "interrupted (Ctrl-C)" in err and "rerun the same command to resume" in err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert _wait(lambda: not _live_in_group(proc.pid), 5.0), _live_in_group(proc.pid)
    done = read_journal(out / "journal.jsonl")
    assert len(done) >= n_before and (12, "baseline") not in done
    # rerun the same command (--allow-code-change: edits of the tree by someone else between
    # the two processes must not make this test flaky; identity: tests below)
    res = subprocess.run(cmd + ["--allow-code-change"], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert f"{len(done)} of 48 runs already recorded (skipped)" in res.stderr
    # ... gives what an uninterrupted campaign gives (faults are not part of the identity)
    ref_spec = tmp_path / "ref.toml"
    ref_spec.write_text(CTRL_C_SPEC)
    ref = run_campaign(load_spec(ref_spec), tmp_path / "ref", workers=2, progress=False,
                       runner=SYN, write_plots=False, stream=io.StringIO())
    assert not ref.interrupted and ref.n_new == 48
    assert _stable(read_journal(out / "journal.jsonl")) == \
        _stable(read_journal(tmp_path / "ref" / "journal.jsonl"))
    assert _rows(out / "runs.parquet") == _rows(tmp_path / "ref" / "runs.parquet")


# ---------------------------------------------- item 5: identity, refusals and the lock
def test_records_carry_the_identity_and_an_edited_scenario_file_is_refused(tmp_path, capsys):
    scen = tmp_path / "fig6-1b.toml"
    scen.write_bytes((SCENARIOS / "fig6-1b.toml").read_bytes())
    spec = _spec(scenario=str(scen))
    out = tmp_path / "o"
    _run(spec, out)
    meta = json.loads((out / "campaign.json").read_text())
    j = read_journal(out / "journal.jsonl")
    assert len(j) == 4 and {r["campaign"] for r in j.values()} == {meta["identity"]}
    assert _run(spec.with_overrides(runs=3), out).n_skipped == 4  # unchanged: extends
    scen.write_text(scen.read_text().replace("t_final = 2990.0", "t_final = 300.0"))
    with pytest.raises(CampaignError, match=r"scenario file fig6-1b\.toml changed since the "
                       r"campaign started \(sha256 [0-9a-f]{12}\.\. -> [0-9a-f]{12}\.\.\)"):
        _run(spec.with_overrides(runs=4), out)
    assert len(read_journal(out / "journal.jsonl")) == 6  # nothing added
    # the CLI: one line, exit 2
    toml = tmp_path / "c.toml"
    toml.write_text(f'[campaign]\nname = "rel"\nscenario = "{scen}"\ncontrollers = '
                    '["baseline", "rd3"]\nruns = 4\nseed = 5\nbackend = "python"\n'
                    't_final = 2.0\n')
    from vfa.sim.cli import main

    capsys.readouterr()
    assert main(["campaign", str(toml), "--out", str(out), "--quiet", "--no-plots",
                 "--runner", SYN]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vfa campaign: error: ") and "scenario file fig6-1b.toml changed" \
        in err and err.count("\n") == 1


def test_a_journal_without_campaign_json_or_with_foreign_records_is_not_adopted(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    _run(_spec(seed=5), a)
    _run(_spec(seed=6), b)
    (a / "campaign.json").unlink()
    for spec in (_spec(seed=6), _spec(seed=5)):  # neither another spec nor the same one
        with pytest.raises(CampaignError, match="journal.jsonl .*but no campaign.json"):
            _run(spec, a)
    # a record another campaign wrote (other seed), appended to this campaign's journal
    c = tmp_path / "c"
    _run(_spec(seed=5), c)
    foreign = (b / "journal.jsonl").read_text().splitlines()[0]
    with open(c / "journal.jsonl", "a") as fh:
        fh.write(foreign + "\n")
    with pytest.raises(CampaignError, match=r"journal.jsonl line 5: record of another "
                                            r"campaign"):
        _run(_spec(seed=5), c)


def test_a_malformed_journal_record_is_a_named_error(tmp_path, capsys):
    out = tmp_path / "o"
    _run(_spec(), out)
    good = (out / "journal.jsonl").read_text()
    (out / "journal.jsonl").write_text(good + '{"run": 0, "controller": "rd3"}\n')
    with pytest.raises(CampaignError, match=r"journal.jsonl line 5: record without 'status'"):
        _run(_spec(), out)
    toml = tmp_path / "c.toml"
    toml.write_text('[campaign]\nname = "rel"\nscenario = "none"\ncontrollers = '
                    '["baseline", "rd3"]\nruns = 2\nseed = 5\nbackend = "python"\n'
                    't_final = 2.0\n[parameters.actuator]\n'
                    'tau = { dist = "uniform", low = 0.5, high = 5.0 }\n')
    from vfa.sim.cli import main

    capsys.readouterr()
    assert main(["campaign", str(toml), "--out", str(out), "--quiet", "--runner", SYN]) == 2
    assert "line 5: record without 'status'" in capsys.readouterr().err
    (out / "journal.jsonl").write_text(good + "not json\n")
    with pytest.raises(CampaignError, match="line 5: malformed record"):
        _run(_spec(), out)
    # a torn last line (crash mid-write) is not an error: that run is redone
    (out / "journal.jsonl").write_text(good + '{"run": 1, "contr')
    assert _run(_spec(runs=3), out).n_new == 2


def test_one_campaign_per_directory(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    fd = os.open(out / "campaign.lock", os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running campaign holds it
        t0 = time.monotonic()
        with pytest.raises(CampaignError, match="in use by another campaign"):
            _run(_spec(), out)
        assert time.monotonic() - t0 < 30.0  # at once, not after the other one
        assert not (out / "journal.jsonl").exists() and not (out / "campaign.json").exists()
    finally:
        os.close(fd)
    assert _run(_spec(), out).n_new == 4


def test_a_code_change_is_refused_unless_allowed(tmp_path, monkeypatch):
    from vfa.sim.campaign import identity

    out = tmp_path / "o"
    _run(_spec(), out)
    old_id = json.loads((out / "campaign.json").read_text())["identity"]
    real = identity.code_version()
    monkeypatch.setattr(identity, "code_version",
                        lambda: {**real, "source_sha256": "0" * 64})
    with pytest.raises(CampaignError, match=r"the code changed since the campaign started "
                                            r".*--allow-code-change"):
        _run(_spec(runs=3), out)
    more = _run(_spec(runs=3), out, allow_code_change=True)
    assert (more.n_skipped, more.n_new) == (4, 2)
    meta = json.loads((out / "campaign.json").read_text())
    assert meta["identity"] != old_id and set(meta["accepted"]) == {old_id, meta["identity"]}
    assert [h["event"] for h in meta["history"]] == ["started", "--allow-code-change"]
    j = read_journal(out / "journal.jsonl")
    assert {k: r["campaign"] == old_id for k, r in j.items()} == \
        {(i, c): i < 2 for i in range(3) for c in ("baseline", "rd3")}
    # with the new code in place the campaign resumes without the flag
    assert _run(_spec(runs=3), out).n_skipped == 6


# ------------------------------------------ item 7: step size, retries, not-judged runs
def _tiny_real_spec(tmp_path, dt):
    toml = tmp_path / "dt.toml"
    toml.write_text('[campaign]\nscenario = "fig4-5a"\ncontrollers = ["baseline"]\nruns = 2\n'
                    f'seed = 1\nbackend = "python"\nt_final = 1.0\ntimeout = 120.0\n'
                    f'[parameters]\ndt = {dt}\n')
    return toml


def test_campaign_refuses_a_step_size_vfa_sim_refuses(tmp_path, capsys):
    from vfa.sim.cli import main

    out = tmp_path / "o"
    assert main(["campaign", str(_tiny_real_spec(tmp_path, 0.02)), "--out", str(out),
                 "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vfa campaign: error: dt = 0.02 s exceeds the RK4 stability limit")
    assert "run 0, controller baseline" in err
    assert not out.exists()
    # a bad fixed dt is a named error too (was a ZeroDivisionError traceback)
    assert main(["campaign", str(_tiny_real_spec(tmp_path, 0.0)), "--out", str(out),
                 "--quiet", "--no-plots"]) == 2
    assert "parameter 'dt' must be a finite number of seconds > 0" in capsys.readouterr().err
    assert main(["campaign", str(_tiny_real_spec(tmp_path, 0.005)), "--out", str(out),
                 "--t-final", "nan"]) == 2
    assert "--t-final must be a positive finite number" in capsys.readouterr().err
    assert not out.exists()


def test_a_sampled_dt_above_the_limit_is_an_error_record_naming_it(tmp_path):
    spec = parse_spec({"campaign": {"scenario": "fig4-5a", "controllers": ["baseline"],
                                    "runs": 2, "seed": 1, "backend": "python",
                                    "t_final": 1.0, "timeout": 120.0},
                       "parameters": {"dt": {"dist": "grid", "values": [0.005, 0.02]}}})
    out = run_campaign(spec, tmp_path, workers=1, progress=False, write_plots=False,
                       stream=io.StringIO())
    j = read_journal(tmp_path / "journal.jsonl")
    assert j[(0, "baseline")]["status"] == "ok"
    bad = j[(1, "baseline")]
    assert bad["status"] == "error" and "exceeds the RK4 stability limit" in bad["message"]
    assert bad["retryable"] is False and bad["attempt"] == 1 and out.n_retries == 0


def test_infra_failures_are_retried_across_resumes_and_reported_apart(tmp_path):
    d = tmp_path / "o"
    # the worker running run 0 dies on every try of its first attempt (worker_died); run 2
    # hangs on its first try (timeout); with max_attempts = 1 both are final. (Run 0 comes
    # first so that no death can hit a worker holding run 2's result: a finished result
    # not yet fetched is recomputed by Dask, and the hang_once hook would not hang again.)
    faults = {"exit_first": [0], "hang_once": [2]}
    spec = _spec(runs=3, t_final=5.0, faults=faults, timeout=2.0, max_attempts=1)
    first = _run(spec, d, workers=2)
    j = read_journal(d / "journal.jsonl")
    for c in spec.controllers:
        assert (j[(0, c)]["status"], j[(0, c)]["attempt"]) == ("worker_died", 1)
        assert (j[(2, c)]["status"], j[(2, c)]["attempt"]) == ("timeout", 1)
        assert j[(0, c)]["max_attempts"] == 1
    s = json.loads((d / "summary.json").read_text())
    rd3 = s["controllers"]["rd3"]
    ok = j[(1, "rd3")]["metrics"]["success"]
    assert (rd3["n"], rd3["n_judged"], rd3["n_infra"], rd3["n_success"]) == (3, 1, 2, int(ok))
    assert rd3["success_rate"] == float(ok)  # successes / judged: infra counts neither way
    assert [(w["run"], w["status"]) for w in rd3["infra_failures"]] == \
        [(0, "worker_died"), (2, "timeout")]
    assert s["infra_failures"]["n"] == 4
    assert "## Infrastructure failures (4;" in (d / "report.md").read_text()
    assert first.n_retries == 0
    # a resume with a higher bound retries them (attempt 2); the journal keeps the history
    again = _run(spec.with_overrides(max_attempts=2), d, workers=2)
    assert (again.n_skipped, again.n_new) == (2, 4)
    j = read_journal(d / "journal.jsonl")
    for c in spec.controllers:
        for i in (0, 2):
            assert (j[(i, c)]["status"], j[(i, c)]["attempt"]) == ("ok", 2)
    lines = [json.loads(x) for x in (d / "journal.jsonl").read_text().splitlines()]
    assert [(r["status"], r["attempt"]) for r in lines if r["run"] == 0
            and r["controller"] == "rd3"] == [("worker_died", 1), ("ok", 2)]
    s = json.loads((d / "summary.json").read_text())
    assert s["infra_failures"]["n"] == 0 and s["controllers"]["rd3"]["n_judged"] == 3
    # the bound holds across resumes: nothing left to retry
    assert _run(spec.with_overrides(max_attempts=2), d).n_new == 0


def test_in_session_retry_of_a_timeout(tmp_path):
    spec = _spec(runs=2, t_final=5.0, faults={"hang_once": [1]}, timeout=2.0)
    out = _run(spec, tmp_path, workers=2)
    j = read_journal(tmp_path / "journal.jsonl")
    assert out.n_retries == 2 and out.n_new == 4
    assert all((j[(1, c)]["status"], j[(1, c)]["attempt"]) == ("ok", 2)
               for c in spec.controllers)


def test_not_judged_runs_count_neither_way(tmp_path):
    from vfa.sim.campaign.write import write_all

    spec = parse_spec({"campaign": {"scenario": "none", "controllers": ["rd3"], "runs": 4,
                                    "seed": 0}})
    why = "run ends at 20 s before the first command segment is complete (first ...)"

    def rec(i, status, success, reason=""):
        m = {"diverged": status == "diverged", "success": success, "success_reason": reason,
             "step_size": 1.0, "settled_error": 0.01 if success is not False else 0.5}
        return {"run": i, "controller": "rd3", "status": status, "message": "", "params": {},
                "metrics": m, "wall_time": 0.1, "worker": "w", "attempt": 1}

    recs = [rec(0, "ok", True), rec(1, "ok", False), rec(2, "ok", None, why),
            rec(3, "diverged", False)]
    write_all(tmp_path, spec, recs, runner=SYN, write_plots=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    d = s["controllers"]["rd3"]
    assert (d["n"], d["n_judged"], d["n_success"], d["n_not_judged"]) == (4, 3, 1, 1)
    assert d["success_rate"] == pytest.approx(1 / 3)
    assert s["not_judged"] == {"n": 1, "reasons": {why: 1}}
    rows = _rows(tmp_path / "runs.parquet")
    assert rows[(2, "rd3")]["success"] is None and rows[(2, "rd3")]["outcome"] == "not_judged"
    assert "## Not judged (1 runs)" in (tmp_path / "report.md").read_text()
