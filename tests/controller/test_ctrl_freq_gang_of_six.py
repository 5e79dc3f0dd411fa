"""Gang of six (Fig. 4-9) against an independent python-control computation.

The reference closes the loops with python-control's own ``feedback`` / series operators
on named systems and takes numpy SVDs of ``control.frequency_response``; ours assembles the
maps per frequency (:func:`gang_of_six_matrices`) or realizes them in state space
(:func:`gang_of_six_systems`). Singular values are compared relative to the largest one at
each frequency (a singular value is perturbed by at most the matrix error, ``|d sigma_i| <=
||dM||_2``, so this is the meaningful scale, also for rank-deficient maps such as ``T_o`` of
a single-input loop whose ``sigma_min`` is 0).
"""

import control as ct
import numpy as np
import pytest
from vfa.controller.analysis.closed_loop import (
    ControllerSS,
    observer_controller,
    state_feedback_controller,
)
from vfa.controller.analysis.gang_of_six import (
    GANG,
    gang_of_six_matrices,
    gang_of_six_response,
    gang_of_six_systems,
    sigma_response,
)
from vfa.controller.design.designs import design_rd1
from vfa.controller.plants.thesis_plants import thesis_plant_4_43, thesis_plant_4_44

TOL = 1e-8
CH4 = dict(Q=[1, 1, 0.01, 0.01, 0.01], R=10, eps=10, shift=0.2, pshift=0.0, QI=80, rho=5)
OMEGA = np.logspace(-4, 4, 401)


@pytest.fixture(scope="module")
def ch4():
    d = design_rd1(thesis_plant_4_44(), **CH4)
    P = thesis_plant_4_43()
    return P, d, observer_controller(P.A, P.B, P.C, d.K, d.L_rho)


def _identity(k):
    return ct.ss([], [], [], np.eye(k))


def reference_gang(Ap, Bp, Cp, ctrl):
    """The seven maps with python-control's interconnection operators."""
    P = ct.ss(Ap, Bp, Cp, np.zeros((Cp.shape[0], Bp.shape[1])))
    Kc = -ct.ss(ctrl.A, ctrl.B, ctrl.C, ctrl.D) if ctrl.A.size else ct.ss([], [], [], -ctrl.D)
    p, m = Cp.shape[0], Bp.shape[1]
    return {"Lu": Kc * P, "So": ct.feedback(_identity(p), P * Kc),
            "To": ct.feedback(P * Kc, _identity(p)), "CSo": ct.feedback(Kc, P),
            "PSi": ct.feedback(P, Kc), "Si": ct.feedback(_identity(m), Kc * P),
            "Ti": ct.feedback(Kc * P, _identity(m))}


def reference_sigma(sys, omega):
    F = np.moveaxis(np.asarray(ct.frequency_response(sys, omega, squeeze=False).frdata), -1, 0)
    return np.linalg.svd(F, compute_uv=False)


def worst(ours, ref):
    return float(np.max(np.abs(ours - ref) / ref[:, :1]))


def test_chapter4_baseline_gang_agrees_with_python_control(ch4):
    P, _, ctrl = ch4
    ours = gang_of_six_response(P.A, P.B, P.C, ctrl, OMEGA)
    for name, sys in reference_gang(P.A, P.B, P.C, ctrl).items():
        err = worst(ours[name].sigma, reference_sigma(sys, OMEGA))
        assert err < TOL, f"{name}: relative singular-value error {err:.2e}"


def test_chapter4_lqr_gang_agrees_with_python_control(ch4):
    P, d, _ = ch4
    sf = state_feedback_controller(d.K)
    ours = gang_of_six_response(P.A, P.B, np.eye(P.n), sf, OMEGA, blocks={"So_int": [P.n - 1]})
    ref = reference_gang(P.A, P.B, np.eye(P.n), sf)
    for name, sys in ref.items():
        assert worst(ours[name].sigma, reference_sigma(sys, OMEGA)) < TOL, name
    # the integral-loop block of S_o: the w_Az -> w_Az entry of python-control's S_o
    So = reference_sigma(ref["So"][P.n - 1, P.n - 1], OMEGA)
    assert worst(ours["So_int"].sigma, So) < TOL


def test_state_space_realizations_agree_and_are_named(ch4):
    P, _, ctrl = ch4
    systems = gang_of_six_systems(P.A, P.B, P.C, ctrl, P.output_names, P.input_names)
    ours = gang_of_six_response(P.A, P.B, P.C, ctrl, OMEGA)
    for name in GANG:
        assert worst(sigma_response(systems[name], OMEGA).sigma, ours[name].sigma) < TOL, name
    assert systems["So"].input_labels == ["d_o[q]", "d_o[w_Az]"]
    assert systems["So"].output_labels == ["y[q]", "y[w_Az]"]
    assert systems["CSo"].output_labels == ["u[delta_e]"]
    assert systems["PSi"].input_labels == ["d_i[delta_e]"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_mimo_loop_with_feedthrough_agrees(seed):
    """Non-square MIMO plant (m = 2, p = 3) and a dynamic controller with D != 0."""
    rng = np.random.default_rng(seed)
    n, m, p, nk = 6, 2, 3, 4
    Ap = rng.standard_normal((n, n)) - 3 * np.eye(n)
    Bp, Cp = rng.standard_normal((n, m)), rng.standard_normal((p, n))
    ctrl = ControllerSS(rng.standard_normal((nk, nk)) - 4 * np.eye(nk),
                        rng.standard_normal((nk, p)), rng.standard_normal((m, nk)),
                        0.3 * rng.standard_normal((m, p)))
    w = np.logspace(-3, 3, 121)
    ours = gang_of_six_response(Ap, Bp, Cp, ctrl, w)
    for name, sys in reference_gang(Ap, Bp, Cp, ctrl).items():
        assert worst(ours[name].sigma, reference_sigma(sys, w)) < TOL, name
        assert ours[name].shape == (sys.noutputs, sys.ninputs)


def test_matrices_satisfy_the_sensitivity_identities(ch4):
    """S_o + T_o = I and S_i + T_i = I at every frequency, to the accuracy of a backward
    stable solve (100 eps cond(I + L))."""
    P, _, ctrl = ch4
    g = gang_of_six_matrices(P.A, P.B, P.C, ctrl, OMEGA)
    Lo = g["To"] @ np.linalg.inv(g["So"])  # P K_c
    for S, T, L in ((g["So"], g["To"], Lo), (g["Si"], g["Ti"], g["Lu"])):
        k = S.shape[1]
        err = np.linalg.norm(S + T - np.eye(k), ord=2, axis=(1, 2))
        bound = 100 * np.finfo(float).eps * np.linalg.cond(np.eye(k) + L)
        assert np.all(err <= bound), float(np.max(err / bound))


def test_wrong_controller_shape_is_refused(ch4):
    P, d, _ = ch4
    with pytest.raises(ValueError, match="does not fit a plant with m = 1 inputs, p = 2"):
        gang_of_six_response(P.A, P.B, P.C, state_feedback_controller(d.K), OMEGA)
