"""The f16 campaign (issue 28): effectiveness loss x CG shift on a Dask LocalCluster of
worker processes, a cheap version of the shipped spec: records, report, resume."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("jsbsim")
pytest.importorskip("distributed")

from vfa.model.provenance import content_hash  # noqa: E402
from vfa.sim.jsbsim.campaign import (  # noqa: E402
    CAMPAIGNS,
    load_campaign_spec,
    main,
    run_campaign,
    run_id,
)

SPEC = """[campaign]
name = "ci-f16"
scenario = "jsbsim-f16-pitch"
controllers = ["baseline", "clairvoyant"]
backend = "python"
workers = 2
scales = [1.0, 0.5]
cg_percent_mac = [0.0, 4.0]
t_final = 4.0
"""


def _result(row: dict) -> dict:
    """A record's row without its CPU time (a measurement)."""
    return {k: v for k, v in row.items() if k != "cpu_time_s"}


def test_f16_campaign_records_report_and_resume(tmp_path):
    (tmp_path / "ci.toml").write_text(SPEC)
    spec = load_campaign_spec(tmp_path / "ci.toml")
    out = tmp_path / "out"
    first = run_campaign(spec, out, build_dir=tmp_path / "build")
    assert first["ran"] == 8 and first["kept"] == 0
    records = sorted((out / "runs").glob("*.json"))
    assert len(records) == 8
    doc = json.loads((out / "campaign.json").read_text())
    assert doc["meta"]["content_hash"] == content_hash(doc["rows"])
    assert (out / "campaign.png").is_file()
    table = (out / "campaign.md").read_text().splitlines()
    assert len(table) == 2 + 4 and table[0].endswith("| baseline | clairvoyant |")
    by = {r["run"]: r for r in doc["rows"]}
    assert all(not r["diverged"] for r in by.values())
    # the clairvoyant at the nominal sample is the baseline (its true plant is the nominal)
    nom_b, nom_c = by[run_id(1.0, 0.0, "baseline")], by[run_id(1.0, 0.0, "clairvoyant")]
    assert nom_b["iae"] == nom_c["iae"] and nom_b["max_elevator_deg"] == \
        nom_c["max_elevator_deg"]
    # the samples are different runs: half the elevator effectiveness doubles its use
    lossy = by[run_id(0.5, 0.0, "baseline")]
    assert lossy["max_elevator_deg"] > 1.5 * nom_b["max_elevator_deg"]
    # resume: a lost record is redone, the others are kept untouched
    lost = out / "runs" / f"{run_id(0.5, 4.0, 'baseline')}.json"
    before = {p.name: p.stat().st_mtime_ns for p in records if p != lost}
    old = json.loads(lost.read_text())["row"]
    lost.unlink()
    again = run_campaign(spec, out, workers=1, build_dir=tmp_path / "build")
    assert again["ran"] == 1 and again["kept"] == 7
    assert _result(json.loads(lost.read_text())["row"]) == _result(old)  # deterministic
    assert {p.name: p.stat().st_mtime_ns for p in records if p != lost} == before
    rows = json.loads((out / "campaign.json").read_text())["rows"]
    assert [_result(r) for r in rows] == [_result(r) for r in doc["rows"]]


def test_campaign_spec_shipped_and_bad_specs_refused(tmp_path, capsys):
    shipped = load_campaign_spec(CAMPAIGNS / "f16-effectiveness-cg.toml")
    assert shipped.controllers == ("baseline", "rd1", "clairvoyant")
    assert len(shipped.scales) * len(shipped.cg_percent_mac) == 25
    for bad, words in (("gust = 1\n", "unknown"), ("", None)):
        text = SPEC + bad if words else SPEC.replace("scales = [1.0, 0.5]", "scales = [1.5]")
        (tmp_path / "b.toml").write_text(text)
        with pytest.raises(ValueError, match=words or "scales"):
            load_campaign_spec(tmp_path / "b.toml")
    rc = main([str(tmp_path / "b.toml"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and not (tmp_path / "o").exists()
