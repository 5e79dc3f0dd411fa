"""The embedding library's controller step is the compiled simulator's step with the inputs
held (``vfa.codegen.generate.ControllerUnit``, the one builder of the embedding library, the
FMU and the flight-processor builds).

rd3 holds its tuner time scales ``g_Omega``, ``g_Phi`` (6.83): zero rate, set once per step
by ``Law.sample``. A controller step that never samples them keeps their initial value 1
(about 2e4 after one second of flight here), so the embedded rd3 does not fly like the
simulated one: driven by the recorded inputs of a compiled fig6-1b rd3 run it departed
from the loop's u by 30 % of max |u| within 3 s; sampled, by 0.2 % (the loop sees the
plant at the RK4 stages, the embedded controller holds the inputs)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from vfa.codegen.held_step import unit_state
from vfa.codegen.wrapper import CompiledController

T_RUN = 7.0  # s: 2 s after the first command step (5 s)


@pytest.fixture(scope="module")
def rd3_run(fig6, controllers, libraries, build_dir):
    """(law, compiled rd3 run logged every step, the embedding controller of its library)."""
    from vfa.sim.loop.simulate import simulate

    sc, plant = fig6
    law = controllers["rd3"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = simulate(sc, law, backend="compiled", plant=plant, t_final=T_RUN,
                       log_dt=sc.dt, build_dir=build_dir)
    assert not res.diverged
    lib = libraries["rd3"]
    return law, res, CompiledController(lib.shared, lib.controller_prefix, h=sc.dt)


def test_cg_embedded_rd3_samples_held_tuner_states(rd3_run):
    """``vfa_rd3_ctrl_step`` driven by the loop's recorded y, z_cmd, sched: after every step
    the held components are the law's ``sample`` of the state at the step start (not their
    initial value) and within 2 % of the loop's, the controller state follows the loop's to
    1 %, its u the loop's to 1 % of max |u| (measured at 8 s: 0.57 % and 0.21 %; without
    the sampling the held components stay 1 and u is 30 % off)."""
    law, res, ctrl = rd3_run
    held = law.layout.indices(list(law.held_components))
    assert held.size == 2
    ctrl.reset(unit_state(law))
    n = law.n_xc
    u = []
    for k in range(res.t.size - 1):
        x_start = ctrl.xc[:n].copy()
        u.append(ctrl.step(res.y[k], res.z_cmd[k], res.extra["sched"][k:k + 1]).copy())
        want = np.array(law.sample(x_start)).ravel()[held]
        np.testing.assert_allclose(ctrl.xc[held], want, rtol=1e-13, atol=0)
    xl = res.xc[-1]
    assert np.all(np.abs(xl[held] - law.xc0[held]) > 0.5)  # the loop tuned them (from 1)
    assert np.all(np.abs(ctrl.xc[held] - xl[held]) <= 0.02 * np.abs(xl[held]))
    assert np.abs(ctrl.xc[:n] - xl).max() <= 0.01 * np.abs(xl).max()
    u, ul = np.array(u), res.u[:-1]
    assert np.abs(u - ul).max() <= 0.01 * np.abs(ul).max()
