"""The symbolic (CasADi) controllers and plant agree with the NumPy references of
``vfa.controller.runtime`` and ``vfa.sim.plant`` at random points."""

from __future__ import annotations

import dataclasses
import warnings

import casadi as ca
import numpy as np
import pytest
from vfa.codegen.interp import hat_weights, interpolate_table
from vfa.codegen.symbolic_controllers import from_runtime
from vfa.codegen.symbolic_plant import plant_model, plant_parameters

OPTIONS = {
    "baseline": {},
    "rd1": {"sigma": 0.01, "projection": {"Theta": 0.5, "Lambda": 2.0}, "gamma_theta": 0.3},
    "rd2": {"sigma": 0.02, "projection": {"Omega": 1.5}, "gamma_psi": 0.2},
    "rd3": {"sigma": 0.001, "mu_xi": 0.1, "mu_nu": 0.2, "projection": {"Phi": 2.0}},
    # the opt-in remedies of the rd3 instability (runtime choices 9, 10)
    "rd3+fixes": {"mu_xi": 0.1, "known_wz_zero": True, "ey0_leak": 0.1},
}


def _schedules(sc, kind):
    from vfa.controller.runtime.gains import ScheduledMatrices, law_matrices_from_record
    from vfa.sim.controllers import build_design

    M = law_matrices_from_record(build_design(sc, kind))
    M2 = dataclasses.replace(M, K=1.1 * M.K, L=0.9 * M.L, A=1.01 * M.A)
    return {"fixed": M,
            "scheduled": ScheduledMatrices((np.radians(9.5), np.radians(10.5)), (M, M2))}


def _rel(a, b) -> float:
    a, b = np.array(a, dtype=float).ravel(), np.array(b, dtype=float).ravel()
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


@pytest.mark.parametrize("case", list(OPTIONS))
@pytest.mark.parametrize("gains", ["fixed", "scheduled"])
def test_cg_controller_rhs_matches_reference(fig6, case, gains):
    from vfa.controller.runtime import make_controller

    sc, _ = fig6
    kind = case.split("+")[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrl = make_controller(kind, _schedules(sc, kind)[gains], **OPTIONS[case])
    sym = from_runtime(ctrl)
    assert sym.n_xc == ctrl.n_xc
    assert np.array_equal(sym.xc0, ctrl.initial_state())
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(25):
        # large excursions so that projection and clamping of the schedule are active too
        xc = ctrl.initial_state() + 0.3 * rng.standard_normal(ctrl.n_xc)
        y = 0.05 * rng.standard_normal(len(ctrl.y_names))
        z = 0.05 * rng.standard_normal(len(ctrl.z_names))
        s = np.radians(10.0 + 1.0 * rng.standard_normal())
        u_ref, xd_ref = ctrl.evaluate(0.0, xc, y, z, s)
        xd, u = (np.array(v, dtype=float).ravel() for v in sym.rhs(xc, y, z, s))
        worst = max(worst, _rel(xd_ref, xd), _rel(u_ref, u))
    assert worst < 1e-12, f"{kind}/{gains}: symbolic vs NumPy relative error {worst:.3g}"


def test_cg_interpolation_matches_schedule():
    """Hat-function interpolation equals clamped linear interpolation (np.interp)."""
    grid = np.radians([10.0, 10.5, 11.0, 12.0])
    vals = np.array([1.0, -2.0, 5.0, 0.5])
    e = ca.SX.sym("e")
    f = ca.Function("f", [e], [interpolate_table(hat_weights(e, grid), vals[:, None])])
    for s in np.radians([8.0, 10.0, 10.2, 10.5, 10.99, 11.5, 12.0, 14.0]):
        assert float(f(s)) == pytest.approx(float(np.interp(s, grid, vals)), rel=1e-14,
                                            abs=1e-14)


def test_cg_plant_matches_simulator_plant(fig6):
    """Independent symbolic plant vs the simulator's plant functions f, g."""
    from vfa.codegen.run import envelope_values
    from vfa.model import build_model
    from vfa.sim.plant import reference_trim
    from vfa.sim.scenario import load_scenario

    for name in ("fig6-1b", "fig5-1b"):
        sc = load_scenario(name)
        if name == "fig6-1b":
            _, plant = fig6
        else:
            from vfa.sim.plant import build_plant

            plant = build_plant(sc)
        pm = plant_model(sc)
        tp, lin = reference_trim(build_model(sc.plant.variant), sc.plant.eta0_deg)
        p = plant_parameters(pm, sc, tp, lin, envelope_values())
        X = ca.SX.sym("X", pm.state_layout.size)
        r = ca.SX.sym("r", pm.exo_layout.size)
        n = ca.SX.sym("n", pm.noise_layout.size)
        u = ca.SX.sym("u", pm.m)
        P = ca.SX.sym("p", pm.param_layout.size)
        Xd, ex, nz, par = (L.split(v) for L, v in ((pm.state_layout, X), (pm.exo_layout, r),
                                                   (pm.noise_layout, n), (pm.param_layout, P)))
        sig = pm.measurements(Xd, ex, nz, par)
        f = ca.Function("f", [X, u, r, n, P], [pm.plant_rhs(Xd, u, ex, nz, par), sig["y"],
                                                sig["U"]])
        rng = np.random.default_rng(3)
        for _ in range(10):
            x = plant.x0 + np.concatenate([[0.5, 0.02, 3.0, 0.02, 0.05, 0.02, 0.03],
                                           0.02 * np.ones(plant.n_x - 7)]) \
                * rng.standard_normal(plant.n_x)
            uu = 0.02 * rng.standard_normal(pm.m)
            d = 0.3 * rng.standard_normal(plant.n_d)
            rr = np.zeros(pm.exo_layout.size)
            rr[pm.exo_layout.slice("gust")] = d
            xdot_ref, _ = plant.f(x, uu, d)
            y_ref, _, surf_ref = plant.g(x, d)
            xdot, y, U = f(x, uu, rr, np.zeros(pm.noise_layout.size), p)
            assert _rel(xdot_ref, xdot) < 1e-12
            assert _rel(y_ref, y) < 1e-12
            idx = [list(("T", "d_ac", "d_ao", "d_ec", "d_eo")).index(s) for s in pm.surfaces]
            assert _rel(surf_ref, np.array(U, dtype=float).ravel()[idx]) < 1e-14
