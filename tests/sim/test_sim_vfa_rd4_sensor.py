"""The shipped scenario ``vfa-rd4-sensor``: the nonlinear VFA with the second-order actuators
(6.45) of fig6-1a and a first-order sensor lag on ``q`` and ``A_z`` (relative degree 4)
under the fig6-1 rules; the ``[sensors]`` option of the scenario schema.

* validation: ``[sensors]`` refuses unknown keys, ``tau <= 0``, unknown orders and outputs,
  more lagged outputs than inputs, linear plants; a scenario without the table has order 0,
  no ``sensors`` entry in its record and no ``sensor`` in its plant structure (unchanged
  codegen key);
* the simulator plant: the sensor states are plant-side states after the actuators with the
  exact Jacobian of :func:`sensor_chain`; the law sees ``q_s``, ``eta``, ``A_z,s``;
  ``u -> (q_s, w_eta, w_Az)`` has relative degree 4;
* designs: the baseline is the rd4 design on the actuator + sensor plant, rd3 is (6.89)
  without the lag, and the rd4 law refuses the plant (Assumption 7.5 structure: ``A^2 B``
  reaches the airframe).

The full 2990 s outcomes are in sim/NOTES.md "Second-order actuators with a first-order sensor
lag", not asserted here.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
from vfa.controller.plants.sensors import sensor_chain
from vfa.sim.analysis.snapshot import plant_linearization
from vfa.sim.loop.controllers import build_controller, build_design, design_for
from vfa.sim.loop.plant import build_plant
from vfa.sim.scenarios.profile_rule import (
    THESIS_SEQUENCE,
    chapter_settling,
    profile_violations,
    schedule_steps,
    segment_length,
)
from vfa.sim.scenarios.scenario import ScenarioError, load_scenario, parse_scenario, scenario_names


def _raw(**sensors):
    return {"name": "x", "t_final": 5.0, "plant": {"kind": "nonlinear"},
            "actuators": {"order": 2}, "sensors": sensors,
            "commands": {"az": {"steps": [[1.0, 1.0]]}, "eta_deg": {"initial": 10.0}}}


def test_sensors_table_validation():
    sc = parse_scenario(_raw(order=1, tau=0.2))
    assert (sc.sensors.order, sc.sensors.tau, sc.sensors.outputs) == (1, 0.2, ("q", "Az"))
    assert sc.to_dict()["sensors"] == {"order": 1, "tau": 0.2, "outputs": ["q", "Az"]}
    bad = [({"order": 1, "tau_s": 0.1}, "unknown key"), ({"order": 1, "tau": 0.0}, "tau"),
           ({"order": 1, "tau": -0.1}, "tau"), ({"order": 2}, "order must be one of"),
           ({"order": 1, "outputs": ["q", "alpha"]}, "outputs"),
           ({"order": 1, "outputs": ["q", "eta", "Az"]}, "not controllable"),
           ({"order": 1, "tau": "0.1"}, r"\[sensors\].tau must be a number, got str '0.1'")]
    for table, msg in bad:
        with pytest.raises(ScenarioError, match=msg):
            parse_scenario(_raw(**table))
    lin = load_scenario("fig4-5b")
    with pytest.raises(ScenarioError, match="linear plant"):
        lin.replace(sensors=dataclasses.replace(lin.sensors, order=1))


def test_scenarios_without_sensors_are_unchanged():
    for name in ("fig6-1b", "vfa-rd4", "fig4-5b"):
        sc = load_scenario(name)
        assert sc.sensors.order == 0 and "sensors" not in sc.to_dict()
        pm = build_plant(sc).model
        assert "sensor" not in pm.structure() and "xs" not in pm.state_layout.names
        assert not any(b.startswith("sensor_") for b in pm.param_layout.names)


def test_vfa_rd4_sensor_follows_the_fig6_1_rules():
    sc, ref = load_scenario("vfa-rd4-sensor"), load_scenario("fig6-1a")
    assert "vfa-rd4-sensor" in scenario_names()
    assert sc.plant == ref.plant and sc.actuators == ref.actuators
    assert (sc.sensors.order, sc.sensors.tau, sc.sensors.outputs) == (1, 0.1, ("q", "Az"))
    assert sc.controller == load_scenario("fig6-1b").controller
    assert sc.uncertainty == ref.uncertainty and sc.dt == ref.dt and sc.seed == ref.seed
    ts = chapter_settling(sc)
    assert 76.0 < ts < 76.2                         # rd4 + sensor baseline, eta channel
    seg = segment_length([ts])
    assert seg == 230.0 and profile_violations(sc, ts) == []
    steps, t_final = schedule_steps(THESIS_SEQUENCE, seg)
    assert sc.t_final == t_final == 2990.0
    for ch, want in steps.items():
        assert [list(s) for s in sc.commands.channel(ch).steps] == want
    assert design_for("baseline", 2, "nonlinear", 1) == "rd4"
    assert design_for("baseline", 2, "nonlinear") == "rd3"


def test_vfa_rd4_sensor_plant_has_relative_degree_4():
    """The simulator's linearization: the sensor block is the exact :func:`sensor_chain` of
    the scenario's tau on the true ``q``, ``A_z`` rows; ``q_s`` sees ``u`` through ``A^3 B``,
    ``A_z,s`` through ``A^2 B`` (so ``w_Az`` through ``A^3 B``), rank 2."""
    sc = load_scenario("vfa-rd4-sensor")
    plant = build_plant(sc)
    assert plant.state_names[-2:] == ("q_s", "Az_s") and plant.x0[-2:].tolist() == [0.0, 0.0]
    A, B, C, _ = plant_linearization(plant)
    names = [n for n in plant.state_names if n != "h"]
    i_s = [names.index("q_s"), names.index("Az_s")]
    As, Bs, _ = sensor_chain(2, 1, tau=0.1)
    np.testing.assert_allclose(A[np.ix_(i_s, i_s)], As, rtol=0, atol=1e-12)
    plant0 = build_plant(load_scenario("fig6-1a"))
    A0, B0, C0, _ = plant_linearization(plant0)
    n0 = A0.shape[0]
    np.testing.assert_array_equal(A[:n0, :n0], A0)
    np.testing.assert_array_equal(B[:n0], B0)
    rows = [plant0.y_names.index(y) for y in ("q", "Az")]
    np.testing.assert_allclose(A[i_s, :n0], Bs @ C0[rows], rtol=1e-14, atol=0)
    np.testing.assert_array_equal(C[:, i_s], np.array([[1.0, 0], [0, 0], [0, 1.0]]))
    iq, iaz = plant.y_names.index("q"), plant.y_names.index("Az")
    mk = [C @ np.linalg.matrix_power(A, j) @ B for j in range(4)]
    for j in range(3):
        assert np.abs(mk[j][iq]).max() == 0.0, j
    for j in range(2):
        assert np.abs(mk[j][iaz]).max() == 0.0, j
    assert np.linalg.matrix_rank(np.vstack([mk[3][iq], mk[2][iaz]])) == 2


def test_vfa_rd4_sensor_designs_and_the_rd4_refusal():
    sc = load_scenario("vfa-rd4-sensor").replace(controller=(("gamma", 10.0),))  # fixed gains
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        base, rd3 = build_design(sc, "baseline"), build_design(sc, "rd3")
        assert base.plant.state_names[-4:] == ("q_s", "Az_s", "w_eta", "w_Az")
        assert base.spr.certified and base.name == "rd4"
        assert "q_s" not in rd3.plant.state_names and rd3.plant.n == 12
        with pytest.raises(ValueError, match="Assumption 7.5"):
            build_controller(sc, "rd4")
