"""Issue 12, "any plant": a user's own linear plant (not the VFA) from PLANT.json through
design, closed-loop simulation on both backends and a controller-only C library.

The plant: three states, two inputs, two measured rates and two tracked outputs, written in
the augmented form (4.5) by :func:`vfa.controller.plants.actuated.actuated_plant` - without
actuators (relative degree one: baseline, rd1), with first-order actuators (rd2) and with
second-order actuators (rd3) in front of the same plant. The README's "your own aircraft"
walk is the first test, command by command.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from vfa.controller.plants.actuated import actuated_plant

AP = [[-0.5, 1.0, 0.0], [-2.0, -0.8, 0.5], [0.0, 0.0, -1.5]]
BP = [[0.0, 0.2], [1.5, 0.3], [0.2, 1.0]]
CP = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
CPZ = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
#: actuator order of the design plant -> the law written for it
KIND_OF_ORDER = {0: ("baseline", "rd1"), 1: ("rd2",), 2: ("rd3",)}

SCENARIO = """name = "my-aircraft"
t_final = 40.0
[plant]
kind = "linear"
file = "{file}"
[actuators]
order = {order}
tau = 0.05
[envelope]
x1 = [-5.0, 5.0]
x2 = [-5.0, 5.0]
x3 = [-5.0, 5.0]
[commands]
shaping_tau = 0.5
[commands.a]
steps = [[1.0, 0.5]]
[commands.b]
steps = [[10.0, -0.3]]
[uncertainty]
Lambda = [[0.8, 0.0], [0.0, 0.9]]
"""


def _plant(order: int):
    return actuated_plant(AP, BP, CP, CPZ, order=order, tau=0.5, omega_n=3.0, zeta=0.7,
                          state_names=["x1", "x2", "x3"], output_names=["r1", "r2"],
                          tracked_names=["a", "b"], input_names=["u1", "u2"],
                          name=f"my aircraft, actuator order {order}")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """PLANT.json files and their scenarios (true actuators: a 20 rad/s lag in front of the
    actuator-free plant; the plants with actuators are simulated as they are)."""
    d = tmp_path_factory.mktemp("my_aircraft")
    out = {}
    for order in (0, 1, 2):
        (d / f"P{order}.json").write_text(json.dumps(_plant(order).to_dict()))
        (d / f"S{order}.toml").write_text(SCENARIO.format(file=f"P{order}.json",
                                                          order=1 if order == 0 else 0))
        out[order] = d
    return d


def _vfa(*args, cwd):
    exe = Path(sys.executable).with_name("vfa")
    cmd = [str(exe), *args] if exe.exists() else [sys.executable, "-m", "vfa.sim.cli", *args]
    env = {k: v for k, v in os.environ.items() if k != "VFA_DEBUG"}
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600, env=env)


def test_readme_walk_plant_design_simulate_c(files):
    """PLANT.json -> `vfa design` -> scenario -> `vfa sim --design --backend compiled` ->
    `vfa codegen --design`: five steps (two are files the user writes), every one checked."""
    d = files
    r = _vfa("design", "rd1", "--plant", "P0.json", "--out", "D.json", cwd=d)
    assert r.returncode == 0, r.stderr
    r = _vfa("sim", "S0.toml", "--controller", "rd1", "--design", "D.json", "--backend",
             "compiled", "--out", "run", cwd=d)
    assert r.returncode == 0, r.stderr
    m = json.loads((d / "run" / "metrics.json").read_text())
    assert not m["diverged"] and m["meta"]["design"] == "D.json"
    tr = np.load(d / "run" / "trajectory.npz")
    z, zc = tr["z"], tr["z_cmd"]
    assert abs(z[-1, 0] - zc[-1, 0]) < 0.1 * 0.5 and abs(z[-1, 1] - zc[-1, 1]) < 0.1 * 0.3
    r = _vfa("codegen", "--design", "D.json", "--out", "c", cwd=d)
    assert r.returncode == 0, r.stderr
    header = next((d / "c").glob("rd1-*/src/vfa_rd1.h")).read_text()
    for name in ("r1, r2, a, b", "u1, u2"):
        assert name in header
    libs = list((d / "c").glob("rd1-*/lib/libvfa_rd1.a"))
    assert libs and json.loads(next((d / "c").glob("rd1-*/manifest.json")).read_text())[
        "hygiene"] == "clean"


def test_edited_design_record_is_refused(files):
    d = files
    assert _vfa("design", "rd1", "--plant", "P0.json", "--out", "D2.json", cwd=d).returncode == 0
    doc = json.loads((d / "D2.json").read_text())
    doc["K"][0][0] *= 10.0
    (d / "D3.json").write_text(json.dumps(doc))
    r = _vfa("sim", "S0.toml", "--controller", "rd1", "--design", "D3.json", "--out", "bad",
             cwd=d)
    assert r.returncode == 2 and "content hash mismatch" in r.stderr
    assert not (d / "bad").exists()


@pytest.mark.parametrize("order", [0, 1, 2])
def test_every_kind_runs_on_both_backends(files, order):
    """baseline, rd1 (order 0), rd2 (order 1), rd3 (order 2) on the user plant with the
    scenario's defaults (the thesis' Gamma = 0.01 I, 20 % / 10 % loss of effectiveness):
    stable loops that track, the compiled record equals the Python one to 1e-9 relative per
    array (measured: bit-identical here), and the NumPy oracle law in the oracle loop agrees
    to 1e-9 as well. (rd3 with Gamma = 0.1 I and tuner mu = 0, without uncertainty, leaves
    the envelope of this plant within 120 s: the issue-13 finding that the rd3 adaptive loop
    needs Theorem 6.2's normalisation.)"""
    from oracles.factory import make_oracle
    from oracles.loop import oracle_simulate
    from vfa.sim.loop.controllers import build_controller, build_design, law_options
    from vfa.sim.loop.plant import build_plant
    from vfa.sim.loop.simulate import simulate
    from vfa.sim.scenarios.scenario import load_scenario

    sc = load_scenario(files / f"S{order}.toml")
    plant = build_plant(sc)
    for kind in KIND_OF_ORDER[order]:
        design = build_design(sc, kind)
        law = build_controller(sc, kind, design=design)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rp = simulate(sc, law, plant=plant)
            rc = simulate(sc, law, plant=plant, backend="compiled",
                          build_dir=files / "build")
            ro = oracle_simulate(sc, make_oracle(kind, design, **law_options(sc, kind)),
                                 plant=plant)
        assert not rp.diverged and not rc.diverged and not ro.diverged, rp.reason
        err = np.abs(rp.z[-1] - rp.z_cmd[-1])
        assert np.all(err < [0.05, 0.03]), (kind, err)
        for other in (rc, ro):
            for name in ("x", "u", "y", "z", "params", "delta_rate"):
                a, b = getattr(rp, name), getattr(other, name)
                assert a.shape == b.shape, (kind, name)
                if a.size:
                    rel = np.abs(a - b).max() / max(np.abs(a).max(), 1e-300)
                    assert rel <= 1e-9, (kind, name, rel)
