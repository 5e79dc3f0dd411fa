"""Campaigns on a Dask cluster the campaign did not start: a real scheduler and real worker
processes (``dask scheduler`` / ``dask worker`` subprocesses), with threaded workers.

* threaded workers (1, 2, 4 threads; 2 workers x 2 threads) finish the real simulator's
  campaign (compiled backend, three controllers) with per-run records bitwise equal to the
  process LocalCluster run of the same spec, twice in a row (the lock-order deadlock of
  cached properties vs the SX lock, and any thread-dependent result, fail this);
* a worker frozen with SIGSTOP mid-campaign stops the campaign after ``stall_timeout`` with
  one line naming the runs in flight; the journal keeps every finished run and ``--resume``
  on a healthy worker completes it with records equal to an uninterrupted campaign.
"""

from __future__ import annotations

import io
import os
import signal
import threading
import time

import pytest
from vfa.sim.campaign.errors import CampaignError
from vfa.sim.campaign.execute import run_campaign
from vfa.sim.campaign.external import dask_processes
from vfa.sim.campaign.journal import read_journal
from vfa.sim.campaign.spec import parse_spec

SYN = "vfa.sim.campaign.synthetic:run"
VOLATILE = {"wall_time", "worker", "run_wall_time", "wall_time_s", "wall_per_sim_second",
            "cpu_time", "cpu_time_s", "library"}


def _stable(records: dict) -> dict:
    out = {}
    for k, r in records.items():
        r = {a: b for a, b in r.items() if a not in VOLATILE}
        r["metrics"] = {a: b for a, b in r.get("metrics", {}).items() if a not in VOLATILE}
        out[k] = r
    return out


def _real_spec(runs: int = 4):
    """Three controllers of fig6-1b (second-order actuators) on sampled actuators and
    effectiveness, the real simulator, compiled backend; the dihedral command starts away
    from the trim, so every run is a transient in which all three laws act (and adapt)."""
    return parse_spec({
        "campaign": {"scenario": "fig6-1b", "controllers": ["baseline", "rd1", "rd3"],
                     "runs": runs, "seed": 11, "backend": "compiled", "t_final": 25.0,
                     "timeout": 120.0},
        "parameters": {"actuator": {
            "omega_n": {"dist": "log-uniform", "low": 0.6, "high": 3.0},
            "zeta": {"dist": "uniform", "low": 0.5, "high": 2.0}},
            "lambda_scale": {"dist": "uniform", "low": 0.4, "high": 1.0},
            "commands": {"eta_deg": {"initial": {"dist": "uniform", "low": 10.5,
                                                 "high": 11.5}}}}})


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The process LocalCluster run of the real spec (one single-threaded worker per core)."""
    out = tmp_path_factory.mktemp("local")
    res = run_campaign(_real_spec(), out, workers=2, progress=False, write_plots=False)
    assert res.n_new == 12 and not res.interrupted and res.backend == "compiled"
    return _stable(read_journal(out / "journal.jsonl"))


#: CI runs the configurations with the most threads per process (where a lock-order
#: inversion shows); ``VFA_SLOW=1`` adds 1 and 2 threads (the same check, ~45 s more), and
#: ``python -m vfa.sim.campaign.bench --threads`` times all four on a larger campaign.
_SLOW = pytest.mark.skipif(not os.environ.get("VFA_SLOW"), reason="set VFA_SLOW=1")


@pytest.mark.parametrize("threads", [pytest.param([1], marks=_SLOW),
                                     pytest.param([2], marks=_SLOW), [4], [2, 2]],
                         ids=["1x1", "1x2", "1x4", "2x2"])
def test_threaded_workers_finish_with_records_equal_to_a_local_cluster(tmp_path, reference,
                                                                       threads):
    with dask_processes(tmp_path / "dask", threads) as (address, _):
        for attempt in ("a", "b"):  # twice in a row on the same workers
            out = tmp_path / attempt
            res = run_campaign(_real_spec(), out, scheduler=address, progress=False,
                               write_plots=False, stall_timeout=90.0)
            assert res.n_new == 12 and not res.stalled and not res.interrupted
            mine = _stable(read_journal(out / "journal.jsonl"))
            assert {k: r["status"] for k, r in mine.items()} == \
                {k: r["status"] for k, r in reference.items()}
            assert mine == reference


def _syn_spec(runs: int = 10):
    return parse_spec({
        "campaign": {"scenario": "none", "controllers": ["baseline", "rd3"], "runs": runs,
                     "seed": 5, "backend": "python", "t_final": 400.0, "timeout": 60.0},
        "parameters": {"actuator": {
            "omega_n": {"dist": "log-uniform", "low": 0.3, "high": 3.0},
            "zeta": {"dist": "uniform", "low": 0.3, "high": 2.5}}}})


def test_a_frozen_worker_stops_the_campaign_which_resume_completes(tmp_path):
    """SIGSTOP one of two workers after the first records: the campaign stops after the
    stall timeout naming the runs in flight; --resume (other workers) completes it."""
    whole = tmp_path / "whole"
    ref = run_campaign(_syn_spec(), whole, workers=1, progress=False, runner=SYN,
                       write_plots=False)
    assert ref.n_new == 20
    out = tmp_path / "stalled"
    with dask_processes(tmp_path / "dask1", [1, 1]) as (address, pids):
        frozen = pids[0]
        msg = io.StringIO()

        def freeze_later() -> None:
            while not (out / "journal.jsonl").exists() or \
                    (out / "journal.jsonl").stat().st_size == 0:
                time.sleep(0.02)
            os.kill(frozen, signal.SIGSTOP)

        t = threading.Thread(target=freeze_later, daemon=True)
        t.start()
        t0 = time.monotonic()
        res = run_campaign(_syn_spec(), out, scheduler=address, progress=False, runner=SYN,
                           write_plots=False, stall_timeout=6.0, stream=msg)
        took = time.monotonic() - t0
        os.kill(frozen, signal.SIGCONT)
    assert res.interrupted and len(res.stalled) >= 1, msg.getvalue()
    line = [ln for ln in msg.getvalue().splitlines() if "stalled" in ln]
    assert len(line) == 1 and "--resume" in line[0]
    for i, c in res.stalled:
        assert f"{c} run {i}" in line[0]
    assert took < 120
    kept = read_journal(out / "journal.jsonl")
    assert 1 <= len(kept) < 20 and not (out / "runs.parquet").exists()
    assert not set(res.stalled) & {k for k, r in kept.items() if r["status"] == "ok"}
    with dask_processes(tmp_path / "dask2", [2]) as (address, _):
        rest = run_campaign(_syn_spec(), out, scheduler=address, progress=False, runner=SYN,
                            write_plots=False, resume=True)
    assert not rest.interrupted and rest.n_skipped == len(kept) and \
        rest.n_new == 20 - len(kept)
    assert _stable(read_journal(out / "journal.jsonl")) == \
        _stable(read_journal(whole / "journal.jsonl"))


def test_resume_refuses_a_directory_without_a_campaign(tmp_path):
    with pytest.raises(CampaignError, match="no campaign to resume"):
        run_campaign(_syn_spec(2), tmp_path / "new", workers=1, progress=False, runner=SYN,
                     write_plots=False, resume=True)
    assert not (tmp_path / "new").exists()
