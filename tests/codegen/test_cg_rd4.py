"""rd4 (the general law (7.8)-(7.17), ``controller/runtime/rdr.py``) on both backends: the
compiled record equals the Python one to 1e-9 on a stable adaptive loop.

The loop: the family plant of ``controller/plants/plant_families.py`` with third-order actuators
(seed 2, relative degree 4, written as a PLANT.json), its ``rd4`` design (``design_rd``
defaults), a command step, output noise 0.01 (so that ``e_y`` and the parameters move with
``Lambda* = 1``) and ``gamma = 0.001``, tuner ``mu = 0``.

Why so gentle (measured while writing this test, ``tests/controller/test_rt_rdr.py``): the
design's observer-based baseline has almost no gain margin on this plant (``Lambda* = 0.95``
or ``1.05`` already makes it unstable, +0.60 / +1.35 1/s), and with ``mu = 0`` the adaptive
loop at its ideal equilibrium is unstable from ``gamma ~ 0.1`` (the tuner's lag); with
``gamma = 0.01`` the run stays in the envelope but drifts (``z = -4.5`` at 20 s for a 0.5
command).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
from oracles.compare import rel as _rel
from vfa.controller.plants.plant_families import actuated_family
from vfa.sim.loop.controllers import build_controller, build_design
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario

SCENARIO = """name = "family-rd4"
t_final = 20.0
seed = 3
[plant]
kind = "linear"
file = "P4.json"
[actuators]
order = 0
[envelope]
x0 = [-20.0, 20.0]
x1 = [-20.0, 20.0]
[commands]
shaping_tau = 0.5
[commands.z0]
steps = [[1.0, 0.5]]
[uncertainty]
Lambda = [[1.0]]
[noise]
output_std = 0.01
unit = "rad"
"""
TOL = 1e-9


def test_rd4_compiled_equals_python_on_a_stable_adaptive_loop(tmp_path):
    """Both records stay in the envelope and agree to 1e-9 relative per array, the parameter
    *changes* (``params - params[0]``, ~2e-5: the loop is gentle) to 1e-9 relative to their
    own size, and the command is tracked to 0.1 (noise 0.01)."""
    (tmp_path / "P4.json").write_text(json.dumps(actuated_family(3, seed=2).to_dict()))
    (tmp_path / "S4.toml").write_text(SCENARIO)
    sc = load_scenario(tmp_path / "S4.toml")
    plant = build_plant(sc)
    law = build_controller(sc, "rd4", design=build_design(sc, "rd4"), gamma=0.001)
    assert law.name == "rd4" and dict(law.options)["mu_xi"] == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rp = simulate(sc, law, plant=plant)
        rc = simulate(sc, law, plant=plant, backend="compiled", build_dir=tmp_path / "build")
    assert not rp.diverged and not rc.diverged, (rp.reason, rc.reason)
    assert rp.t[-1] == rc.t[-1] == sc.t_final
    for name in ("x", "u", "y", "z", "params", "delta_rate"):
        a, b = getattr(rp, name), getattr(rc, name)
        assert a.shape == b.shape, name
        if a.size:
            assert np.all(np.isfinite(a)), name
            assert _rel(a, b) <= TOL, (name, _rel(a, b))
    for name in ("x_final", "xc_final"):
        assert _rel(getattr(rp, name), getattr(rc, name)) <= TOL, name
    dp, dc = rp.params - rp.params[0], rc.params - rc.params[0]
    assert np.abs(dp).max() > 1e-6                   # the parameters do adapt
    assert _rel(dp, dc) <= TOL, _rel(dp, dc)
    assert abs(rp.z[-1, 0] - 0.5) < 0.1
