"""The shipped ``vfa-rd4`` scenario (nonlinear VFA, third-order actuators, relative degree 4)
with the general law ``rd4`` on both backends: the compiled record equals the Python one to
1e-9 on a stable window of the loop.

The window: the scenario with its commands moved to start at 5 s (``conftest.vfa_rd4``) and
40 s long. The full run leaves the envelope 60 s after the first dihedral step
(sim/NOTES.md "Relative degree 4 on the VFA"), so 35 s after the step the loop is still inside it
and every
signal and parameter moves; nothing special to r = 4 is used (the scenario's own design,
schedule and options, as ``vfa sim vfa-rd4 --controller rd4``).
"""

from __future__ import annotations

import warnings

import numpy as np
from oracles.compare import assert_records_agree, rel
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.simulate import simulate

TOL = 1e-9


def test_vfa_rd4_compiled_equals_python(vfa_rd4, build_dir):
    """Both records stay inside the envelope to 40 s and agree to 1e-9 relative per array
    and per end state; the parameter changes agree to 1e-9 relative to their own size; the
    loop is not at rest (the dihedral moves toward the 11 deg command, the parameters
    adapt)."""
    sc, plant = vfa_rd4
    sc = sc.replace(t_final=40.0)
    assert sc.actuators.order == 3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        law = build_controller(sc, "rd4")
        rp = simulate(sc, law, plant=plant)
        rc = simulate(sc, law, plant=plant, backend="compiled", build_dir=build_dir)
    assert law.name.startswith("rd4")
    assert_records_agree(rp, rc, TOL, ends=("xc0", "x_final", "xc_final"))
    assert rp.t[-1] == sc.t_final
    dp, dc = rp.params - rp.params[0], rc.params - rc.params[0]
    assert np.abs(dp).max() > 1e-4
    assert rel(dp, dc) <= TOL, rel(dp, dc)
    assert rp.z[-1, 0] - rp.z[0, 0] > np.radians(0.2)   # eta (rad) moves up (0.44 deg at 40 s)


def test_vfa_rd4_design_and_codegen_cli(tmp_path):
    """``vfa design rd4 --plant P4.json`` (the (2.12) plant with third-order actuators) then
    ``vfa codegen --design D.json --out DIR`` without ``--controller``: the record's own kind
    (an ``RdDesign`` names it ``name``, not ``kind``) gives a clean controller-only rd4
    library that computes the record's law."""
    import json

    from vfa.codegen import toolchain
    from vfa.codegen.wrapper import CompiledController
    from vfa.controller.design.designs import load_design
    from vfa.controller.plants.vfa_plant import thesis_2_12, vfa_design_plant
    from vfa.controller.runtime import make_controller
    from vfa.sim.cli import main

    plant = tmp_path / "P4.json"
    plant.write_text(json.dumps(vfa_design_plant(*thesis_2_12(), V0=30.0,
                                                 actuator="third").to_dict()))
    design = tmp_path / "D.json"
    assert main(["design", "rd4", "--plant", str(plant), "--param", "a=0.5",
                 "--param", "output_scaling=rows", "--param", "eps_rule=min_certified",
                 "--out", str(design), "--quiet"]) == 0
    out = tmp_path / "lib"
    assert main(["codegen", "--design", str(design), "--out", str(out)]) == 0
    (directory,) = out.glob("rd4-*")
    man = json.loads((directory / "manifest.json").read_text())
    assert man["controller_prefix"] == "vfa_rd4" and man["hygiene"] == "clean"
    assert toolchain.hygiene_violations(directory / "lib" / man["shared"]) == []
    law = make_controller("rd4", load_design(design))
    ctrl = CompiledController(directory / "lib" / man["shared"], man["controller_prefix"],
                              h=1e-4)
    rng = np.random.default_rng(3)
    xc = law.xc0 + 0.01 * rng.standard_normal(law.n_xc)
    y, z = 0.01 * rng.standard_normal(3), 0.01 * rng.standard_normal(2)
    xd, u = ctrl.rhs(xc, y, z, [0.17])
    u_ref, xd_ref = law.evaluate(xc, y, z, 0.17)
    assert np.allclose(xd, xd_ref, rtol=1e-12, atol=1e-15)
    assert np.allclose(u, u_ref, rtol=1e-12, atol=1e-15)


def test_vfa_rd4_full_run_leaves_the_envelope_after_the_first_dihedral_step(build_dir):
    """The shipped run ``vfa sim vfa-rd4 --controller rd4 --backend compiled`` (same library
    as above: the commands are run inputs): the pitch rate leaves the envelope at 299.9 s,
    60 s after the 11 deg command; 10 s before that the parameters are within 0.004 of
    nominal (the frozen loop is the baseline, which succeeds): the adaptive loop's instability
    at the commanded equilibrium (gamma = 10, mu = 0; sim/NOTES.md "Relative degree 4 on the VFA",
    tests/controller/test_rdn_actuator3.py). ~10 s once the library is built."""
    from vfa.sim.scenarios.scenario import load_scenario

    sc = load_scenario("vfa-rd4")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = simulate(sc, build_controller(sc, "rd4"), backend="compiled", build_dir=build_dir)
    assert res.diverged and res.reason.startswith("|q| = 1.0")
    assert 299.8 < res.t_end < 300.0
    early = res.t <= res.t_end - 10.0
    assert np.abs(res.params[early] - res.params[0]).max() < 0.005
    assert np.abs(res.params - res.params[0]).max() > 1.0           # then they run away
