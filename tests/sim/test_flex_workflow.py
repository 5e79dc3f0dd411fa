"""The flex workflow end to end at small N (CI): `vfa flex build`, `vfa flex workflow`, the
files they write, the design and its certificate, the full-order analysis, the
bank-to-turn runs on both backends and the Lambda* campaign on Dask."""

import json
import subprocess
import sys

import numpy as np
import pytest
from vfa.controller.design.spr import design_spr
from vfa.model.flex import (
    build_flex_model,
    linearize_flex,
    standard_groups,
    trim_flex,
    vulture_parameters,
)
from vfa.model.flex.io import load_model_json
from vfa.model.provenance import ProvenanceError
from vfa.sim.flex.analysis import full_order_loop
from vfa.sim.flex.campaign import lambda_campaign
from vfa.sim.flex.closed_loop import run_case, tracking_metrics
from vfa.sim.flex.workflow import WorkflowConfig, run_workflow

VFA = [sys.executable, "-m", "vfa.sim.cli"]


def _run(*args, cwd=None):
    return subprocess.run([*VFA, *args], capture_output=True, text=True, cwd=cwd, timeout=600)


def test_build_writes_a_verified_model_json(tmp_path):
    out = _run("flex", "build", "--panels", "7", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    doc = load_model_json(tmp_path / "model.json")
    body = doc["model"]
    m = build_flex_model(vulture_parameters(7))
    tp = trim_flex(m, 34.6, 66000.0, groups=standard_groups(m.layout))
    lin = linearize_flex(m, tp)
    assert body["state_names"] == list(m.state_names) and len(body["output_names"]) == 42
    assert np.array_equal(body["A"], lin.A) and np.array_equal(body["B2"], lin.B2)
    assert body["trim"]["residual"] <= 1e-9
    text = (tmp_path / "model.json").read_text().replace('"V0": 34.6', '"V0": 34.7')
    (tmp_path / "model.json").write_text(text)
    with pytest.raises(ProvenanceError, match="content hash mismatch"):
        load_model_json(tmp_path / "model.json")


def test_build_refuses_an_even_panel_count(tmp_path):
    out = _run("flex", "build", "--panels", "8", "--out", str(tmp_path))
    assert out.returncode == 2 and "odd number" in out.stderr
    assert not (tmp_path / "model.json").exists()


def test_workflow_command_writes_timing_summary_design_and_figures(tmp_path):
    out = _run("flex", "workflow", "--panels", "11", "--t-final", "40", "--backend", "python",
               "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    timing = json.loads((tmp_path / "timing.json").read_text())["timing"]
    for stage in ("model_build", "model_trim", "model_linearize", "reduction", "selection",
                  "design", "certificate", "analysis", "closed_loop"):
        assert timing[stage] >= 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["sizes"]["full_order"] == 32 and s["design"]["certified"] is True
    assert s["full_order_loop"]["stable"] is True
    assert s["selection"]["checks"][0].startswith("rank(CpBp) = 2")
    assert s["meta"]["content_hash"].startswith("sha256:")
    runs = s["closed_loop"]["runs"]
    assert not runs["nominal/baseline"]["diverged"] and not runs["nominal/rd1"]["diverged"]
    for f in ("design_rd1.json", "plant_reduced.json", "fig4_7_sigma.png",
              "fig4_9_gang_of_six.png", "btt_responses.png"):
        assert (tmp_path / f).stat().st_size > 0


@pytest.fixture(scope="module")
def small_workflow():
    return run_workflow(WorkflowConfig(n_panels=9, closed_loop=False))


def test_baseline_on_the_full_order_plant_approaches_the_lqr_as_eps_grows(small_workflow):
    """LTR (Lemma 4.6): the input-loop margins of the reduced-model baseline, closed around
    the full-order plant, approach the LQR's as eps grows (measured at N = 9: lower GM
    -5.8 dB at the smallest certifiable eps against the LQR's -8.8 dB)."""
    res = small_workflow
    assert res.design.spr.certified and res.loop.stable
    gaps = []
    for factor in (1.0, 30.0):
        d = design_spr(res.selection.plant, Q=res.design.lqr.Q, R=1.0, mu=0.01, rho=10.0,
                       squaring_lqr=True, eps=factor * res.design.params["eps"])
        loop = full_order_loop(d, res.models, res.selection.names)
        assert loop.stable
        gaps.append(abs(loop.margins.gm_db[0] - loop.lqr_margins.gm_db[0]))
    assert gaps[1] < 0.5 * gaps[0]
    assert res.sigma["max_err_db_max"] < 1e-3          # the reduction is exact at this size


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("flex-build")


def test_compiled_and_python_backends_agree_on_the_full_order_loop(small_workflow, build_dir):
    runs = [run_case(small_workflow, "baseline", "uncertain", 5.0, 0.01, backend,
                     build_dir=build_dir) for backend in ("python", "compiled")]
    a, b = runs
    assert not a.diverged and a.x.shape == b.x.shape
    assert np.abs(a.x - b.x).max() <= 1e-9 * max(1.0, np.abs(a.x).max())
    assert tracking_metrics(b)["backend"] == "compiled"


def test_lambda_campaign_on_dask_equals_the_direct_runs(small_workflow, build_dir):
    """The workers run the parent's library with each run's Lambda* as a parameter: every
    record equals the direct run of that Lambda*, and Lambda* changes the runs."""
    lams = (1.0, 2.0)
    camp = lambda_campaign(small_workflow, lams, kinds=("baseline",), t_final=5.0, dt=0.01,
                           workers=1, build_dir=build_dir)
    assert [(r["kind"], r["lambda_star"]) for r in camp["runs"]] == [("baseline", v)
                                                                     for v in lams]
    direct = tracking_metrics(run_case(small_workflow, "baseline", "uncertain", 5.0, 0.01,
                                       "compiled", lam_star=lams[1], build_dir=build_dir))
    a, b = camp["runs"]
    for key in ("rms_roll_error_deg", "max_abs_T_diff_lbf", "max_abs_de_diff_deg"):
        assert b[key] == pytest.approx(direct[key], rel=1e-12, abs=1e-15), key
    assert abs(a["max_abs_T_diff_lbf"] - b["max_abs_T_diff_lbf"]) > 1e-6
