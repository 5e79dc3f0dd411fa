"""The VFA design plants of (5.31) / (6.89), corrected as documented, vs the printed ones."""

import numpy as np
import pytest
from vfa.controller.design.pbh import uncontrollable_modes
from vfa.controller.design.system_invariants import input_relative_degree
from vfa.controller.plants.vfa_plant import (
    PRINTED_5_31_A,
    PRINTED_6_89_A,
    corrected_5_31,
    corrected_6_89,
    linear_az,
    plant_from_trim_point,
    thesis_2_12,
    vfa_design_plant,
)


def _idx(P, name):
    return P.state_names.index(name)


def test_corrected_5_31_differs_from_print_only_in_w_eta_row_and_rounding():
    P = corrected_5_31()
    printed = np.array(PRINTED_5_31_A, dtype=float)
    diff = np.abs(P.A - printed)
    w_eta, w_az = _idx(P, "w_eta"), _idx(P, "w_Az")
    # the w_eta row: printed integrates q, corrected integrates eta
    assert printed[w_eta, _idx(P, "q")] == 1.0 and P.A[w_eta, _idx(P, "q")] == 0.0
    assert P.A[w_eta, _idx(P, "eta")] == 1.0
    others = np.delete(diff, [w_eta], axis=0)
    # the A_z row is V0 * (2.12) entries: equal to the print up to its rounding (0.3 %)
    assert np.all(others[np.abs(np.delete(printed, [w_eta], axis=0)) > 0]
                  <= 3e-3 * np.abs(np.delete(printed, [w_eta], axis=0))[
                      np.abs(np.delete(printed, [w_eta], axis=0)) > 0] + 1e-12)
    assert np.allclose(P.A[w_az, _idx(P, "alpha")], -123.12)
    # Bz has a -I on both integral-error rows (the print has one row too few)
    assert P.Bz.shape == (10, 2)
    assert np.allclose(P.Bz[[w_eta, w_az]], -np.eye(2))


def test_printed_w_eta_row_makes_an_uncontrollable_mode_at_zero():
    P = corrected_5_31()
    A_printed = np.array(PRINTED_5_31_A, dtype=float)
    bad = uncontrollable_modes(A_printed, P.B)
    assert any(abs(z) < 1e-9 for z in bad)
    assert uncontrollable_modes(P.A, P.B) == []


def test_corrected_6_89_has_relative_degree_three_printed_has_two():
    P = corrected_6_89()
    assert input_relative_degree(P.A, P.B, P.C) == (3, 3)
    A_printed = np.array(PRINTED_6_89_A, dtype=float)
    assert input_relative_degree(A_printed, P.B, P.C) == (2, 2)
    # actuator rows: -omega_n^2 = -1, -2 zeta omega_n = -1.4 as printed
    i = _idx(P, "d_ao_dot")
    assert P.A[i, _idx(P, "d_ao")] == -1.0 and P.A[i, i] == pytest.approx(-1.4)
    # plant driven by the deflection, not its rate
    A6, B6 = thesis_2_12()
    assert np.allclose(P.A[:6, _idx(P, "d_ao")], B6[:, 0])
    assert np.allclose(P.A[:6, _idx(P, "d_ao_dot")], 0.0)


def test_first_order_actuator_and_uncertainty_path_structure():
    P = vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="first", tau=2.0)
    c = 0.5
    assert np.allclose(P.A[_idx(P, "d_ao"), _idx(P, "d_ao")], -c)
    assert np.allclose(P.B[_idx(P, "d_ao")], [c, 0.0])
    # (5.3)/Assumption 5.5 remark: B1 = A B2 / c + B2
    assert np.allclose(P.B1, P.A @ P.B / c + P.B)


def test_trim_point_plant_uses_surface_columns_and_az_row():
    A6, B6 = thesis_2_12()
    B5 = np.zeros((6, 5))
    B5[:, 2], B5[:, 3] = B6[:, 0], B6[:, 1]
    B5[:, 0] = 99.0  # thrust column must be ignored
    pt = {"A6": A6, "B6": B5, "x0": [30.0, 0, 0, 0, 0, 0, 0], "eta0_deg": 10.0,
          "etadot0_deg_s": 0.0}
    P = plant_from_trim_point(pt, "none")
    Q = vfa_design_plant(A6, B6, 30.0, "none")
    assert np.allclose(P.A, Q.A) and np.allclose(P.B, Q.B)
    cz, dz = linear_az(A6, B6, 30.0)
    assert np.allclose(P.Dz[1], dz[0]) and np.allclose(P.Cz[1, :6], cz[0])
