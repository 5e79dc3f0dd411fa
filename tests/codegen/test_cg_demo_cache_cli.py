"""The standalone C demo, the content-hash cache and the ``vfa codegen`` command."""

from __future__ import annotations

import dataclasses
import json
import subprocess

import numpy as np
import pytest
from vfa.codegen.build import build_controller_library
from vfa.codegen.demo import write_demo
from vfa.codegen.run import run_compiled
from vfa.codegen.symbolic_controllers import from_runtime
from vfa.codegen.symbolic_plant import plant_model


def _parse(stdout: str) -> dict[str, str]:
    return dict(line.split(" ", 1) for line in stdout.strip().splitlines())


def test_cg_demo_runs_and_matches_compiled_backend(fig6, controllers, libraries, tmp_path,
                                                   build_dir):
    """controller_demo (plain C, commands evaluated in C) reproduces the compiled run."""
    from vfa.sim.scenario import NoiseSpec

    sc, plant = fig6
    sc = sc.replace(t_final=40.0, sine=dataclasses.replace(sc.sine, amplitude=0.05))
    ctrl = controllers["rd2"]
    exe = write_demo(libraries["rd2"], sc, ctrl, tmp_path)
    out = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60, check=True)
    res = _parse(out.stdout)
    assert res["scenario"] == "fig6-1b" and res["controller"] == "rd2"
    rc = run_compiled(sc, ctrl, plant=plant, build_dir=build_dir)
    assert int(res["steps"]) == rc.n_steps
    assert int(res["diverged"]) == int(rc.diverged)
    xf = np.array([float(res[f"x_final[{i}]"]) for i in range(plant.n_x)])
    # the same library; only exp/sin of the C library vs NumPy differ (last bits)
    scale = np.abs(rc.x).max()
    assert np.abs(xf - rc.x[-1]).max() <= 1e-9 * scale
    with pytest.raises(ValueError, match="noise-free"):
        write_demo(libraries["rd2"], sc.replace(noise=NoiseSpec(output_std=0.1)), ctrl,
                   tmp_path)


def test_cg_cache_reuses_and_rebuilds_on_change(fig6, controllers, libraries, build_dir):
    sc, _ = fig6
    lib = libraries["baseline"]
    mtime = lib.shared.stat().st_mtime_ns
    again = build_controller_library(from_runtime(controllers["baseline"]), plant_model(sc),
                                     build_dir)
    assert again.directory == lib.directory
    assert again.shared.stat().st_mtime_ns == mtime, "a current build was recompiled"
    # different gain tables -> different key, different directory
    from vfa.controller.runtime import make_controller
    from vfa.controller.runtime.gains import law_matrices_from_record
    from vfa.sim.controllers import build_design

    M = law_matrices_from_record(build_design(sc, "baseline"))
    other = make_controller("baseline", dataclasses.replace(M, K=M.K * (1 + 1e-12)))
    sym = from_runtime(other)
    assert sym.tables_hash != from_runtime(controllers["baseline"]).tables_hash
    # a different scenario structure (first-order actuators) -> different key
    from vfa.sim.scenario import load_scenario

    pm1 = plant_model(load_scenario("fig5-1b"))
    assert pm1.structure() != plant_model(sc).structure()


def test_cg_cli_builds_index_and_demo(tmp_path):
    from vfa.sim.cli import main

    out = tmp_path / "cg"
    rc = main(["codegen", "--out", str(out), "--controllers", "baseline", "--demo",
               "baseline"])
    assert rc == 0
    index = json.loads((out / "index.json").read_text())
    assert set(index["libraries"]) == {"baseline"}
    assert (out / "controller_demo").exists()
    run = subprocess.run([str(out / "controller_demo")], capture_output=True, text=True,
                         timeout=60, check=True)
    assert "t_end" in run.stdout
    assert main(["codegen", "--out", str(out), "--controllers", "nope"]) == 2
