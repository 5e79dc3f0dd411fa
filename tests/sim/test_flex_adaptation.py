"""The adaptation study on the N-panel aircraft (``vfa.sim.flex.adaptation``), reduced: a
small N, short runs, two cases."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
from vfa.model.provenance import verify_content_hash
from vfa.sim.flex.adaptation import (
    CASES,
    Case,
    adaptation_study,
    main,
    saturated_fraction,
    study_table,
    true_design,
    write_study,
)
from vfa.sim.flex.workflow import WorkflowConfig, run_workflow


@pytest.fixture(scope="module")
def small_workflow():
    return run_workflow(WorkflowConfig(n_panels=9, closed_loop=False))


def test_cases_are_the_issue_s():
    labels = [c.label for c in CASES]
    assert labels == ["0.45", "0.45+drift", "0.4", "0.4+drift", "0.3", "0.3+drift", "5",
                      "5+drift", "8", "8+drift", "1.5+drift"]


def test_clairvoyant_design_is_the_rule_on_b_lambda(small_workflow):
    d = true_design(small_workflow, 0.4)
    P = small_workflow.selection.plant
    np.testing.assert_allclose(d.plant.B, 0.4 * P.B)
    np.testing.assert_array_equal(d.plant.A, P.A)
    assert d.spr.certified


def test_reduced_study_parameters_move_with_the_gamma_rule(small_workflow, tmp_path):
    """Lambda* = 0.3 with drift, 6 s: the adaptive parameters move, and by orders of
    magnitude more at the rule's Gamma = 10 I than at the thesis' 0.01 I (the thesis value
    leaves them practically frozen over a run); the written study file carries its config,
    code version and a content hash that verifies."""
    st = adaptation_study(small_workflow, cases=(Case(0.3, True),),
                          laws=("rd1", "rd1-thesis"), t_final=6.0, keep_results=True)
    runs = {r["law"]: r for r in st["runs"]}
    fast, slow = runs["rd1"]["parameter_movement"], runs["rd1-thesis"]["parameter_movement"]
    assert slow > 0 and fast > 100 * slow
    assert "| 0.3+drift | rd1-thesis |" in study_table(st)
    write_study(st, tmp_path)
    doc = json.loads((tmp_path / "adaptation.json").read_text())
    body = {k: v for k, v in doc.items() if k != "meta"}
    assert verify_content_hash(doc["meta"], body, "adaptation.json", "study")
    assert doc["meta"]["config"] == st["options"] and "git" in doc["meta"]["code_version"]
    with pytest.raises(ValueError, match="unknown law"):
        adaptation_study(small_workflow, laws=("lqr",))


def test_saturated_fraction_counts_samples_at_the_limit():
    r = SimpleNamespace(delta=np.array([[0.0, 10.0], [0.0, -9.995], [0.0, 5.0], [1.0, 0.0]]))
    assert saturated_fraction(r, 1, 10.0) == 0.5
    assert saturated_fraction(r, 0, 10.0) == 0.0


def test_loss_of_effectiveness_failure_is_the_actuator_limits(small_workflow):
    """N = 9, Lambda* = 0.4 (below the baseline's lower margin): with the thesis' actuator
    limits rd1 at the rule's Gamma leaves the envelope with the tail at its 10 deg limit for
    much of the run; with the same actuators without limits (the plant class (2.2), which
    has no saturation) rd1 stays in it and tracks better than the baseline (measured rms
    roll error 0.557 against 1.43 deg): the failure is saturation, not the adaptive law on
    its class (sim/flex/README.md)."""
    case = (Case(0.4, False),)
    lim = {r["law"]: r for r in adaptation_study(small_workflow, cases=case,
                                                  laws=("rd1",), t_final=80.0)["runs"]}
    free = {r["law"]: r for r in adaptation_study(small_workflow, cases=case,
                                                   laws=("baseline", "rd1"), t_final=80.0,
                                                   limited=False)["runs"]}
    assert not lim["rd1"]["kept"] and lim["rd1"]["tail_saturated_fraction"] > 0.1
    assert free["rd1"]["kept"] and free["rd1"]["tail_saturated_fraction"] is None
    assert free["rd1"]["rms_roll_error_deg"] < 0.6 * free["baseline"]["rms_roll_error_deg"]
    assert 0.1 < free["rd1"]["parameter_movement"] < 10.0


@pytest.mark.parametrize("opt, msg", [(["--laws", "lqr"], "unknown law"),
                                      (["--cases", "0.5"], "unknown case")])
def test_module_cli_refuses_unknown_laws_and_cases(tmp_path, capsys, opt, msg):
    out = tmp_path / "out"
    assert main(["--panels", "9", "--out", str(out), *opt]) == 2
    assert msg in capsys.readouterr().err and not out.exists()
