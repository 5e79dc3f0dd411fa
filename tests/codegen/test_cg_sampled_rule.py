"""rd3 as a sampled-data controller (``vfa.codegen.held_step``): its step extrapolates ``y``
from the previous sample (first-order hold) and it is allowed up to the step bound
``H_FLIES`` (``check_sampled_law``), in the API (``simulate_sampled``) and in ``vfa codegen
--fmu / --target`` and ``vfa sim --precision`` (above it: exit 2, one line naming the bound,
nothing written). Flown at the bound on fig6-1b (commands from 5 s, 30 s) it flies and is
commanded, where the held-``y`` step diverged 8.4-10.3 s after the first command at every
step from 0.1 to 5 ms; the default ``vfa codegen --fmu OUT.fmu`` (fig6-1b rd3) exports at
the bound and that FMU, driven by the sampled run's inputs, gives the run's ``u`` to
round-off. ``VFA_SLOW=1`` adds the held-``y`` divergence itself (two more libraries)."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from vfa.codegen.held_step import (
    H_FLIES,
    SampledLawError,
    check_sampled_law,
    held_step_functions,
    sampled_step,
    unit_state,
)
from vfa.sim.loop.sampled import simulate_sampled

T_RUN = 30.0  # s: 25 s after the first command step (5 s)


def test_cg_sampled_rule_bounds_tuner_groups_only(controllers):
    rd3 = controllers["rd3"]
    assert rd3.exponential  # normalised tuners (mu > 0) on fig6-1b
    with pytest.raises(SampledLawError, match=r"^rd3\S* with normalised tuners \(mu_xi = .*"
                                              rf"needs h <= {H_FLIES:g} s, got h = 0\.005 s"):
        check_sampled_law(rd3, 0.005)
    check_sampled_law(rd3, H_FLIES)
    check_sampled_law(rd3, 0.5 * H_FLIES)
    assert sampled_step(rd3, 0.005) == H_FLIES and sampled_step(rd3, 1e-3) == 1e-3
    for kind in ("baseline", "rd1", "rd2"):
        assert not controllers[kind].exponential
        check_sampled_law(controllers[kind], 0.005)
        assert sampled_step(controllers[kind], 0.005) == 0.005


def test_cg_simulate_sampled_refuses_rd3_above_the_bound_before_building(fig6, controllers,
                                                                          tmp_path):
    sc, plant = fig6
    assert sc.dt > H_FLIES
    with pytest.raises(SampledLawError, match=rf"needs h <= {H_FLIES:g} s"):
        simulate_sampled(sc, controllers["rd3"], plant=plant, t_final=0.1, build_dir=tmp_path)
    assert not any(tmp_path.iterdir())  # refused before any build


@pytest.fixture(scope="module")
def sampled_rd3(fig6, controllers, build_dir):
    """The sampled rd3 run at the bound (commands from 5 s, every step logged)."""
    sc, plant = fig6
    sc = sc.replace(dt=H_FLIES, log_dt=H_FLIES)
    return sc, simulate_sampled(sc, controllers["rd3"], plant=plant, t_final=T_RUN,
                                build_dir=build_dir)


def test_cg_sampled_rd3_flies_at_the_bound(sampled_rd3):
    """Regression: with the held-``y`` step this run diverged 8.4-10.3 s after the first
    command; with the first-order hold it flies the 25 s after it, commanded."""
    _, res = sampled_rd3
    assert not res.diverged and res.t_end == T_RUN
    assert np.abs(res.u).max() > 1e-2
    assert np.abs(res.u[res.t >= 15.0]).max() > 1e-2  # still commanded past the divergence


@pytest.fixture(scope="module")
def default_fmu(tmp_path_factory):
    """``vfa codegen --fmu OUT.fmu`` on defaults (fig6-1b rd3): (exit code, path)."""
    from vfa.sim.cli import main

    path = tmp_path_factory.mktemp("fmu_default") / "rd3.fmu"
    return main(["codegen", "--fmu", str(path)]), path


def test_cg_cli_default_fmu_is_rd3_at_the_bound(default_fmu):
    """The default export succeeds at the bound, named in the modelDescription (its step and
    its description) and valid for fmpy."""
    from fmpy.validation import validate_fmu

    rc, path = default_fmu
    assert rc == 0 and path.is_file()
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    assert float(root.find("DefaultExperiment").get("stepSize")) == H_FLIES
    assert f"step {H_FLIES:g} s, not the scenario's 0.005 s" in root.get("description")


def test_cg_default_fmu_equals_the_sampled_loop(default_fmu, sampled_rd3, controllers):
    """The default FMU driven by the sampled run's inputs (set inputs, read u, doStep, every
    step) gives the run's ``u`` (the embedding library's) to round-off, 1e-12 of max |u|; on
    the first 2 s after the command the unit's step in CasADi's VM (the first-order hold
    included) gives the FMU's ``u`` to 1e-12 as well; reset restores the hold's initial
    state (the rerun is bit-identical) and a doStep of two controller steps is an error."""
    from fmpy.fmi1 import FMICallException
    from fmu_driver import run2, slave2

    law = controllers["rd3"]
    sc, res = sampled_rd3
    _, path = default_fmu
    h = sc.dt
    U = np.column_stack([res.y, res.z_cmd, res.extra["sched"]])
    s, vr = slave2(path, "rd3")
    got = run2(s, vr, law, U, h, U.shape[0] - 1)
    s.reset()  # back to the initial unit state: the hold's flag 0, the first step holds y
    np.testing.assert_array_equal(run2(s, vr, law, U, h, round(7.0 / h)),
                                  got[: round(7.0 / h)])
    with pytest.raises(FMICallException):  # two controller steps in one: refused (the hold)
        s.doStep(currentCommunicationPoint=7.0, communicationStepSize=2 * h)
    s.freeInstance()
    ref = res.u[:-1]
    scale = np.abs(ref).max()
    assert scale > 1e-2
    assert np.abs(got - ref).max() <= 1e-12 * scale, np.abs(got - ref).max() / scale
    _, step = held_step_functions("ref", law)
    ny, nz = len(law.y_names), len(law.z_names)
    xc, vm = unit_state(law), []
    for r in U[: round(7.0 / h)]:
        xn, u = step(xc, r[:ny], r[ny:ny + nz], r[-1:], h)
        vm.append(np.array(u).ravel())
        xc = np.array(xn).ravel()
    vm = np.array(vm)
    assert np.abs(vm - got[: len(vm)]).max() <= 1e-12 * np.abs(vm).max()


def test_cg_cli_sampled_rd3_above_the_bound_refused(tmp_path, capsys):
    """``vfa codegen --fmu --step 0.005`` (fig6-1b rd3) and ``vfa sim ... --precision
    double`` with rd3 at the scenario's 5 ms: exit 2, one line naming the bound, no
    traceback, nothing written."""
    from vfa.sim.cli import main

    fmu = tmp_path / "rd3.fmu"
    assert main(["codegen", "--fmu", str(fmu), "--step", "0.005"]) == 2
    err = capsys.readouterr().err
    assert f"needs h <= {H_FLIES:g} s" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not fmu.exists()
    out = tmp_path / "run"
    assert main(["sim", "fig6-1b", "--controller", "rd3", "--backend", "compiled",
                 "--precision", "double", "--t-final", "0.1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"needs h <= {H_FLIES:g} s" in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.skipif(not os.environ.get("VFA_SLOW"), reason="set VFA_SLOW=1 (a held-y "
                    "library and a 5 ms closed loop, about 80 s)")
def test_cg_sampled_rd3_held_y_diverges_where_simulator_flies(fig6, controllers, build_dir,
                                                             monkeypatch):
    """The behaviour the first-order hold mends: rd3 with ``y`` held over the step (the
    unit built without the hold) diverges at 5 ms 10-16 s into fig6 (commands from 5 s),
    where the simulator's compiled run does not."""
    import vfa.codegen.held_step as hs
    from vfa.sim.loop.simulate import simulate

    sc, plant = fig6
    rd3 = controllers["rd3"]
    monkeypatch.setattr(hs, "first_order_hold", lambda law: False)
    held = simulate_sampled(sc, rd3, plant=plant, t_final=16.0, build_dir=build_dir / "held",
                            allow_unstable=True)
    monkeypatch.undo()
    joint = simulate(sc, rd3, backend="compiled", plant=plant, t_final=16.0,
                     build_dir=build_dir)
    assert held.diverged and 10.0 < held.t_diverged < 16.0, held.t_diverged
    assert not joint.diverged and np.abs(joint.u).max() > 1e-2
