"""The rule of ``vfa.codegen.held_step.check_sampled_law``: a law with exponential tuner
groups (rd3 with normalised tuners) is refused as a sampled-data controller, in the API
(``simulate_sampled``) and in ``vfa codegen --fmu / --target`` and ``vfa sim --precision``
(exit 2, one line, nothing written); and the behaviour the rule rests on: flown with its
inputs held at h = 5 ms, rd3 diverges on fig6-1b (commands from 5 s) where the simulator's
compiled run of the same law does not (``VFA_SLOW=1``: it builds two closed-loop libraries,
about 80 s)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from vfa.codegen.held_step import SampledLawError, check_sampled_law
from vfa.sim.loop.sampled import simulate_sampled

T_RUN = 16.0  # the sampled rd3 diverges 8.4 s after the first command (5 s)


def test_cg_sampled_rule_refuses_tuner_groups_only(controllers):
    rd3 = controllers["rd3"]
    assert rd3.exponential  # normalised tuners (mu > 0) on fig6-1b
    with pytest.raises(SampledLawError, match=r"^rd3\S* with normalised tuners \(mu_xi = .*"
                                              r"g\*h < 1 \(h < 2\.5e-07 s"):
        check_sampled_law(rd3, 0.005)
    for kind in ("baseline", "rd1", "rd2"):
        assert not controllers[kind].exponential
        check_sampled_law(controllers[kind], 0.005)


def test_cg_simulate_sampled_refuses_rd3_before_building(fig6, controllers, tmp_path):
    sc, plant = fig6
    with pytest.raises(SampledLawError, match=r"g\*h < 1"):
        simulate_sampled(sc, controllers["rd3"], plant=plant, t_final=0.1, build_dir=tmp_path)
    assert not any(tmp_path.iterdir())  # refused before any build


@pytest.mark.skipif(not os.environ.get("VFA_SLOW"), reason="set VFA_SLOW=1 (two closed-loop "
                    "libraries, about 80 s)")
def test_cg_sampled_rd3_diverges_where_simulator_flies(fig6, controllers, build_dir):
    from vfa.sim.loop.simulate import simulate

    sc, plant = fig6
    rd3 = controllers["rd3"]
    held = simulate_sampled(sc, rd3, plant=plant, t_final=T_RUN, build_dir=build_dir,
                            allow_unstable=True)
    joint = simulate(sc, rd3, backend="compiled", plant=plant, t_final=T_RUN,
                     build_dir=build_dir)
    assert held.diverged and 10.0 < held.t_diverged < T_RUN, held.t_diverged
    assert not joint.diverged and np.abs(joint.u).max() > 1e-2  # commanded, and it flies


def test_cg_cli_sampled_rd3_refused(tmp_path, capsys):
    """``vfa codegen --fmu`` (default fig6-1b rd3) and ``vfa sim ... --precision double``
    with rd3: exit 2, one line naming the bound, no traceback, nothing written."""
    from vfa.sim.cli import main

    fmu = tmp_path / "rd3.fmu"
    assert main(["codegen", "--fmu", str(fmu)]) == 2
    err = capsys.readouterr().err
    assert "g*h < 1" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not fmu.exists()
    out = tmp_path / "run"
    assert main(["sim", "fig6-1b", "--controller", "rd3", "--backend", "compiled",
                 "--precision", "double", "--t-final", "0.1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "g*h < 1" in err and "Traceback" not in err
    assert not out.exists()
