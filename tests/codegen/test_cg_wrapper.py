"""ctypes wrapper: the compiled controller step equals the reference law integrated by RK4;
instances are independent (interleaved and concurrent runs are bit-identical)."""

from __future__ import annotations

import threading
import warnings

import numpy as np
import pytest
from vfa.codegen.run import run_compiled
from vfa.codegen.wrapper import CompiledController

KINDS = ("baseline", "rd1", "rd2", "rd3")


def _inputs(ctrl, k: int):
    """Deterministic, non-trivial measurement/command sequence."""
    t = 0.005 * k
    y = 0.01 * np.sin(np.arange(1, len(ctrl.y_names) + 1) * 0.7 * t)
    z = 0.01 * np.cos(np.arange(1, len(ctrl.z_names) + 1) * 0.3 * t)
    return y, z, np.array([np.radians(10.0) + 0.01 * np.sin(t)])


@pytest.mark.parametrize("kind", KINDS)
def test_cg_controller_step_is_rk4_of_reference(libraries, controllers, kind):
    """CompiledController.step: u = output at the step start, xc advanced by one RK4 step
    with the inputs held; compared with RK4 of the NumPy reference law."""
    lib, ref = libraries[kind], controllers[kind]
    h = 1e-6  # the observer poles of the designs reach ~1e5 rad/s: RK4 needs h << 2.8e-5
    ctrl = CompiledController(lib.shared, lib.controller_prefix, h=h)
    xc = ref.initial_state()
    assert np.array_equal(ctrl.xc, xc)
    worst = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(40):
            y, z, s = _inputs(ref, k)
            u_ref, k1 = ref.evaluate(0.0, xc, y, z, s[0])
            k2 = ref.derivative(0.0, xc + 0.5 * h * k1, y, z, s[0])
            k3 = ref.derivative(0.0, xc + 0.5 * h * k2, y, z, s[0])
            k4 = ref.derivative(0.0, xc + h * k3, y, z, s[0])
            xc = xc + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            u = ctrl.step(y, z, s)
            worst = max(worst, np.abs(u - u_ref).max() / max(np.abs(u_ref).max(), 1e-12),
                        np.abs(ctrl.xc - xc).max() / max(np.abs(xc).max(), 1e-12))
    assert worst < 1e-10, worst
    xdot, u = ctrl.rhs(xc, *_inputs(ref, 0))
    u_ref, xdot_ref = ref.evaluate(0.0, xc, *(v if i < 2 else v[0]
                                              for i, v in enumerate(_inputs(ref, 0))))
    assert np.allclose(xdot, xdot_ref, rtol=1e-12, atol=1e-14 * np.abs(xdot_ref).max())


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
    """Closed-loop runs in several threads (one work struct each) equal a single run."""
    from vfa.codegen.wrapper import CompiledClosedLoop

    sc, plant = fig6
    ctrl = controllers["rd2"]
    ref = run_compiled(sc, ctrl, plant=plant, t_final=20.0, build_dir=build_dir)
    lib = libraries["rd2"]
    # the same inputs through independent CompiledClosedLoop instances, concurrently
    from vfa.codegen.run import envelope_values, stage_signals
    from vfa.codegen.symbolic_plant import plant_model, plant_parameters
    from vfa.model import build_model
    from vfa.sim.plant import reference_trim

    sc20 = sc.replace(t_final=20.0)
    pm = plant_model(sc20)
    n = int(round(sc20.t_final / sc20.dt))
    every = int(round(sc20.log_dt / sc20.dt))
    r, dist, _ = stage_signals(sc20, plant, pm, n, sc20.dt)
    noise = np.zeros((n + 1, pm.noise_layout.size))
    tp, lin = reference_trim(build_model("thesis"), sc20.plant.eta0_deg)
    p = plant_parameters(pm, sc20, tp, lin, envelope_values())
    x0 = np.concatenate([plant.x0, ctrl.initial_state()])
    results = [None] * 4

    def work(i):
        loop = CompiledClosedLoop(lib.shared, lib.closed_loop_prefix)
        out = loop.run(x0, p, r, noise, sc20.dt, n, every)
        results[i] = (out["log"][: out["n_logged"]].copy(), out["x_final"].copy())

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for log, xf in results:
        assert np.array_equal(log, results[0][0])
        assert np.array_equal(xf, results[0][1])
    n_x = plant.n_x
    assert np.array_equal(results[0][0][:, :n_x], ref.x)
