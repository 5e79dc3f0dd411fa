"""The shipped ``vfa-rd4-sensor`` scenario (second-order actuators + a first-order sensor lag
on ``q``, ``A_z``) on both backends: the compiled record equals the Python one to 1e-9 on a
40 s window after an early dihedral step, for the adaptive rd3 law (the rd4 law refuses the
plant, sim/NOTES.md "Second-order actuators with a first-order sensor lag") and the baseline. The
sensor states are plant-side states
of the one CasADi plant Function: nothing in the generated C is special to the sensor.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from oracles.compare import assert_records_agree, rel
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario

from .conftest import early_commands

TOL = 1e-9


@pytest.mark.parametrize("kind", ["rd3", "baseline"])
def test_vfa_rd4_sensor_compiled_equals_python(kind, build_dir):
    sc = early_commands(load_scenario("vfa-rd4-sensor")).replace(t_final=40.0)
    plant = build_plant(sc)
    assert sc.sensors.order == 1 and plant.state_names[-2:] == ("q_s", "Az_s")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        law = build_controller(sc, kind)
        rp = simulate(sc, law, plant=plant)
        rc = simulate(sc, law, plant=plant, backend="compiled", build_dir=build_dir)
    assert_records_agree(rp, rc, TOL)
    assert rp.t[-1] == sc.t_final
    iq, iqs = plant.state_names.index("q"), plant.state_names.index("q_s")
    lag = np.abs(rp.x[:, iqs] - (rp.x[:, iq] - plant.x0[iq])).max()
    assert lag > 1e-7                                  # the law sees the lagged q, not q
    assert np.allclose(rp.y[:, 0], rp.x[:, iqs], rtol=0, atol=1e-15)
    assert rp.z[-1, 0] - rp.z[0, 0] > np.radians(0.2)  # eta moves toward the 11 deg command
    if kind == "rd3":
        dp, dc = rp.params - rp.params[0], rc.params - rc.params[0]
        assert np.abs(dp).max() > 1e-6
        assert rel(dp, dc) <= TOL, rel(dp, dc)
