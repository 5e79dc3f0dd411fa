"""Lane-batched closed-loop step (``vfa.codegen.batched``): every lane bitwise the single
evaluation of the same CasADi Function, over a trajectory, with a diverging lane that
changes no other lane, and every supported operation on edge values."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from vfa.codegen.batched import LANES, BatchedFunction, emit_batched
from vfa.model.fastcall import FastFunction
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.run_inputs import run_inputs
from vfa.sim.scenarios.scenario import load_scenario


def _single(f, inputs, lane):
    return [np.asarray(v, dtype=float).ravel()
            for v in f(*[np.asarray(a[lane]) for a in inputs])]


@pytest.fixture(scope="module")
def step(tmp_path_factory):
    sc = load_scenario("fig4-5a").replace(t_final=5.0)
    plant = build_plant(sc)
    law = build_controller(sc, "rd1")
    cl = closed_loop(plant.model, law)
    # one run per lane: noise seeds 1..4, initial states 0, +-1 %, 2 % off the scenario's
    runs = [run_inputs(sc.replace(seed=1 + lane), plant, law) for lane in range(LANES)]
    for lane, ri in enumerate(runs):
        ri.x0[:] *= 1.0 + 0.01 * ((-1) ** lane) * lane
    return cl.step, BatchedFunction(cl.step, tmp_path_factory.mktemp("batched")), runs


def _inputs(f, rng, h=0.01):
    ins = [np.stack([rng.normal(size=f.nnz_in(i)) * 0.1 * (1 + lane)
                     for lane in range(LANES)]) for i in range(f.n_in())]
    ins[f.index_in("h")][:] = h
    return ins


def test_trajectory_of_every_lane_is_the_single_runs(step):
    """Each lane's RK4 trajectory (its own seed, commands and initial state) is bitwise what
    the Python backend's loop computes for that run alone (``FastFunction(cl.step)``)."""
    f, bf, runs = step
    single = FastFunction(f)
    X = np.stack([ri.x0 for ri in runs])
    Xs = [ri.x0.copy() for ri in runs]
    p = np.stack([ri.p for ri in runs])
    h = np.full((LANES, 1), runs[0].h)
    for k in range(runs[0].n_steps):
        r = [np.stack([ri.r[2 * k + j] for ri in runs]) for j in range(3)]
        noise = np.stack([ri.noise[k] for ri in runs])
        X, k1 = bf([X, *r, noise, p, h])
        for lane, ri in enumerate(runs):
            xn, k1s = single(Xs[lane], ri.r[2 * k], ri.r[2 * k + 1], ri.r[2 * k + 2],
                             ri.noise[k], ri.p, ri.h)
            Xs[lane] = np.asarray(xn, dtype=float).ravel().copy()
            assert np.array_equal(X[lane], Xs[lane]), (k, lane)
            assert np.array_equal(k1[lane], np.asarray(k1s, dtype=float).ravel()), (k, lane)
    assert np.all(np.isfinite(X)) and not np.array_equal(X[0], X[1])


def test_a_diverging_lane_changes_no_other_lane(step):
    f, bf, _ = step
    ins = _inputs(f, np.random.default_rng(2))
    ins[0][2] = np.array([np.nan, np.inf, -np.inf, 1e308] * 4)[: f.nnz_in(0)]
    out = bf(ins)
    for lane in (0, 1, 3):
        ref = _single(f, ins, lane)
        assert all(np.array_equal(o[lane], r) for o, r in zip(out, ref, strict=True))
    ref2 = _single(f, ins, 2)
    assert all(np.array_equal(o[2], r, equal_nan=True) for o, r in zip(out, ref2, strict=True))
    assert not np.all(np.isfinite(out[0][2]))


def test_every_supported_operation_on_edge_values(tmp_path):
    x = ca.SX.sym("x", 2)
    a, b = x[0], x[1]
    exprs = [a + b, a - b, a * b, a / b, -a, a ** 2, 2 * a, ca.sin(a), ca.cos(a), ca.exp(a),
             ca.log(ca.fabs(a)), ca.sqrt(ca.fabs(b)), ca.fabs(a), ca.atan2(a, b),
             ca.fmax(a, b), ca.fmin(a, b), a < b, a <= b, ca.logic_not(a),
             ca.if_else(a <= b, b, 0), ca.tan(a), ca.tanh(b), ca.floor(a), ca.ceil(b),
             ca.SX(-0.0) * a]
    f = ca.Function("ops", [x], [ca.vertcat(*exprs)])
    bf = BatchedFunction(f, tmp_path, lanes=4)
    vals = np.array([[0.3, -1.7], [-0.0, 0.0], [np.nan, 2.0], [-np.inf, 5e-324]])
    out = bf([vals])[0]
    for lane in range(4):
        ref = np.asarray(f(vals[lane]), dtype=float).ravel()
        assert np.array_equal(out[lane], ref, equal_nan=True), lane
        assert np.array_equal(np.signbit(out[lane]), np.signbit(ref))


def test_refuses_what_it_cannot_emit():
    x = ca.SX.sym("x")
    with pytest.raises(NotImplementedError, match="OP_ERF"):
        emit_batched(ca.Function("e", [x], [ca.erf(x)]), "e4")
    with pytest.raises(ValueError, match="power of two"):
        emit_batched(ca.Function("s", [x], [x]), "s3", lanes=3)
    X = ca.MX.sym("X")
    with pytest.raises(ValueError, match="SX Function"):
        emit_batched(ca.Function("m", [X], [X]), "m4")
