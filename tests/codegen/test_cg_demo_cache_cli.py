"""The standalone C demo (``vfa.sim.embedded.c_demo``), the content-hash cache of the libraries
(``vfa.codegen.build``: the key hashes the serialized CasADi Functions) and the ``vfa codegen``
command (``vfa.sim.commands``), with and without ``--design``."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from vfa.codegen import cache, toolchain
from vfa.codegen.build import build_inputs
from vfa.sim.embedded.c_demo import build_c_demo
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.compiled import loop_functions, loop_library
from vfa.sim.loop.simulate import simulate

PLANT_4_43 = Path(__file__).resolve().parents[2] / "controller" / "plant_data" / \
    "thesis_4_43.json"


def _parse(stdout: str) -> dict[str, str]:
    return dict(line.split(" ", 1) for line in stdout.strip().splitlines())


def _key(law, cl=None) -> str:
    """The cache key of the library of ``law`` (+ closed loop ``cl``), without building."""
    return cache.build_key(build_inputs(law, None if cl is None else loop_functions(cl)))


# ------------------------------------------------------------------------------ C demo
@pytest.mark.parametrize("sine", [
    0.0,
    0.05,
], ids=["commands", "commands+sine"])
def test_cg_demo_runs_and_matches_compiled_backend(fig6, controllers, libraries, tmp_path,
                                                   build_dir, sine):
    """controller_demo (plain C, commands and sinusoids evaluated in C) reproduces the
    compiled run of the same library: final state and summary figures to 1e-9 (both evaluate
    the commands and sinusoids with the C library's exp/sin, ``vfa.sim.scenarios.libm``; with
    NumPy's SIMD exp, 1 ulp off at ~5 % of the stage times, the sinusoid-excited loop drew apart to
    3.6e-9 of max |u| within 40 s); noisy scenarios and linear plants are refused."""
    from vfa.sim.scenarios.scenario import NoiseSpec, load_scenario

    sc, plant = fig6
    sc = sc.replace(t_final=40.0, sine=dataclasses.replace(sc.sine, amplitude=sine))
    law = controllers["rd3"]
    exe = build_c_demo(sc, law, tmp_path, build_dir=build_dir)
    assert (tmp_path / "demo" / "demo_scenario.h").is_file()
    out = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60, check=True)
    res = _parse(out.stdout)
    assert res["scenario"] == "fig6-1b" and res["controller"] == "rd3"
    rc = simulate(sc, law, backend="compiled", plant=plant, build_dir=build_dir)
    assert rc.extra["library"] == str(libraries["rd3"].shared)  # the demo's library too
    assert not rc.diverged and int(res["diverged"]) == 0
    assert int(res["steps"]) == rc.n_steps
    assert float(res["t_end"]) == pytest.approx(rc.t_end, rel=1e-12)
    xf = np.array([float(res[f"x_final[{i}]"]) for i in range(plant.n_x)])
    scale = np.abs(rc.x).max()
    assert np.abs(xf - rc.x_final).max() <= 1e-9 * scale
    e = rc.z - rc.z_cmd
    want = {"eta_deg": np.degrees(rc.x_final[plant.index("eta")]),
            "max_abs_error_eta_deg": np.degrees(np.abs(e[:, 0]).max()),
            "rms_error_eta_deg": np.degrees(np.sqrt(np.mean(e[:, 0] ** 2))),
            "max_abs_error_az": np.abs(e[:, 1]).max(),
            "rms_error_az": np.sqrt(np.mean(e[:, 1] ** 2)),
            "max_abs_u_deg": np.degrees(np.abs(rc.u).max())}
    for k, v in want.items():
        assert float(res[k]) == pytest.approx(v, rel=1e-9), k
    with pytest.raises(ValueError, match="noise-free"):
        build_c_demo(sc.replace(noise=NoiseSpec(output_std=0.1)), law, tmp_path,
                     build_dir=build_dir)
    with pytest.raises(ValueError, match="nonlinear plant"):
        build_c_demo(load_scenario("fig4-5b"), law, tmp_path, build_dir=build_dir)


# ------------------------------------------------------------------------------- cache
KEY_IN_NEW_PROCESS = """
import sys, warnings
warnings.simplefilter("ignore")
from vfa.codegen import cache
from vfa.codegen.build import build_inputs
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.compiled import loop_functions
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.scenarios.scenario import load_scenario
sc = load_scenario("fig6-1b")
law = build_controller(sc, sys.argv[1])
print(cache.build_key(build_inputs(law, loop_functions(closed_loop(build_plant(sc).model, law)))))
"""


def test_cg_cache_reuses_an_identical_law(fig6, loops, libraries, build_dir):
    """A law rebuilt from scratch (new Function objects, same definition) hashes to the same
    key and reuses the session's build without recompiling; a new process (law and closed
    loop assembled anew, as in a Dask worker or the next session) computes the same key."""
    import sys

    from vfa.sim.loop.controllers import build_controller

    sc, plant = fig6
    lib = libraries["baseline"]
    assert _key(loops["baseline"].law, loops["baseline"]) == lib.key
    mtime = lib.shared.stat().st_mtime_ns
    law = build_controller(sc, "baseline")
    assert law is not loops["baseline"].law and law.rhs is not loops["baseline"].law.rhs
    assert build_inputs(law, None) == build_inputs(loops["baseline"].law, None)
    again = loop_library(closed_loop(plant.model, law), build_dir)
    assert (again.directory, again.key) == (lib.directory, lib.key)
    assert again.shared.stat().st_mtime_ns == mtime, "a current build was recompiled"
    out = subprocess.run([sys.executable, "-c", KEY_IN_NEW_PROCESS, "baseline"],
                         capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.split() == [lib.key]


def test_cg_cache_key_follows_the_compiled_functions(fig6, controllers, loops, libraries):
    """The key changes with anything compiled into the Functions - a law option, a gain
    (1e-12 relative), the plant structure - and not with the run parameters of one
    structure (actuator constants, Lambda*, Theta*), which the library takes as ``p``."""
    from vfa.controller.runtime import make_controller
    from vfa.sim.loop.controllers import build_controller, build_design
    from vfa.sim.loop.plant import build_plant
    from vfa.sim.scenarios.scenario import load_scenario

    sc, plant = fig6
    for kind in ("baseline", "rd2"):
        assert _key(controllers[kind], loops[kind]) == libraries[kind].key
    # a law option (sigma-modification of rd2) -> another law Function, another key
    rd2 = controllers["rd2"]
    sig = build_controller(sc, "rd2", sigma=1e-3)
    assert build_inputs(sig, None)["law"] != build_inputs(rd2, None)["law"]
    assert _key(sig, closed_loop(plant.model, sig)) != libraries["rd2"].key
    assert _key(sig) != _key(rd2)  # the controller-only library too
    # a gain changed by 1e-12 relative -> another key
    M = build_design(sc, "baseline").reference          # fig6-1b: scheduled gains
    other = make_controller("baseline", dataclasses.replace(M, K=M.K * (1 + 1e-12)))
    assert other.schedule_hash != controllers["baseline"].schedule_hash
    assert _key(other, closed_loop(plant.model, other)) != libraries["baseline"].key
    # the same law on another plant structure (fig5-1b: first-order actuators)
    pm5 = build_plant(load_scenario("fig5-1b")).model
    assert pm5.structure() != plant.model.structure()
    assert _key(rd2, closed_loop(pm5, rd2)) != libraries["rd2"].key
    # ... and other numbers of the same structure: fig6-1c (omega_n, zeta), Lambda*, Theta*
    sc6c = load_scenario("fig6-1c")
    assert sc6c.actuators != sc.actuators
    unc = dataclasses.replace(sc.uncertainty, Lambda=((0.5, 0.0), (0.0, 0.8)), Theta=None)
    for s in (sc6c, sc.replace(uncertainty=unc)):
        p = build_plant(s)
        assert not np.array_equal(p.p, plant.p)  # different run parameters
        law = build_controller(s, "rd2")
        assert _key(law, closed_loop(p.model, law)) == libraries["rd2"].key
    # a controller-only library of the same law is another build
    assert _key(rd2) != libraries["rd2"].key


# --------------------------------------------------------------------------------- CLI
def test_cg_cli_builds_index_and_demo(libraries, tmp_path):
    """``vfa codegen --out DIR`` (scenario fig6-1b, one kind): the library (found current
    in DIR: a copy of the session's build, so it is reused, not recompiled), ``index.json``
    and ``controller_demo``, which runs; an unknown kind exits 2."""
    from vfa.sim.cli import main

    lib = libraries["baseline"]
    out = tmp_path / "cg"
    out.mkdir()
    shutil.copytree(lib.directory, out / lib.directory.name)
    copied = out / lib.directory.name / "lib" / lib.shared.name
    mtime = copied.stat().st_mtime_ns
    rc = main(["codegen", "--out", str(out), "--controllers", "baseline", "--demo",
               "baseline"])
    assert rc == 0
    index = json.loads((out / "index.json").read_text())
    assert set(index["libraries"]) == {"baseline"} and index["scenario"] == "fig6-1b"
    entry = index["libraries"]["baseline"]
    assert entry["key"] == lib.key and entry["shared"] == str(copied)
    assert copied.stat().st_mtime_ns == mtime, "the current build in --out was recompiled"
    assert index["demo"]["kind"] == "baseline"
    assert (out / "controller_demo").exists()
    run = subprocess.run([str(out / "controller_demo")], capture_output=True, text=True,
                         timeout=60, check=True)
    res = _parse(run.stdout)
    assert res["controller"] == "baseline" and "t_end" in res
    assert main(["codegen", "--out", str(out), "--controllers", "nope"]) == 2


@pytest.mark.parametrize("kind", [None, "baseline"])
def test_cg_cli_design_builds_controller_only_library(tmp_path, kind):
    """``vfa design rd1 --plant thesis_4_43.json`` then ``vfa codegen --design D.json
    [--controller KIND] --out DIR``: a controller-only library (no closed-loop unit) whose
    header names the plant's signals, that passes the embedded rules and computes the law of
    the record; a missing record exits 2."""
    from vfa.codegen.wrapper import CompiledController
    from vfa.controller.design.designs import load_design
    from vfa.controller.runtime import make_controller
    from vfa.sim.cli import main
    from vfa.sim.loop.plant import build_plant
    from vfa.sim.scenarios.scenario import load_scenario

    design = tmp_path / "D.json"
    assert main(["design", "rd1", "--plant", str(PLANT_4_43), "--out", str(design)]) == 0
    out = tmp_path / "lib"
    args = ["codegen", "--design", str(design), "--out", str(out)]
    assert main(args + (["--controller", kind] if kind else [])) == 0
    kind = kind or "rd1"
    (directory,) = out.glob(f"{kind}-*")
    man = json.loads((directory / "manifest.json").read_text())
    assert man["controller_prefix"] == f"vfa_{kind}" and "closed_loop_prefix" not in man
    assert not list((directory / "src").glob("vfa_cl_*")), "closed-loop unit in a "\
        "controller-only library"
    law = make_controller(kind, load_design(design))
    assert man["key"] == _key(law)
    # the header names the plant's signals (those of the chapter-4 scenario's plant)
    header = (directory / "src" / f"vfa_{kind}.h").read_text()
    plant = build_plant(load_scenario("fig4-5b"))
    assert (law.y_names, law.z_names, law.u_names) == (plant.y_names, plant.z_names,
                                                       plant.u_names)
    for what, names in (("measurements", law.y_names), ("tracking commands", law.z_names),
                        ("actuator commands", law.u_names)):
        assert f"{what}, in order: {', '.join(names)}" in header, what
    assert f"#define vfa_{kind}_NXC {law.n_xc}" in header
    # the embedded rules
    shared = directory / "lib" / man["shared"]
    static = directory / "lib" / man["static"]
    assert toolchain.hygiene_violations(shared) == []
    assert toolchain.hygiene_violations(static) == []
    assert man["hygiene"] == "clean"
    # and it computes the record's law
    ctrl = CompiledController(shared, man["controller_prefix"], h=1e-4)
    assert np.array_equal(ctrl.xc, law.xc0)
    rng = np.random.default_rng(2)
    xc = law.xc0 + 0.01 * rng.standard_normal(law.n_xc)
    y, z = 0.01 * rng.standard_normal(len(law.y_names)), 0.01 * rng.standard_normal(1)
    xd, u = ctrl.rhs(xc, y, z, [0.17])
    u_ref, xd_ref = law.evaluate(xc, y, z, 0.17)
    assert np.allclose(xd, xd_ref, rtol=1e-12, atol=1e-15) and np.allclose(u, u_ref, rtol=1e-12,
                                                                          atol=1e-15)
    assert main(["codegen", "--design", str(tmp_path / "missing.json"), "--out", str(out)]) == 2
