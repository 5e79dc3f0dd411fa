"""The lane-batched compiled run (``vfa.sim.loop.batched_loop``, ``vfa.codegen.batched_run``):
every run's log, end step, stop reason and final state bitwise the single compiled run's,
with runs of different lengths, seeds, parameters and initial states, a run that leaves the
envelope mid-run, one that stops at once, one whose state becomes non-finite, lanes refilled
and input windows handed over."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import vfa.sim.loop.batched_loop as batched
from vfa.codegen.batched_run import IDLE, NEEDS_WINDOW, emit_batched_run
from vfa.model.fastcall import FastFunction
from vfa.sim.campaign.overrides import apply_overrides
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.compiled import loop_library, run_compiled_loop
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.run_inputs import run_inputs
from vfa.sim.scenarios.scenario import load_scenario


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    sc = load_scenario("fig4-5a").replace(t_final=12.0)
    law = build_controller(sc, "rd1")
    runs, cls = [], []
    for i, (t_final, lam) in enumerate([(12.0, 1.0), (12.0, -1.0), (7.3, 0.3), (12.0, 1.5),
                                        (12.0, 1.0), (9.0, 1.0), (12.0, 1.0)]):
        s = apply_overrides(sc, {"lambda_scale": lam, "t_final": t_final}).replace(seed=1 + i)
        plant = build_plant(s)
        cl = closed_loop(plant.model, law)
        ri = run_inputs(s, plant, law)
        if i == 4:
            ri.x0[0] += 50.0          # outside the envelope at t = 0
        if i == 6:
            ri.x0[4] = 1e308          # the actuator state: its rate overflows, k1 non-finite
        runs.append(ri)
        cls.append(cl)
    return cls, runs, tmp_path_factory.mktemp("batched-loop")


def test_every_run_is_bitwise_the_single_compiled_run(loop, monkeypatch):
    """7 runs on 4 lanes (a lane takes the next run when its run stops), windows of 100 steps
    (handed over 10x per run): log, k_end, why and final state equal the single run's."""
    cls, runs, d = loop
    assert len({loop_library(cl, d).key for cl in cls}) == 1  # one library: p differs only
    monkeypatch.setattr(batched, "BATCH_WINDOW_STEPS", 100)
    outs = batched.run_batched(cls[0], runs, d, lanes=4)
    whys = []
    for cl, ri, ob in zip(cls, runs, outs, strict=True):
        o1 = run_compiled_loop(cl, ri, d)
        whys.append((o1.why, o1.k_end))
        assert (ob.why, ob.k_end) == (o1.why, o1.k_end)
        assert ob.log.shape == o1.log.shape
        assert np.array_equal(ob.log, o1.log, equal_nan=True)
        assert np.array_equal(ob.x_final, o1.x_final, equal_nan=True)
    # what the runs cover: completed, left the envelope mid-run, shorter, at once, non-finite
    assert whys[0] == (0, 2400) and whys[2] == (0, 1460) and whys[5] == (0, 1800)
    assert whys[1][0] == 1 and 0 < whys[1][1] < 2400
    assert whys[4] == (1, 0) and whys[6][0] == 2


def test_the_step_k1_is_the_rhs(loop):
    """At a run's last step the batched loop checks the step's ``k1`` where the single
    driver evaluates ``rhs``: the same number, bitwise (the step's first stage)."""
    cls, runs, _ = loop
    cl, ri = cls[0], runs[0]
    step, rhs = FastFunction(cl.step), FastFunction(cl.rhs)
    rng = np.random.default_rng(3)
    for k in (0, 17, 400):
        x = ri.x0 * (1 + 0.1 * rng.normal(size=ri.x0.size))
        r = rng.normal(size=(3, ri.r.shape[1]))
        n = ri.noise[k]
        k1 = np.asarray(step(x, r[0], r[1], r[2], n, ri.p, ri.h)[1]).ravel()
        assert np.array_equal(k1, np.asarray(rhs(x, r[0], n, ri.p)[0]).ravel())


def test_lane_protocol_refuses_a_waiting_lane(loop, monkeypatch):
    """``advance`` refuses to run while a lane waits for its window (its state would be
    overwritten by an idle lane's copy)."""
    cls, runs, d = loop
    bl = batched.batched_loop(cls[0], 4, d)
    bl.state[:] = IDLE
    bl.state[1] = NEEDS_WINDOW
    with pytest.raises(ValueError, match="RUNNING or IDLE"):
        bl.advance()


def test_refuses_lanes_that_are_no_vector_width():
    s = [ca.SX.sym(c) for c in "xabcnph"]
    f = ca.Function("s", s, [s[0] * s[6], -s[0]])
    g = ca.Function("e", [s[0], s[5]], [s[0]])
    h = ca.Function("l", [s[0], s[1], s[4], s[5]], [s[0]])
    assert "int z_advance(" in emit_batched_run(f, g, h, "z", lanes=8, env_offsets=(0, 0))
    with pytest.raises(ValueError, match="power of two"):
        emit_batched_run(f, g, h, "z", lanes=3, env_offsets=(0, 0))
