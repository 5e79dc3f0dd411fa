"""The adaptive-stiffness instrument (``vfa.sim.analysis.adaptive_stiffness``) behind the Gamma row
of sim/README.md "Rules for the adaptive laws' parameters"."""

from __future__ import annotations

import numpy as np
from vfa.sim.analysis.adaptive_stiffness import (
    GAMMA_LADDER,
    PROBE_POINTS,
    jacobians,
    ladder_pick,
    stiffness_gamma,
)
from vfa.sim.loop.controllers import build_controller, build_design
from vfa.sim.scenarios.scenario import load_scenario


def _maker(sc, kind):
    d = build_design(sc, kind)
    return lambda g: build_controller(sc, kind, design=d, gamma=g)


def test_jacobian_is_linear_in_gamma_for_rd1():
    """rd1's parameter rates are gamma x (regressor x error): J(5) = J(1) + 4 (J(2) - J(1))
    at every probe state, and the adaptation does enter the Jacobian (J(2) != J(1))."""
    sc = load_scenario("fig4-5a").replace(t_final=60.0)
    js, t_end = jacobians(sc, _maker(sc, "rd1"), (1.0, 2.0, 5.0))
    assert len(js) == PROBE_POINTS and t_end == 60.0
    moved = 0.0
    for j in js:
        np.testing.assert_allclose(j[5.0], j[1.0] + 4.0 * (j[2.0] - j[1.0]), rtol=1e-9,
                                   atol=1e-9 * max(1.0, np.abs(j[5.0]).max()))
        moved = max(moved, float(np.abs(j[2.0] - j[1.0]).max()))
    assert moved > 0.0


def test_stiffness_report_and_pick():
    sc = load_scenario("fig4-5a").replace(t_final=60.0)
    g = stiffness_gamma(sc, _maker(sc, "rd1"))
    assert g["bound_1_s"] == 0.5 * 2.785 / sc.dt
    s = list(g["stiffness_1_s"].values())
    assert g["gamma"] == ladder_pick(GAMMA_LADDER, s, g["bound_1_s"])
    assert ladder_pick([1.0, 10.0], [900.0, 1000.0], 10.0) == 1.0   # none within: the smallest
