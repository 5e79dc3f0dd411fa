"""The default dt is inside the RK4 stability region of the chapter-4 and rd2 closed loops
(the claim of sim/README.md), and `auto_dt` stays inside the limit."""

from __future__ import annotations

import pytest
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.stepsize import auto_dt, closed_loop_step_limit
from vfa.sim.scenarios.scenario import DEFAULT_DT, load_scenario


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


def test_limit_is_sharp_on_the_linear_time_invariant_loop():
    """fig4-5a baseline (linear plant, fixed-gain law: the loop is the snapshot): a run just
    inside the RK4 limit stays bounded, one just outside blows up (the fastest mode, an
    actuator/observer pole at |lambda| = 369 1/s)."""
    import numpy as np
    from vfa.sim.loop.plant import build_plant
    from vfa.sim.loop.simulate import simulate

    sc = load_scenario("fig4-5a")
    c = build_controller(sc, "baseline")
    lim = closed_loop_step_limit(sc, c)
    assert lim["max_real_eig"] < 0 and lim["max_abs_eig"] == pytest.approx(369.0, rel=1e-3)
    p = build_plant(sc)
    inside = simulate(sc, c, plant=p, dt=0.95 * lim["rk4_dt_max"], t_final=20.0)
    outside = simulate(sc, c, plant=p, dt=1.05 * lim["rk4_dt_max"], t_final=20.0,
                       check_dt=False)
    assert not inside.diverged and np.abs(inside.x).max() < 0.1
    assert outside.diverged and outside.reason.startswith("|q| = ")


def test_check_step_size_refuses_a_dt_beyond_the_limit():
    from vfa.sim.loop.stepsize import StepSizeError, check_step_size

    sc = load_scenario("fig4-5b")
    c = build_controller(sc, "rd1")
    assert check_step_size(sc, c)["dt"] == DEFAULT_DT
    with pytest.raises(StepSizeError, match=r"dt = 0.01 s exceeds the RK4 stability limit "
                                            r"0.00755 s of the stiffest closed-loop mode"):
        check_step_size(sc.replace(dt=0.01), c)


def test_simulate_refuses_a_run_that_cannot_be_stable(tmp_path):
    """Issue 12 item 7: a user plant whose observer has a pole of a few thousand rad/s (the rd1
    design with a large eps) silently went to NaN at dt = 2 ms. simulate() now refuses it
    before the run, naming the mode and a dt that works, on both backends; with that dt it
    runs."""
    import json

    from vfa.controller.design.designs import DESIGNS
    from vfa.controller.plants.actuated import actuated_plant
    from vfa.sim.loop.simulate import simulate
    from vfa.sim.loop.stepsize import StepSizeError
    from vfa.sim.scenarios.scenario import parse_scenario

    P = actuated_plant([[-0.5, 1.0, 0.0], [-2.0, -0.8, 0.5], [0.0, 0.0, -1.5]],
                       [[0.0, 0.2], [1.5, 0.3], [0.2, 1.0]], [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                       [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    (tmp_path / "P.json").write_text(json.dumps(P.to_dict()))
    sc = parse_scenario({"name": "fast", "t_final": 2.0, "dt": 0.002, "log_dt": 0.01,
                         "plant": {"kind": "linear", "file": "P.json"},
                         "actuators": {"order": 0},
                         "commands": {"z0": {"steps": [[0.5, 0.1]]}, "z1": {}}},
                        base_dir=tmp_path)
    d = DESIGNS["rd1"](P, eps=2000.0)
    law = build_controller(sc, "rd1", design=d)
    lim = closed_loop_step_limit(sc, law)
    assert lim["max_abs_eig"] > 1000.0 and lim["dt_over_limit"] > 1.0
    for backend in ("python", "compiled"):
        with pytest.raises(StepSizeError, match=r"dt = 0.002 s exceeds the RK4 stability "
                                                r"limit .*\|lambda\| = \d+ 1/s at t = 0\); "
                                                r"use dt <= [0-9.e-]+ s"):
            simulate(sc, law, backend=backend)
    ok = 0.8 * lim["rk4_dt_max"]
    res = simulate(sc, law, dt=ok, log_dt=ok)
    assert not res.diverged and abs(res.z[-1, 0] - 0.1) < 0.1
