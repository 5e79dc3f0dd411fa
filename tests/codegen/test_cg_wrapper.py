"""ctypes wrapper: the compiled controller step equals the NumPy oracle of the law integrated
by the simulator's scheme (sampling, ETDRK4 / RK4); instances are independent (interleaved
and concurrent runs are bit-identical)."""

from __future__ import annotations

import threading
import warnings

import numpy as np
import pytest
from oracles.etd import etdrk4_step, sampling
from vfa.codegen.wrapper import CompiledController

KINDS = ("baseline", "rd1", "rd2", "rd3")


def ctrl_next_law(ctrl, y, z, s, n: int) -> np.ndarray:
    """The law's part of the state one step on from ``ctrl``'s (a copy of the instance's
    state is restored: ``ctrl`` is unchanged)."""
    keep = ctrl.xc.copy()
    ctrl.step(y, z, s)
    out = ctrl.xc[:n].copy()
    ctrl.xc = keep
    return out


def _inputs(ctrl, k: int):
    """Deterministic, non-trivial measurement/command sequence."""
    t = 0.005 * k
    y = 0.01 * np.sin(np.arange(1, len(ctrl.y_names) + 1) * 0.7 * t)
    z = 0.01 * np.cos(np.arange(1, len(ctrl.z_names) + 1) * 0.3 * t)
    return y, z, np.array([np.radians(10.0) + 0.01 * np.sin(t)])


@pytest.mark.parametrize("kind", KINDS)
def test_cg_controller_step_is_rk4_of_oracle(libraries, controllers, oracle_laws, kind):
    """CompiledController.step: u = output at the step start, xc advanced by one step, the
    simulator's scheme: the held components sampled (rd3's tuner time scales), then ETDRK4 on
    the exponential groups (rd3's tuners) with y extrapolated from the previous sample
    (first-order hold, y_{k-1} = y_k on the first step), RK4 with the inputs held otherwise;
    compared with the NumPy oracle of the law and its own sampling / ETDRK4 (``oracles.etd``:
    an independent implementation of the equations the C was generated from). For rd3 the
    held-y step is computed too and must miss the C by far more than the tolerance (the
    check sees the hold)."""
    lib, law, ref = libraries[kind], controllers[kind], oracle_laws[kind]
    h = 1e-6  # the observer poles of the designs reach ~1e5 rad/s: RK4 needs h << 2.8e-5
    ctrl = CompiledController(lib.shared, lib.controller_prefix, h=h)
    xc = ref.initial_state()
    n, ny = xc.size, len(ref.y_names)
    assert np.array_equal(law.xc0, xc)
    sample, groups = sampling(ref)
    assert (sample is not None) == bool(law.held_components)
    foh = bool(groups)  # the first-order hold of the units with exponential groups
    assert ctrl.sizes["xc"] == n + (ny + 1 if foh else 0) and ctrl.sizes["xc_law"] == n
    assert np.array_equal(ctrl.xc[:n], xc) and not ctrl.xc[n:].any()  # y_{k-1} = 0, flag 0
    worst, worst_held, y_prev = 0.0, 0.0, None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(40):
            y, z, s = _inputs(ref, k)
            if sample is not None or groups:
                xs = sample(xc) if sample is not None else xc
                u_ref, _ = ref.evaluate(0.0, xs, y, z, s[0])
                grp = [(i, A, float(xs[r])) for i, A, r in groups]
                dy = y - (y if y_prev is None else y_prev)
                xc = etdrk4_step(lambda j, v, y=y, z=z, s=s, dy=dy: ref.derivative(
                    0.0, v, y + 0.5 * j * dy, z, s[0]), xs, h, grp)
                held = etdrk4_step(lambda j, v, y=y, z=z, s=s: ref.derivative(
                    0.0, v, y, z, s[0]), xs, h, grp)
                worst_held = max(worst_held, np.abs(ctrl_next_law(ctrl, y, z, s, n)
                                                    - held).max() / np.abs(held).max())
            else:
                u_ref, k1 = ref.evaluate(0.0, xc, y, z, s[0])
                k2 = ref.derivative(0.0, xc + 0.5 * h * k1, y, z, s[0])
                k3 = ref.derivative(0.0, xc + 0.5 * h * k2, y, z, s[0])
                k4 = ref.derivative(0.0, xc + h * k3, y, z, s[0])
                xc = xc + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            u = ctrl.step(y, z, s)
            y_prev = y
            worst = max(worst, np.abs(u - u_ref).max() / max(np.abs(u_ref).max(), 1e-12),
                        np.abs(ctrl.xc[:n] - xc).max() / max(np.abs(xc).max(), 1e-12))
            if foh:
                assert np.array_equal(ctrl.xc[n:], np.r_[y, 1.0])  # y_k kept, flag set
    assert worst < 1e-10, worst
    if foh:
        assert worst_held > 10 * 1e-10, worst_held  # the hold is what is checked (5.1e-9)
    y, z, s = _inputs(ref, 0)
    xdot, u = ctrl.rhs(xc, y, z, s)  # the law's state
    u_ref, xdot_ref = ref.evaluate(0.0, xc, y, z, s[0])
    assert np.allclose(xdot, xdot_ref, rtol=1e-12, atol=1e-14 * np.abs(xdot_ref).max())
    assert np.allclose(u, u_ref, rtol=1e-12, atol=1e-14 * max(np.abs(u_ref).max(), 1e-300))


def test_cg_two_instances_interleaved_bit_identical(libraries, controllers):
    lib, ref = libraries["rd3"], controllers["rd3"]
    single = CompiledController(lib.shared, lib.controller_prefix, h=1e-6)
    a = CompiledController(lib.shared, lib.controller_prefix, h=1e-6)
    b = CompiledController(lib.shared, lib.controller_prefix, h=1e-6)
    solo = []
    for k in range(200):
        solo.append(single.step(*_inputs(ref, k)).copy())
    b.xc += 0.01  # a different trajectory in the other instance
    for k in range(200):
        ua = a.step(*_inputs(ref, k)).copy()
        b.step(*_inputs(ref, 199 - k))
        assert np.array_equal(ua, solo[k]), k
    assert np.array_equal(a.xc, single.xc)


def test_cg_threads_each_own_instance_bit_identical(fig6, controllers, libraries, build_dir):
    """Closed-loop runs in several threads (one CompiledClosedLoop, i.e. one work struct,
    each) equal a single run and the compiled backend's record."""
    from vfa.codegen.wrapper import CompiledClosedLoop
    from vfa.sim.loop.run_inputs import run_inputs
    from vfa.sim.loop.simulate import simulate

    sc, plant = fig6
    law = controllers["rd2"]
    sc20 = sc.replace(t_final=20.0)
    ref = simulate(sc20, law, backend="compiled", plant=plant, build_dir=build_dir)
    lib = libraries["rd2"]
    assert ref.extra["library"] == str(lib.shared)
    ri = run_inputs(sc20, plant, law)  # the same inputs, through independent instances
    results = [None] * 4

    def work(i):
        loop = CompiledClosedLoop(lib.shared, lib.closed_loop_prefix)
        out = loop.run(ri.x0, ri.p, ri.r, ri.noise, ri.h, ri.n_steps, ri.every)
        results[i] = (out["log"][: out["n_logged"]].copy(), out["x_final"].copy())

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for log, xf in results:
        assert np.array_equal(log, results[0][0])
        assert np.array_equal(xf, results[0][1])
    assert np.array_equal(results[0][0][:, : plant.n_x], ref.x)
    assert np.array_equal(results[0][1][: plant.n_x], ref.x_final)


def test_cg_bound_step_equals_checked_step(libraries, controllers):
    """``bound_step`` (pointers computed once, the instance's own input buffers) advances the
    state exactly as the checked ``step`` does, bit for bit."""
    lib, law = libraries["rd1"], controllers["rd1"]
    checked = CompiledController(lib.shared, lib.controller_prefix, h=1e-6)
    bound = CompiledController(lib.shared, lib.controller_prefix, h=1e-6)
    y_buf, z_buf, s_buf, step = bound.bound_step()
    for k in range(50):
        y, z, s = _inputs(law, k)
        u_ref = checked.step(y, z, s).copy()
        y_buf[:], z_buf[:], s_buf[:] = y, z, s
        assert step() == 0
        assert np.array_equal(bound.u, u_ref)
        assert np.array_equal(bound.xc, checked.xc)
