"""Harm, rescue, recoverable (``vfa.sim.campaign.payoff``): counting on outcomes known by
construction, and a tiny real campaign with the clairvoyant end to end."""

from __future__ import annotations

import itertools
import json

import pyarrow.parquet as pq
import pytest
from vfa.sim.analysis.law_assumptions import failed_assumption
from vfa.sim.campaign.execute import run_campaign
from vfa.sim.campaign.job import Job, execute_job
from vfa.sim.campaign.payoff import classify, payoff
from vfa.sim.campaign.payoff_results import BEGIN, payoff_section, write_section
from vfa.sim.campaign.spec import parse_spec
from vfa.sim.campaign.write import write_all
from vfa.sim.scenarios.scenario import load_scenario

SCRIPTED = "vfa.sim.campaign.synthetic:scripted"
OMEGAS = [0.5, 0.7, 1.0, 1.5, 2.0]


@pytest.mark.parametrize("b,l,c", list(itertools.product(
    ["success", "failure", "not_judged", "infra", None], repeat=3)))
def test_classify_every_combination(b, l, c):
    got = classify(b, l, c)
    judged = ("success", "failure")
    if b not in judged or l not in judged:
        assert got == "not_judged"
    elif b == "success":
        assert got == ("kept" if l == "success" else "harm")
    elif c == "success":
        assert got == ("rescue" if l == "success" else "missed")
    elif c == "failure":
        assert got == ("beyond" if l == "success" else "lost")
    else:
        assert got == ("open_ok" if l == "success" else "open_fail")
    assert classify(b, l, c, outside=True) == "outside"


def _row(run, ctrl, ok, iae=None, outside=None):
    r = {"run": run, "controller": ctrl, "status": "ok" if ok is not None else "diverged",
         "success": bool(ok)}
    if iae is not None:
        r["integral_abs_error.y"] = iae
    if outside:
        r["assumptions.failed"] = outside
    return r


def test_payoff_counts_on_stubbed_outcomes():
    """Six samples: the baseline keeps 0-2, fails 3-5; the clairvoyant recovers 3, 4; the
    law loses sample 2 (harm 1/3), rescues 3 of {3, 4} (1/2), flies the unrecoverable 5
    (beyond); a second law is outside its assumptions on 0 and 1 (counted apart)."""
    b = [True, True, True, False, False, False]
    c = [True, True, True, True, True, False]
    law = [True, True, False, True, False, True]
    rows = []
    for s in range(6):
        rows += [_row(s, "baseline", b[s], 1.0), _row(s, "clairvoyant", c[s], 2.0),
                 _row(s, "rd3", law[s], 3.0),
                 _row(s, "rd1", True, 1.0,
                      outside=f"relative degree 1: lag {s + 1} s" if s < 2 else None)]
    p = payoff(rows, ["baseline", "rd3", "rd1", "clairvoyant"])
    assert p["recoverable"] == {"baseline_failures": 3, "recoverable": 2, "unrecoverable": 1}
    d = p["laws"]["rd3"]
    assert (d["harm"]["k"], d["harm"]["n"]) == (1, 3)
    assert (d["rescue"]["k"], d["rescue"]["n"]) == (1, 2)
    assert d["classes"]["beyond"] == 1 and d["classes"]["missed"] == 1
    assert (d["success"]["k"], d["success"]["n"]) == (4, 6)
    cost = d["tracking_cost"]["y"]  # law 3.0 / clairvoyant 2.0 on samples 0, 1, 3
    assert cost["n"] == 3 and cost["ratio"]["p50"] == 1.5 and cost["within_target"] == 3
    r1 = p["laws"]["rd1"]
    assert r1["outside"]["n"] == 2 and r1["outside"]["reasons"] == {"relative degree 1": 2}
    assert r1["harm"]["n"] == 1 and r1["rescue"]["n"] == 2 and r1["rescue"]["k"] == 2
    assert r1["success"]["n"] == 4                       # the two outside never counted in
    assert "baseline" not in p["laws"] and "clairvoyant" not in p["laws"]
    # without a clairvoyant nothing is recoverable: rescue is not computed
    q = payoff([r for r in rows if r["controller"] != "clairvoyant"], ["baseline", "rd3"])
    assert q["laws"]["rd3"]["rescue"] is None and q["recoverable"] is None
    assert q["laws"]["rd3"]["classes"]["open_ok"] == 2


def test_scripted_campaign_writes_the_payoff(tmp_path):
    """Known outcomes through the campaign's own table, summary, Parquet and map
    (``synthetic.scripted``: success iff omega_n lies in the controller's interval)."""
    spec = parse_spec({
        "campaign": {"name": "actuators", "scenario": "none", "runs": len(OMEGAS), "seed": 3,
                     "backend": "python", "t_final": 100.0,
                     "controllers": ["baseline", "rd3", "rd2", "rd1", "clairvoyant"]},
        "parameters": {"actuator": {"omega_n": {"dist": "grid", "values": OMEGAS}}}})
    recs = [execute_job(Job(run=i, controller=c, params=spec.parameters_of(i),
                            scenario="none", backend="python", runner=SCRIPTED))
            for i in range(spec.runs) for c in spec.controllers]
    files = write_all(tmp_path, spec, recs, runner=SCRIPTED, write_plots=True)
    assert {"payoff.parquet", "payoff_map.png"} <= set(files)
    p = json.loads((tmp_path / "summary.json").read_text())["payoff"]
    # baseline succeeds at 1.0 only; the clairvoyant at 0.7, 1.0, 1.5, 2.0
    assert p["recoverable"] == {"baseline_failures": 4, "recoverable": 3, "unrecoverable": 1}
    rd3, rd2 = p["laws"]["rd3"], p["laws"]["rd2"]                 # rd3: >= 0.9; rd2: <= 0.8
    assert (rd3["harm"]["k"], rd3["harm"]["n"], rd3["rescue"]["k"], rd3["rescue"]["n"]) == \
        (0, 1, 2, 3)
    assert (rd2["harm"]["k"], rd2["rescue"]["k"], rd2["classes"]["beyond"]) == (1, 1, 1)
    assert rd3["tracking_cost"]["y"]["ratio"]["p50"] == pytest.approx(1.2)
    assert p["laws"]["rd1"]["outside"]["n"] == len(OMEGAS)
    table = pq.read_table(tmp_path / "payoff.parquet").to_pylist()
    got = {(r["law"], r["actuator.omega_n"]): r["class"] for r in table}
    assert got[("rd3", 1.5)] == "rescue" and got[("rd3", 0.7)] == "missed"
    assert got[("rd2", 1.0)] == "harm" and got[("rd2", 0.5)] == "beyond"
    assert got[("rd3", 0.5)] == "lost" and got[("rd1", 1.0)] == "outside"
    md = (tmp_path / "report.md").read_text()
    assert "## Does adaptation pay?" in md and "| rd3 | 5 | 3/5 (60.0%) | 0/1 (0.0%) | 2/3" in md
    # the RESULTS.md section: named after the shipped spec, so marked reduced (5 of 1000)
    res = tmp_path / "RESULTS.md"
    res.write_text("# results\n")
    write_section(res, payoff_section([tmp_path]))
    write_section(res, payoff_section([tmp_path]))                   # replaced, not appended
    text = res.read_text()
    assert text.count(BEGIN) == 1 and text.startswith("# results")
    row = next(line for line in text.splitlines() if "| rd3 |" in line)
    assert "**reduced**: 5 samples of 1000, t_final 100 s (spec 2990 s)" in row
    # gamma "-": the scripted runner records no rules
    assert ("| 4 (3) | rd3 | - | 3/5 (60.0%) | 0/1 (0.0%) | 2/3 (66.7%) | y 1.2/1.2 (3/3) | 0 |"
            in row)


def test_law_assumptions_relative_degree():
    fo = load_scenario("fig5-1a")                       # first-order actuators, tau = 1 s
    assert failed_assumption(fo, "rd2") is None
    assert failed_assumption(fo, "baseline") is None and failed_assumption(fo, "clairvoyant") \
        is None
    assert "unmodelled lag 1 s > 0.2 s" in failed_assumption(fo, "rd1")
    assert failed_assumption(load_scenario("fig4-5b"), "rd1") is None   # tau = 0.1 s
    assert failed_assumption(load_scenario("fig6-1a"), "rd2") == \
        "relative degree 2 != true relative degree 3"


def test_real_campaign_recoverable_and_equal_references(tmp_path):
    """fig4-5b through the vfa simulator on the 2 x 2 grid (Lambda* = 1 or 0.1) x (Theta* = 0
    or the thesis'): on the design plant (1, 0) the clairvoyant flies exactly the baseline;
    in the thesis' case (0.1, Theta*) the baseline fails (Fig. 4-5b); the counts of the
    payoff are those of the per-run outcomes."""
    spec = parse_spec({
        "campaign": {"scenario": "fig4-5b", "controllers": ["baseline", "rd1", "clairvoyant"],
                     "runs": 4, "seed": 1, "backend": "python", "timeout": 240.0,
                     "t_final": 60.0},
        "parameters": {"lambda_scale": {"dist": "grid", "values": [10.0, 1.0]},
                       "theta_scale": {"dist": "grid", "values": [0.0, 1.0]},
                       "commands": {"Az": {"steps": [[5.0, 1.0]]}}}})  # one 55 s segment
    out = run_campaign(spec, tmp_path, workers=2, progress=False, write_plots=False)
    assert "payoff.parquet" in out.files
    rows = pq.read_table(tmp_path / "runs.parquet").to_pylist()
    by = {(r["run"], r["controller"]): r for r in rows}
    design = next(i for i in range(4) if spec.parameters_of(i)["lambda_scale"] == 10.0
                  and spec.parameters_of(i)["theta_scale"] == 0.0)
    thesis = next(i for i in range(4) if spec.parameters_of(i)["lambda_scale"] == 1.0
                  and spec.parameters_of(i)["theta_scale"] == 1.0)
    b, c = by[(design, "baseline")], by[(design, "clairvoyant")]
    assert b["outcome"] == c["outcome"]
    assert c["integral_abs_error.Az"] == pytest.approx(b["integral_abs_error.Az"], rel=1e-9)
    assert by[(thesis, "baseline")]["outcome"] == "failure"
    p = json.loads((tmp_path / "summary.json").read_text())["payoff"]
    fails = [i for i in range(4) if by[(i, "baseline")]["outcome"] == "failure"]
    rec = [i for i in fails if by[(i, "clairvoyant")]["outcome"] == "success"]
    assert thesis in fails
    assert p["recoverable"]["baseline_failures"] == len(fails)
    assert p["recoverable"]["recoverable"] == len(rec)
    d = p["laws"]["rd1"]
    assert d["rescue"]["n"] == len(rec)
    assert d["rescue"]["k"] == sum(by[(i, "rd1")]["outcome"] == "success" for i in rec)
    assert d["outside"]["n"] == 0                       # tau = 0.1 s: rd1's assumption holds


def test_design_refusal_is_final_not_retried():
    """A design refused by its rules (the clairvoyant's on a true plant the rules cannot
    certify) is an error row marked not retryable: a rerun gives the same refusal."""
    rec = execute_job(Job(run=0, controller="clairvoyant", scenario="none", backend="python",
                          params={"actuator.omega_n": 1.0, "script.design_error": True},
                          runner=SCRIPTED))
    assert rec["status"] == "error" and rec["retryable"] is False
    assert rec["message"].startswith("DesignError: scripted: no certified design")
