"""The adaptation study on the N-panel aircraft (``vfa.sim.flex.adaptation``), reduced: a
small N, short runs, two cases."""

from __future__ import annotations

import numpy as np
import pytest
from vfa.sim.flex.adaptation import CASES, Case, adaptation_study, study_table, true_design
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


def test_reduced_study_parameters_move_with_the_gamma_rule(small_workflow):
    """Lambda* = 0.3 with drift, 6 s: the adaptive parameters move, and by orders of
    magnitude more at the rule's Gamma = 10 I than at the thesis' 0.01 I (the thesis value
    leaves them practically frozen over a run)."""
    st = adaptation_study(small_workflow, cases=(Case(0.3, True),),
                          laws=("rd1", "rd1-thesis"), t_final=6.0)
    runs = {r["law"]: r for r in st["runs"]}
    fast, slow = runs["rd1"]["parameter_movement"], runs["rd1-thesis"]["parameter_movement"]
    assert slow > 0 and fast > 100 * slow
    assert "| 0.3+drift | rd1-thesis |" in study_table(st)
    with pytest.raises(ValueError, match="unknown law"):
        adaptation_study(small_workflow, laws=("lqr",))
