"""The default dt is inside the RK4 stability region of the chapter-4 and rd2 closed loops
(the claim of sim/README.md), and `auto_dt` stays inside the limit."""

from __future__ import annotations

import pytest
from vfa.sim.controllers import build_controller
from vfa.sim.scenario import DEFAULT_DT, load_scenario
from vfa.sim.stepsize import auto_dt, closed_loop_step_limit


@pytest.mark.parametrize(("name", "kind"), [("fig4-5b", "rd1"), ("fig5-1b", "rd2")])
def test_default_dt_is_stable(name, kind):
    sc = load_scenario(name)
    assert sc.dt == DEFAULT_DT
    lim = closed_loop_step_limit(sc, build_controller(sc, kind))
    assert lim["dt_over_limit"] < 1.0


def test_auto_dt_respects_the_limit():
    sc = load_scenario("fig6-1b")
    lim = closed_loop_step_limit(sc, build_controller(sc, "baseline"))
    dt = auto_dt(lim, sc.log_dt)
    assert dt <= 0.8 * lim["rk4_dt_max"]
    assert abs(sc.log_dt / dt - round(sc.log_dt / dt)) < 1e-9
