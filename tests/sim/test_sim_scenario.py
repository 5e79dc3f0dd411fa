"""Scenario files: shipped cases load, schema violations give clear errors, a linear plant's
file is found relative to its scenario, ``[design.<kind>]`` tables reach the designs."""

from __future__ import annotations

import shutil
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from vfa.sim.scenarios.scenario import ScenarioError, load_scenario, parse_scenario, scenario_names

REQUIRED = ["fig4-5a", "fig4-5b", "fig4-5c", "fig5-1a", "fig5-1b", "fig5-1c", "fig6-1a",
            "fig6-1b", "fig6-1c", "fig6-6"]
PLANT_4_43 = Path(str(resources.files("vfa.controller") / "plant_data" / "thesis_4_43.json"))


def _base(**over):
    """A linear-plant scenario dict on the shipped (4.43) PLANT.json (absolute path)."""
    d = {"name": "x", "t_final": 10.0, "plant": {"kind": "linear", "file": str(PLANT_4_43)},
         "commands": {"Az": {"steps": [[1.0, 1.0]]}}}
    d.update(over)
    return d


def _vfa(**over):
    d = {"name": "v", "t_final": 10.0, "plant": {"kind": "nonlinear"},
         "commands": {"eta_deg": {"initial": 10.0}, "az": {"steps": [[1.0, 0.5]]}}}
    d.update(over)
    return d


def test_all_thesis_scenarios_ship_and_load():
    assert set(REQUIRED) <= set(scenario_names())
    for name in REQUIRED:
        sc = load_scenario(name)
        assert sc.name == name
        assert sc.seed == 1


def test_thesis_scenario_contents():
    b = load_scenario("fig5-1b")
    assert (b.actuators.order, b.actuators.tau) == (1, 2.0)
    assert b.uncertainty.Lambda is None and b.uncertainty.Theta is None  # issue 13, decision 1
    assert load_scenario("fig5-1b-injected").uncertainty.Lambda == ((0.91, 0.53), (0.52, 0.79))
    assert b.t_final == 2990.0                               # sim/scenarios/profile_rule.py
    assert b.tracked == ("eta_deg", "az")
    c = load_scenario("fig6-1c")
    assert (c.actuators.order, c.actuators.omega_n, c.actuators.zeta) == (2, 0.5, 2.0)
    a = load_scenario("fig4-5b")
    assert a.uncertainty.Lambda == ((0.1,),) and a.uncertainty.Theta[0][0] == -31.94
    assert a.uncertainty.states == ("alpha", "q", "eta", "eta_dot")
    etas = [v for _, v in b.commands.channel("eta_deg").steps]
    assert min(etas) >= 10.0 and max(etas) <= 12.0
    assert load_scenario("fig6-6").sine.amplitude == 0.2


def test_chapter_4_scenarios_use_the_shipped_plant_file():
    for name in ("fig4-5a", "fig4-5b", "fig4-5c"):
        sc = load_scenario(name)
        assert sc.plant.kind == "linear"
        assert Path(sc.plant.file) == PLANT_4_43.resolve() and Path(sc.plant.file).is_absolute()
        assert sc.tracked == ("Az",)
        assert sc.plant.angle_outputs == ("q",)
        assert sc.plant.offsets == pytest.approx({"alpha": np.radians(8.4426),
                                                  "eta": np.radians(10.0)})
        assert dict(sc.envelope) == {"alpha_deg": (-30.0, 30.0), "q": (-1.0, 1.0, "rad/s"),
                                     "eta_deg": (-45.0, 45.0)}
        assert sc.design_params["rd1"] == {"Q": [1.0, 1.0, 0.01, 0.01, 0.01], "R": 10.0,
                                           "eps": 10.0, "rho": 5.0, "shift": 0.2, "QI": 80.0}


def test_load_by_path(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\nt_final = 5.0\n[plant]\nkind = "nonlinear"\n'
                 '[commands.eta_deg]\ninitial = 10.0\n[commands.az]\nsteps = [[1.0, 0.5]]\n')
    assert load_scenario(f).name == "mine"
    assert load_scenario(str(f)).t_final == 5.0


def test_plant_file_is_relative_to_the_scenario_file(tmp_path, monkeypatch):
    (tmp_path / "data").mkdir()
    (tmp_path / "cases").mkdir()
    shutil.copy(PLANT_4_43, tmp_path / "data" / "p443.json")
    f = tmp_path / "cases" / "lin.toml"
    f.write_text('name = "lin"\nt_final = 5.0\n[plant]\nkind = "linear"\n'
                 'file = "../data/p443.json"\n[commands.Az]\nsteps = [[1.0, 0.5]]\n')
    elsewhere = tmp_path / "cases" / "deeper"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # "../data/p443.json" does not exist from here
    sc = load_scenario(f)
    assert sc.plant.file == str((tmp_path / "data" / "p443.json").resolve())
    assert sc.tracked == ("Az",)
    # parse_scenario: relative to base_dir, default the current directory
    data = {"name": "d", "t_final": 5.0, "plant": {"kind": "linear", "file": "p443.json"},
            "commands": {"Az": {}}}
    assert parse_scenario(data, base_dir=tmp_path / "data").plant.file == sc.plant.file
    with pytest.raises(ScenarioError, match=r"\[plant\].file: plant file .*p443.json does "
                                            "not exist"):
        parse_scenario(data)
    monkeypatch.chdir(tmp_path / "data")
    assert parse_scenario(data).plant.file == sc.plant.file


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (_base(bogus=1), "unknown key"),
        (_base(t_final="ten"), "t_final must be"),
        (_base(plant={"kind": "quantum"}), "kind must be one of"),
        (_base(plant={"kind": "linear-4.44"}),
         r"kind must be one of \('nonlinear', 'linear', 'random'\)"),
        (_base(commands={}), r"\[commands.Az\] is required"),
        (_base(commands={"Az": {"steps": [[1.0]]}}), r"steps entries must be \[time, value\]"),
        (_base(commands={"Az": {"steps": [[5.0, 1.0], [1.0, 0.0]]}}), "sorted"),
        (_base(actuators={"order": 4}), r"order must be one of \(0, 1, 2, 3\), got 4"),
        (_base(actuators={"order": 3, "tau": 0.0}), r"\[actuators\].tau must be > 0"),
        (_base(actuators={"order": 1, "tau": 0.0}), r"\[actuators\].tau must be > 0"),
        (_base(uncertainty={"Theta": [[1.0, 2.0]]}), "Theta must be 1 x 4"),
        (_base(uncertainty={"Lambda": [[1.0, 0.0]]}), r"Lambda must be 1 x 1, got \(1, 2\)"),
        (_base(dt=0.01, log_dt=0.015), "multiple of"),
        (_base(commands={"Az": {"steps": []}, "az": {"steps": []}}),
         r"\[commands\] has unknown channel 'az'; the plant tracks \['Az'\]"),
        (_base(commands={"az": {"steps": []}}), r"\[commands.Az\] is required \(tracked "
                                                r"outputs \['Az'\]\)"),
        (_vfa(commands={"eta_deg": {}, "az": {}, "Az": {}}),
         r"unknown channel 'Az'; the plant tracks \['eta_deg', 'az'\]"),
        (_base(plant={"kind": "linear"}), r"a linear plant needs \[plant\].file"),
        (_vfa(plant={"kind": "nonlinear", "file": "p.json"}), "are for linear plants"),
        (_vfa(envelope={"q": [-1.0, 1.0]}), "are for linear plants"),
        (_base(envelope={"q": [1.0, -1.0]}),
         r"\[envelope\].q must be \[lo, hi\] or \[lo, hi, \"unit\"\] with lo < hi"),
        (_base(plant={"kind": "linear", "file": str(PLANT_4_43), "offsets": {"nope": 1.0}}),
         r"\[plant\].offsets: 'nope' is not a simulated plant state"),
        (_base(plant={"kind": "linear", "file": str(PLANT_4_43), "offsets": {"q": "x"}}),
         r"\[plant\].offsets.q must be a number"),
        (_base(plant={"kind": "linear", "file": str(PLANT_4_43), "angle_outputs": ["eta"]}),
         r"\[plant\].angle_outputs: 'eta' is not a measured output"),
        (_base(gusts=[{"channel": "w_g", "duration": 1.0}]), "gusts need the nonlinear plant"),
        (_base(design={"lqr": {"R": 1.0}}),
         r"\[design\] has unknown key\(s\) \['lqr'\]; allowed: \['baseline', 'rd1', 'rd2', "
         r"'rd3', 'rd4', 'rd5'\]"),
        (_base(design={"rd1": 3.0}), r"\[design\].rd1 must be a table, got float 3.0"),
    ],
)
def test_schema_errors_are_clear(data, match):
    with pytest.raises(ScenarioError, match=match):
        parse_scenario(data)


def test_design_tables_reach_the_design():
    """``[design.rd1]`` parameters are the rd1 design's; the design refuses an unknown one,
    naming it."""
    from vfa.sim.loop.controllers import build_design

    sc = load_scenario("fig4-5a")
    d10 = build_design(sc, "rd1")
    table = dict(sc.design_params["rd1"], R=20.0)
    d20 = build_design(sc.replace(design=(("rd1", tuple(table.items())),)), "rd1")
    assert not np.allclose(d10.K, d20.K)
    assert np.array_equal(build_design(sc, "rd1").K, d10.K)
    bad = sc.replace(design=(("rd1", (("bogus", 1.0),)),))
    with pytest.raises(ValueError, match="does not use parameter 'bogus'"):
        build_design(bad, "rd1")
    # the baseline of a linear plant is the rd1 design's observer-based controller
    assert np.array_equal(build_design(sc, "baseline").K, d10.K)


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(ScenarioError, match="unknown scenario"):
        load_scenario("no-such-case")
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(ScenarioError, match="invalid TOML"):
        load_scenario(bad)
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    with pytest.raises(ScenarioError, match=r"\[plant\].file: .*broken.json: not a readable "
                                            "PLANT.json"):
        parse_scenario(_base(plant={"kind": "linear", "file": str(broken)}))


def test_replace_revalidates():
    sc = load_scenario("fig4-5a")
    assert sc.replace(t_final=3.0).t_final == 3.0
    with pytest.raises(ScenarioError):
        sc.replace(t_final=-1.0)
