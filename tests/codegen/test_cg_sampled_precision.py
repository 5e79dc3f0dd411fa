"""The generated controller library flown in closed loop as a sampled-data controller
(``vfa.sim.loop.sampled``), in double and single precision, against the double plant.

fig4-5b rd1 (linear plant: a small plant library), 20 s: the sampled loop feeds the library
the logged measurements of each step start (its final state equals the library driven
offline by the logged y, z_cmd, sched), flies like the simulator's own compiled run (the
controller seen at the step start instead of the RK4 stages), single precision departs from
double by round-off only; single precision of rd3 is refused unless allowed; the CLI flag."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from vfa.codegen.build import build_library
from vfa.codegen.wrapper import CompiledController
from vfa.sim.loop.sampled import simulate_sampled

T_RUN = 20.0


@pytest.fixture(scope="module")
def runs(build_dir):
    from vfa.sim.loop.controllers import build_controller, build_design
    from vfa.sim.loop.plant import build_plant
    from vfa.sim.loop.simulate import simulate
    from vfa.sim.scenarios.scenario import load_scenario

    sc = load_scenario("fig4-5b")
    sc = sc.replace(log_dt=sc.dt)
    plant = build_plant(sc)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        law = build_controller(sc, "rd1", design=build_design(sc, "rd1"))
        out = {"compiled": simulate(sc, law, backend="compiled", plant=plant, t_final=T_RUN,
                                    build_dir=build_dir)}
        for prec in ("double", "single"):
            out[prec] = simulate_sampled(sc, law, precision=prec, plant=plant, t_final=T_RUN,
                                         build_dir=build_dir)
    return law, sc.dt, out


def test_cg_sampled_loop_feeds_the_library_its_logged_inputs(runs, build_dir):
    """The double run's controller state at the end = the double library stepped offline by
    the logged (y, z_cmd, sched) of every step (bitwise: the same C, the same inputs); its u
    at every step = the library's u."""
    law, h, out = runs
    res = out["double"]
    assert not res.diverged and res.extra["backend"] == "sampled-double"
    assert res.t.size == round(T_RUN / h) + 1
    lib = build_library(law.kind, law, None, build_dir)
    ctrl = CompiledController(lib.shared, lib.controller_prefix, h=h)
    u = np.array([ctrl.step(res.y[k], res.z_cmd[k], res.extra["sched"][k:k + 1]).copy()
                  for k in range(res.t.size - 1)])
    np.testing.assert_array_equal(ctrl.xc, res.xc_final)
    np.testing.assert_array_equal(u, res.u[:-1])


def test_cg_sampled_double_flies_like_the_simulator_and_single_like_double(runs):
    """Sampled double vs the compiled simulator: u within 1 % of max |u| (measured 0.15 %);
    single vs double: different (float arithmetic) but within 1e-4 of max |u|."""
    _, _, out = runs
    uc, ud, us = out["compiled"].u, out["double"].u, out["single"].u
    scale = np.abs(uc).max()
    assert scale > 1e-2  # the loop is commanded
    assert np.abs(ud - uc).max() <= 1e-2 * scale
    du = np.abs(us - ud).max()
    assert 0 < du <= 1e-4 * scale, du
    assert out["single"].extra["backend"] == "sampled-single"


def test_cg_sampled_single_rd3_refused_unless_allowed(fig6, controllers, build_dir):
    sc, plant = fig6
    with pytest.raises(ValueError, match=r"single precision breaks rd3.*g_Omega"):
        simulate_sampled(sc, controllers["rd3"], precision="single", plant=plant,
                         t_final=0.1, build_dir=build_dir)


def test_cg_cli_sim_precision_needs_compiled_backend(tmp_path, capsys):
    """``vfa sim --precision single`` with the Python backend: exit 2, one line, no output."""
    from vfa.sim.cli import main

    out = tmp_path / "run"
    rc = main(["sim", "fig4-5b", "--controller", "rd1", "--precision", "single", "--t-final",
               "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "--backend compiled" in err and "Traceback" not in err
    assert not out.exists()
