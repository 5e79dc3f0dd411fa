"""Margins at the plant input of the chapter-4 design vs python-control, and the exports.

python-control computes, for a SISO loop ``L``: the stability margin
``sm = min_w |1 + L(jw)|`` and the classical margins (``stability_margins``), and the
disk margins ``disk_margins(L, w, skew)``: ``skew = 1`` gives ``1 / |S| = |1 + L|`` and its
phase margin ``2 asin(alpha / 2)``, ``skew = -1`` gives ``1 / |T| = |1 + L^-1|``. These are the
thesis' return-difference quantities ``r_S``, ``r_T`` (Lavretsky-Wise), so the hand-written
MIMO computation of :mod:`vfa.controller.analysis.margins` must agree with them to 1e-8 on this
single-input loop.
"""

import control as ct
import numpy as np
import pytest
from vfa.controller.analysis.closed_loop import ControllerSS, observer_controller
from vfa.controller.analysis.design_analysis import analyze_design
from vfa.controller.analysis.loop_gain import default_omega, lqr_loop, observer_loop
from vfa.controller.design.designs import design_rd1
from vfa.controller.plants.statespace import (
    controller_statespace,
    loop_statespace,
    plant_statespace,
)
from vfa.controller.plants.thesis_plants import thesis_plant_4_43, thesis_plant_4_44

TOL = 1e-8
CH4 = dict(Q=[1, 1, 0.01, 0.01, 0.01], R=10, eps=10, shift=0.2, pshift=0.0, QI=80, rho=5)


@pytest.fixture(scope="module")
def ch4():
    d = design_rd1(thesis_plant_4_44(), **CH4)
    return d, analyze_design(d)


def _rel(a, b):
    return abs(a - b) / abs(b)


@pytest.mark.parametrize("which", ["baseline", "lqr"])
def test_return_difference_margins_agree_with_python_control(ch4, which):
    d, a = ch4
    P = thesis_plant_4_43()
    loop = observer_loop(P.A, P.B, P.C, d.K, d.L_rho) if which == "baseline" \
        else lqr_loop(P.A, P.B, d.K)
    mg = a.margins if which == "baseline" else a.lqr_margins
    L = loop_statespace(loop)
    _, pm, sm, _, _, _ = ct.stability_margins(L)
    if which == "baseline":
        assert _rel(mg.r_S, sm) < TOL
    else:  # Kalman's inequality |1 + L*(jw)| >= 1 (C.47): the infimum 1 is reached at w -> inf
        assert mg.r_S >= 1 - TOL and mg.gm_db[1] == np.inf
    dm, _, dpm = ct.disk_margins(L, np.array([mg.w_S]), skew=1.0, returnall=True)
    assert _rel(mg.r_S, dm[0]) < TOL and _rel(mg.pm_S_deg, dpm[0]) < TOL
    dense = np.concatenate([default_omega(loop), np.logspace(-4, 4, 4001)])
    assert ct.disk_margins(L, dense, skew=1.0)[0] >= mg.r_S * (1 - TOL)  # a global minimum
    if np.isfinite(mg.r_T) and mg.r_T < 1:
        dmT, _, dpmT = ct.disk_margins(L, np.array([mg.w_T]), skew=-1.0, returnall=True)
        assert _rel(mg.r_T, dmT[0]) < TOL and _rel(mg.pm_T_deg, dpmT[0]) < TOL
        assert ct.disk_margins(L, dense, skew=-1.0)[0] >= mg.r_T * (1 - TOL)
        r_T = dmT[0]
    else:
        r_T = np.inf
    # the Lavretsky-Wise gain margins from python-control's r_S, r_T
    lo = 20 * np.log10(1 - r_T) if r_T < 1 else -np.inf
    assert mg.gm_db[0] == lo or _rel(mg.gm_db[0], lo) < TOL
    if which == "baseline":
        assert _rel(mg.gm_db[1], -20 * np.log10(1 - sm)) < TOL
    assert _rel(mg.classical.pm_deg, pm) < TOL


def test_chapter4_numbers_are_the_reproduced_ones(ch4):
    """Section 4.3.1: [-44, 42] dB, +-59 deg (ours -44.7, 42.2, 59.5; README)."""
    _, a = ch4
    assert [round(v, 1) for v in a.margins.gm_db] == [-44.7, 42.2]
    assert round(a.margins.pm_deg, 1) == 59.5


def test_exports_are_named_and_equal_the_matrices(ch4):
    d, _ = ch4
    P = thesis_plant_4_44()
    plant = plant_statespace(P)
    assert plant.state_labels == list(P.state_names)
    assert (plant.input_labels, plant.output_labels) == (["delta_e"], ["q", "w_Az"])
    np.testing.assert_allclose(np.sort_complex(plant_statespace(P, uncertain=True).poles()),
                               np.sort_complex(np.linalg.eigvals(P.uncertain_A())), atol=1e-9)
    ctrl = observer_controller(P.A, P.B, P.C, d.K, d.L_rho)
    K = controller_statespace(ctrl, P.output_names, P.input_names)
    assert (K.input_labels, K.output_labels) == (["q", "w_Az"], ["delta_e"])
    w = 0.7
    direct = ctrl.C @ np.linalg.solve(1j * w * np.eye(5) - ctrl.A, ctrl.B) + ctrl.D
    np.testing.assert_allclose(K(1j * w), direct, rtol=1e-12)
    loop = observer_loop(P.A, P.B, P.C, d.K, d.L_rho)
    np.testing.assert_allclose(loop_statespace(loop, ["delta_e"])(1j * w),
                               loop.freqresp(np.array([w]))[0], rtol=1e-12)


def test_names_must_match_the_dimensions():
    ctrl = ControllerSS(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="1 y names"):
        controller_statespace(ctrl, ["q"], ["u"])
