"""Actuators of a scenario: nothing silent, limits in each input's units (issue 24, 3.2, 3.6).

* a linear plant without an ``[actuators]`` table has no actuator in front (its file is the
  whole plant), and ``metrics.json`` records the actuators that were simulated;
* ``max_deflection``/``max_rate`` are in the inputs' own units; the ``_deg`` forms only where
  every input is an angle in rad (the VFA, a linear plant's ``angle_inputs``).
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.actuators import actuator_model
from vfa.sim.scenarios.disturbances import disturbances_from_spec
from vfa.sim.scenarios.scenario import (
    NoiseSpec,
    ScenarioError,
    SineSpec,
    load_scenario,
    parse_scenario,
)

SCENARIOS = Path(str(resources.files("vfa.sim") / "scenarios"))


def _fig45(actuators=None, t_final=14.0, **plant):
    """fig4-5a (linear (4.43) plant) with its ``[actuators]`` table replaced (None: absent)."""
    data = tomllib.loads((SCENARIOS / "fig4-5a.toml").read_text())
    data.pop("actuators")
    if actuators is not None:
        data["actuators"] = actuators
    data["plant"].update(plant)
    data["t_final"] = t_final
    return parse_scenario(data, base_dir=SCENARIOS)


def test_linear_plant_without_actuator_table_has_no_actuator():
    sc = _fig45()
    assert sc.actuators.order == 0
    plant = build_plant(sc)
    assert plant.model.actuator.n_states == 0
    explicit = _fig45({"order": 0})
    law = build_controller(sc, "baseline")
    a, b = simulate(sc, law), simulate(explicit, law)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y)
    # with the former default (1 s lag) the response is another one
    lag = simulate(_fig45({"order": 1, "tau": 1.0}), build_controller(sc, "baseline"))
    assert np.abs(lag.y - a.y).max() > 1e-3


def test_metrics_record_the_simulated_actuators():
    sc = _fig45(t_final=1.0)
    met = compute_metrics(simulate(sc, build_controller(sc, "baseline")))
    assert met["actuators"] == {"order": 0, "kind": "none", "params": {}, "limits": {}}
    vfa = load_scenario("fig5-1b").replace(t_final=0.5)
    met = compute_metrics(simulate(vfa, build_controller(vfa, "baseline")))
    assert met["actuators"] == {"order": 1, "kind": "first", "params": {"tau": 2.0},
                                "limits": {}}


def test_vfa_without_actuator_table_gets_the_stated_nominal_actuator():
    sc = parse_scenario({"name": "v", "t_final": 1.0, "plant": {"kind": "nonlinear"},
                         "commands": {"eta_deg": {"initial": 10.0}, "az": {}}})
    assert (sc.actuators.order, sc.actuators.tau) == (1, 1.0)


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.toml")), ids=lambda p: p.stem)
def test_shipped_scenarios_state_their_actuators(path):
    assert "actuators" in tomllib.loads(path.read_text()), path.name


def test_deg_limits_refused_for_inputs_that_are_not_angles():
    with pytest.raises(ScenarioError, match=r"max_deflection_deg: input\(s\) \['delta_e'\] .* "
                                            r"not angles in rad; give the limit as "
                                            r"\[actuators\]\.max_deflection"):
        _fig45({"order": 1, "tau": 0.1, "max_deflection_deg": 10.0}, angle_inputs=[])
    with pytest.raises(ScenarioError, match="max_rate_deg_s"):
        _fig45({"order": 1, "tau": 0.1, "max_rate_deg_s": 10.0}, angle_inputs=[])
    with pytest.raises(ScenarioError, match="both max_deflection and max_deflection_deg"):
        _fig45({"order": 1, "tau": 0.1, "max_deflection": 0.1, "max_deflection_deg": 5.0})
    with pytest.raises(ScenarioError, match="angle_inputs: 'nope' is not a plant input"):
        _fig45(angle_inputs=["nope"])


def test_plain_limits_are_in_the_inputs_units():
    sc = _fig45({"order": 1, "tau": 0.1, "max_deflection": 0.002, "max_rate": 0.05},
                angle_inputs=[], t_final=12.0)
    act = actuator_model(sc.actuators, 1)
    assert (act.max_deflection, act.max_rate) == (0.002, 0.05)
    res = simulate(sc, build_controller(sc, "baseline"))
    met = compute_metrics(res)
    # the A_z step at 10 s saturates the elevator at 0.002 (plant units), not 0.002 deg
    assert 0.0019 < met["max_input_deflection"]["delta_e"] <= 0.002 + 1e-12
    assert met["max_input_rate"]["delta_e"] <= 0.05 + 1e-12
    assert met["max_surface_deflection_deg"] == {}    # not an angle: no deg figure
    # the same input declared an angle: the deg limit is that value in rad
    deg = _fig45({"order": 1, "tau": 0.1, "max_deflection_deg": 10.0})
    assert actuator_model(deg.actuators, 1).max_deflection == math.radians(10.0)


def test_deg_metrics_only_for_angle_inputs():
    sc = load_scenario("fig5-1b").replace(t_final=0.5)
    met = compute_metrics(simulate(sc, build_controller(sc, "baseline")))
    for name, v in met["max_input_deflection"].items():
        assert met["max_surface_deflection_deg"][name] == pytest.approx(math.degrees(v),
                                                                        rel=1e-15)


def test_deg_noise_scales_only_angle_inputs():
    d = disturbances_from_spec(NoiseSpec(input_std=1.0, unit="deg"), SineSpec(), (), 2,
                               (False,), (), input_is_angle=(True, False))
    assert d.input_std.tolist() == [math.radians(1.0), 1.0]
