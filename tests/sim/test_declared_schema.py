"""Declared file schemas (scenario files, campaign specs): one-line errors with the dotted
path of the bad key, unknown keys refused with the allowed ones and the closest, strict
types, and the ``--schema`` JSON schema covering every key the shipped files use."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from importlib import resources
from pathlib import Path

import pytest
from vfa.sim.campaign.errors import CampaignSpecError
from vfa.sim.campaign.spec import parse_spec
from vfa.sim.scenarios.scenario import ScenarioError, parse_scenario, scenario_json_schema

SIM = Path(str(resources.files("vfa.sim")))


def _vfa(**over):
    d = {"name": "v", "t_final": 10.0, "plant": {"kind": "nonlinear"},
         "commands": {"eta_deg": {"initial": 10.0}, "az": {"steps": [[1.0, 0.5]]}}}
    d.update(over)
    return d


def _camp(**over):
    d = {"scenario": "fig6-1b", "controllers": ["rd1"], "runs": 2, "seed": 0}
    d.update(over)
    return {"campaign": d}


@pytest.mark.parametrize(("data", "message"), [
    (_vfa(plant={"knd": "nonlinear"}),
     "scenario <dict>: [plant] has unknown key(s) ['knd']; allowed: ['angle_inputs', "
     "'angle_outputs', 'az_output', 'eta0_deg', 'etadot0_deg_s', 'file', 'input_delay', "
     "'inputs', 'kind', "
     "'offsets', 'outputs', 'seed', 'states', 'surfaces', 'variant'] (did you mean 'kind'?)"),
    (_vfa(plant={"kind": "nonlinear", "eta0_deg": "x"}),
     "scenario <dict>: [plant].eta0_deg must be a number, got str 'x'"),
    (_vfa(seed=True), "scenario <dict>: seed must be an integer, got bool True"),
    (_vfa(gusts=[{"channel": "w_g"}, {"duration": "1"}]),
     "scenario <dict>: [gusts][1].duration must be a number, got str '1'"),
    (_vfa(commands={"eta_deg": {}, "az": {"step": [[1.0, 0.5]]}}),
     "scenario <dict>: [commands.az] has unknown key(s) ['step']; allowed: ['initial', "
     "'steps'] (did you mean 'steps'?)"),
    (_vfa(sensors={"order": 1, "outputs": ["q", 3]}),
     "scenario <dict>: [sensors].outputs[1] must be a string, got int 3"),
    (_vfa(uncertainty={"Lambda": [[1.0, 0.0], [0.0]]}),
     "scenario <dict>: [uncertainty].Lambda must be a rectangular matrix of numbers, got "
     "[[1.0, 0.0], [0.0]]"),
    ({"name": "v", "t_final": 1.0, "plant": {}},
     "scenario <dict>: required key 'commands' is missing"),
    (_vfa(plant={"kind": "nonlinear"}, noise={"unit": "deg"}, sine={"amplitud": 1.0},
          t_final="1"),
     "scenario <dict>: [sine] has unknown key(s) ['amplitud']; allowed: ['amplitude', "
     "'frequency_rad_s', 'inputs', 'outputs', 'unit'] (did you mean 'amplitude'?); t_final "
     "must be a number, got str '1'"),
])
def test_scenario_schema_errors_name_the_dotted_key(data, message):
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(data)
    assert str(exc.value) == message


@pytest.mark.parametrize(("data", "needle"), [
    (_camp(runs="2"), "t.toml: campaign.runs must be an integer, got str '2'"),
    (_camp(wrokers=2), "campaign has unknown key(s) ['wrokers']"),
    ({**_camp(), "paramters": {}}, "(did you mean 'parameters'?)"),
    ({**_camp(), "test_faults": {"raise": [1, "2"]}},
     "test_faults.raise[1] must be an integer, got str '2'"),
    ({**_camp(), "regions": {"r": {"bounds": {"x": [0, 1]}, "thesis": {"rd1": 1}}}},
     "regions.r.thesis.rd1 must be true or false, got int 1"),
    (_camp(controllers=3), "campaign.controllers must be a controller name or a list of them"),
    ({"parameters": {}}, "t.toml: campaign is required"),
])
def test_campaign_schema_errors_name_the_dotted_key(data, needle):
    with pytest.raises(CampaignSpecError) as exc:
        parse_spec(data, source="t.toml")
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def _keys(table: dict, schema: dict, defs: dict, where: str) -> list[str]:
    """Keys of ``table`` the JSON schema (of that table) does not declare."""
    if "$ref" in schema:
        schema = defs[schema["$ref"].split("/")[-1]]
    props, extra = schema.get("properties", {}), schema.get("additionalProperties", True)
    missing = []
    for k, v in table.items():
        sub = props.get(k, extra if isinstance(extra, dict) else None)
        if sub is None and extra is not True:
            missing.append(f"{where}.{k}")
        elif isinstance(v, dict) and isinstance(sub, dict):
            missing += _keys(v, sub, defs, f"{where}.{k}")
        elif isinstance(v, list) and v and isinstance(v[0], dict) and isinstance(sub, dict):
            missing += _keys(v[0], sub.get("items", {}), defs, f"{where}.{k}[0]")
    return missing


def test_the_json_schemas_declare_every_key_of_the_shipped_files():
    scen = scenario_json_schema()
    assert scen["additionalProperties"] is False
    for path in sorted((SIM / "scenarios").glob("*.toml")):
        assert _keys(tomllib.loads(path.read_text()), scen, scen["$defs"], path.name) == []
    out = subprocess.run([sys.executable, "-m", "vfa.sim.cli", "campaign", "--schema"],
                         capture_output=True, text=True, check=True).stdout
    camp = json.loads(out)
    for path in sorted((SIM / "campaigns").glob("*.toml")):
        assert _keys(tomllib.loads(path.read_text()), camp, camp["$defs"], path.name) == []
    # the defaults of the records are in the schema (one definition: the dataclasses)
    act = scen["$defs"]["ActuatorsTable"]["properties"]
    assert (act["order"]["default"], act["order"]["enum"]) == (1, [0, 1, 2, 3])


def test_vfa_scenario_checks_a_file_and_prints_the_schema(tmp_path, capsys):
    from vfa.sim.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["scenario", "--schema"])
    assert exc.value.code == 0
    assert json.loads(capsys.readouterr().out)["required"] == ["name", "t_final", "plant",
                                                               "commands"]
    assert main(["scenario", "fig5-1b"]) == 0
    assert json.loads(capsys.readouterr().out)["plant"]["kind"] == "nonlinear"
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "b"\nt_final = 1.0\n[plant]\nkind = "nonlinear"\n'
                   '[commands.az]\nsteps = [[1.0]]\n[commands.eta_deg]\n')
    assert main(["scenario", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"vfa scenario: error: scenario {bad}: [commands.az].steps entries must be "
                   "[time, value], got [1.0]")


def test_pydantic_is_loaded_only_when_a_file_is_parsed():
    """Importing the scenario records, ``Scenario.replace`` and the campaign CLI's parser
    (``vfa campaign --help``) do not import pydantic (~0.13 s CPU); parsing a file does."""
    code = ("import sys; from vfa.sim.scenarios.scenario import Scenario; "
            "import vfa.sim.campaign.cli;"
            "import vfa.sim.scenario_cli; print('pydantic' in sys.modules);"
            "from vfa.sim.scenarios.scenario import load_scenario; sc = load_scenario('fig5-1b');"
            "print('pydantic' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "True"]


@pytest.mark.parametrize("name", ["scenarios.declared_schema", "scenarios.scenario_schema",
                                  "scenarios.scenario_constants", "scenarios.schema_option",
                                  "scenario_cli"])
def test_schema_module_docstring_examples(name):
    import doctest
    import importlib

    mod = importlib.import_module(f"vfa.sim.{name}")
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0 and res.failed == 0
