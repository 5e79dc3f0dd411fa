"""Scenario files: shipped cases load, schema violations give clear errors."""

from __future__ import annotations

import pytest
from vfa.sim.scenario import ScenarioError, load_scenario, parse_scenario, scenario_names

REQUIRED = ["fig4-5a", "fig4-5b", "fig4-5c", "fig5-1a", "fig5-1b", "fig5-1c", "fig6-1a",
            "fig6-1b", "fig6-1c", "fig6-6"]


def _base(**over):
    d = {"name": "x", "t_final": 10.0, "plant": {"kind": "linear-4.44"},
         "commands": {"az": {"steps": [[1.0, 1.0]]}}}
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
    assert b.uncertainty.Lambda == ((0.91, 0.53), (0.52, 0.79))
    assert b.t_final == 600.0
    c = load_scenario("fig6-1c")
    assert (c.actuators.order, c.actuators.omega_n, c.actuators.zeta) == (2, 0.5, 2.0)
    a = load_scenario("fig4-5b")
    assert a.uncertainty.Lambda == ((0.1,),) and a.uncertainty.Theta[0][0] == -31.94
    etas = [v for _, v in b.commands.channel("eta_deg").steps]
    assert min(etas) >= 10.0 and max(etas) <= 12.0
    assert load_scenario("fig6-6").sine.amplitude == 0.2


def test_load_by_path(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\nt_final = 5.0\n[plant]\nkind = "linear-4.44"\n'
                 '[commands.az]\nsteps = [[1.0, 0.5]]\n')
    assert load_scenario(f).name == "mine"
    assert load_scenario(str(f)).t_final == 5.0


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (_base(bogus=1), "unknown key"),
        (_base(t_final="ten"), "t_final must be"),
        (_base(plant={"kind": "quantum"}), "kind must be one of"),
        (_base(commands={}), r"\[commands.az\] is required"),
        (_base(commands={"az": {"steps": [[1.0]]}}), r"steps entries must be \[time, value\]"),
        (_base(commands={"az": {"steps": [[5.0, 1.0], [1.0, 0.0]]}}), "sorted"),
        (_base(actuators={"order": 3}), "order must be 1 or 2"),
        (_base(uncertainty={"Theta": [[1.0, 2.0]]}), "Theta must be 1 x 4"),
        (_base(dt=0.01, log_dt=0.015), "multiple of"),
        (_base(commands={"az": {"steps": []}, "eta_deg": {"steps": []}}), "not tracked"),
    ],
)
def test_schema_errors_are_clear(data, match):
    with pytest.raises(ScenarioError, match=match):
        parse_scenario(data)


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(ScenarioError, match="unknown scenario"):
        load_scenario("no-such-case")
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(ScenarioError, match="invalid TOML"):
        load_scenario(bad)


def test_replace_revalidates():
    sc = load_scenario("fig4-5a")
    assert sc.replace(t_final=3.0).t_final == 3.0
    with pytest.raises(ScenarioError):
        sc.replace(t_final=-1.0)
