"""Output selection (Assumptions 4.1-4.4): the augmented design plant of a selection, the
greedy sensitivity search, and the refusals that name the violated assumption."""

import numpy as np
import pytest
from vfa.controller.errors import AssumptionError
from vfa.controller.reduction.output_selection import SensorModel, design_plant, select_outputs

A = np.array([[-1.0, 0.5, 0.0], [0.0, -2.0, 1.0], [0.0, 0.0, -3.0]])
B = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
C = np.array([[1.0, 0.0, 0.0],      # y0: sees input 1 only through the state
              [0.0, 1.0, 0.0],      # y1
              [1.0, 0.0, 0.0],      # y2 = y0 (a duplicate sensor)
              [0.0, 0.0, 0.0],      # y3: an accelerometer (direct term only)
              [0.0, 0.0, 0.0]])     # y4: a dead sensor
D = np.zeros((5, 2))
D[3] = [0.3, 0.7]
NAMES = ("y0", "y1", "y2", "acc", "dead")
SM = SensorModel(A, B, C, D, NAMES, Cz=np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
                 Dz=np.zeros((2, 2)), z_names=("z0", "z1"), input_names=("u0", "u1"))


def test_design_plant_integrates_only_outputs_with_a_direct_term():
    P = design_plant(SM, ["y0", "acc"])
    assert P.state_names[-3:] == ("w_acc", "w_z0", "w_z1")
    assert P.output_names == ("y0", "w_acc", "w_z0", "w_z1")
    # w_acc' = C_acc x + D_acc u: its Markov parameter is D_acc
    assert np.allclose((P.C @ P.B)[1], D[3])
    assert np.allclose((P.C @ P.B)[0], C[0] @ B)


def test_greedy_selection_skips_duplicates_dead_sensors_and_uncontrollable_integrators():
    sel = select_outputs(SM, candidates=("y0", "y2", "dead", "acc", "y1"), min_outputs=3)
    assert set(sel.names) == {"y0", "y1"}            # y2 repeats y0, dead is 0, acc: see below
    assert "rank(CpBp) = 2 = m" in sel.checks
    assert sel.cb_singular_values.min() > 0


def test_more_integrators_than_inputs_violate_assumption_4_1():
    """With m = 2 inputs and d = 2 integral errors, one integrated measurement more makes an
    integrator uncontrollable at s = 0 (the thesis' 12 integrated outputs with m = d = 2)."""
    with pytest.raises(AssumptionError, match=r"Assumption 4\.1 violated: 3 integrators"):
        select_outputs(SM, required=("y0", "y1", "acc"))


def test_rank_deficient_selection_violates_assumption_4_4():
    with pytest.raises(AssumptionError,
                       match=r"Assumption 4\.4 violated: rank\(CpBp\) = 1 < m = 2"):
        select_outputs(SM, candidates=("y0", "y2"), required=("y0",))
    with pytest.raises(ValueError, match="unknown candidate output 'q'"):
        select_outputs(SM, required=("q",))
