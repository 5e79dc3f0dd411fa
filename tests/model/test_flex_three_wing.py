"""The N = 3 panel model with symmetric motion is the 3-wing model (corrected), to 1e-9.

Measured (this test prints nothing; the numbers are in model/README.md): state derivatives
agree to ~6e-15, trims to ~5e-13 lbf / 4e-15 rad, the Jacobians A, B, Bd to ~4e-13
(entries up to 70).
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from vfa.model import build_model, linearize, trim
from vfa.model.flex import (
    build_flex_model,
    linearize_flex,
    three_wing_groups,
    three_wing_parameters,
    trim_flex,
)
from vfa.model.flex.three_wing import three_wing_maps

M3 = build_model("corrected")
MF = build_flex_model(three_wing_parameters())
E, G, GD = three_wing_maps(MF)
LATERAL = ("beta", "p", "r", "phi", "psi", "y_E")
HOLD = {"alpha": math.radians(8.4426), "d_ac": math.radians(16.923)}
TOL = 1e-9


def _flex_trim(eta0_deg: float, model=MF):
    return trim_flex(model, 30.0, 4e4, groups=three_wing_groups(model.layout),
                     free=("T", "d_ao", "d_ec", "d_eo"), hold=HOLD,
                     eta=[math.radians(eta0_deg)] * 2, shape="held")


def _symmetric_part(xd: np.ndarray) -> np.ndarray:
    """The 3-wing state derivative read from the flex one (hinges averaged)."""
    return np.linalg.pinv(E) @ xd


@given(dx=st.lists(st.floats(-1, 1), min_size=7, max_size=7),
       du=st.lists(st.floats(-1, 1), min_size=5, max_size=5),
       d=st.lists(st.floats(-2, 2), min_size=2, max_size=2))
def test_symmetric_state_derivative_is_the_three_wing_one(dx, du, d):
    tp = trim(M3, eta0=math.radians(10.0))
    x3 = np.ravel(tp.x0) + np.array(dx) * [3.0, 0.05, 300.0, 0.05, 0.2, 0.1, 0.2]
    u3 = np.ravel(tp.u0) + np.array(du) * [10.0, 0.05, 0.05, 0.05, 0.05]
    want = np.ravel(M3.f(x3, u3, d))
    xd = MF.xdot(E @ x3, G @ u3, d=GD @ np.array(d))
    assert np.abs(_symmetric_part(xd) - want).max() <= TOL * max(1.0, np.abs(want).max())
    lateral = [MF.index(n) for n in LATERAL]
    eta = [MF.index(n) for n in ("eta_L1", "eta_R1", "etadot_L1", "etadot_R1")]
    assert np.abs(xd[lateral]).max() <= TOL
    assert abs(xd[eta[0]] - xd[eta[1]]) <= TOL and abs(xd[eta[2]] - xd[eta[3]]) <= TOL


@pytest.mark.parametrize("eta0_deg", [4.0, 10.0, 14.0])
def test_trims_and_jacobians_equal_the_three_wing_model(eta0_deg):
    tp3 = trim(M3, eta0=math.radians(eta0_deg))
    lin3 = linearize(M3, tp3)
    tp = _flex_trim(eta0_deg)
    assert tp.residual <= TOL
    u3 = np.ravel(tp3.u0)
    mine = np.array([tp.values[k] for k in ("T", "d_ac", "d_ao", "d_ec", "d_eo")])
    assert np.abs(mine - u3).max() <= TOL * max(1.0, abs(u3[0]))
    assert np.allclose(tp.x0, E @ np.ravel(tp3.x0), rtol=0, atol=TOL)
    lin = linearize_flex(MF, tp)
    scale = np.abs(lin3.A).max()
    rows = [i for i, n in enumerate(MF.state_names) if n != "x_N"]
    assert np.abs((lin.A @ E - E @ lin3.A)[rows]).max() <= TOL * scale
    assert np.abs((lin.B0 @ G - E @ lin3.B)[rows]).max() <= TOL * scale
    assert np.abs((lin.Bd @ GD - E @ lin3.Bd)[rows]).max() <= TOL * scale
    xN = np.zeros(7)
    xN[0] = 1.0                      # x_N' = V cos(theta - alpha): dV only at gamma = 0
    assert np.abs((lin.A @ E)[MF.index("x_N")] - xN).max() <= TOL


def test_the_comparison_detects_a_different_model():
    """Rotating the wing pitching moment with the panel (physically right, not Gibson's
    form) is a different model: the same comparison fails by far more than 1e-9."""
    other = build_flex_model(dataclasses.replace(three_wing_parameters(),
                                                 wing_moment_axis="panel"))
    tp3 = trim(M3, eta0=math.radians(10.0))
    d_trim = abs(_flex_trim(10.0, other).values["d_eo"] - float(np.ravel(tp3.u0)[4]))
    assert d_trim > 1e-4
