"""``vfa analyze design`` on a design whose plant file has only ``A, B, C`` (issue 24, 3.1).

The (4.43) plant written without ``Bz, Cz, Dz`` (the integral-error states already inside
``A``) is accepted by ``vfa design rd1``; its analysis has the margins and the gang of six
(no ``S_o`` on the integral loops: which states are ``w_z`` is not in the file), and a
failing ``vfa analyze design`` writes nothing.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from vfa.controller.analysis.loop_gain import observer_loop
from vfa.controller.analysis.margins import input_loop_margins
from vfa.controller.plants.thesis_plants import thesis_plant_4_43
from vfa.sim.analysis import analyze
from vfa.sim.cli import main

CH4 = ["Q=1,1,0.01,0.01,0.01", "R=10", "eps=10", "shift=0.2", "pshift=0", "QI=80"]


@pytest.fixture(scope="module")
def abc_design(tmp_path_factory):
    root = tmp_path_factory.mktemp("abc")
    d = thesis_plant_4_43().to_dict()
    (root / "P.json").write_text(json.dumps({k: d[k] for k in ("A", "B", "C")}))
    args = ["design", "rd1", "--plant", str(root / "P.json"), "--out", str(root / "D.json")]
    for p in CH4:
        args += ["--param", p]
    assert main(args) == 0
    return root


def test_analyze_design_of_an_abc_only_plant(abc_design, tmp_path):
    out = tmp_path / "an"
    assert main(["analyze", "design", str(abc_design / "D.json"), "--out", str(out)]) == 0
    doc = json.loads((out / "analysis.json").read_text())
    assert doc["figures"] == ["fig4-4_loop_gain.png", "fig4-9_gang_of_six.png",
                              "fig4-2_spr_phase.png", "fig4-8_pole_zero.png"]
    assert all((out / f).stat().st_size > 10_000 for f in doc["figures"])
    # the gang of six is there, without the integral-loop block (no w_z named in the file)
    assert {"Lu", "So", "To", "CSo", "PSi", "Si", "Ti"} <= set(doc["gang_of_six"])
    assert "So_int" not in doc["gang_of_six"]
    # margins are those of the baseline observer loop (C.48) with L_rho
    rec = json.loads((abc_design / "D.json").read_text())
    P = thesis_plant_4_43()
    ref = input_loop_margins(observer_loop(P.A, P.B, P.C, np.array(rec["K"]),
                                           np.array(rec["L_rho"])))
    assert doc["margins"]["gm_db"] == pytest.approx(list(ref.gm_db), rel=1e-9)
    assert doc["margins"]["pm_deg"] == pytest.approx(ref.pm_deg, rel=1e-9)


def test_failed_analyze_design_writes_nothing(abc_design, tmp_path, monkeypatch, capsys):
    def broken(_a):
        raise ValueError("figure failed")

    monkeypatch.setattr(analyze, "gang_of_six_figure", broken)
    out = tmp_path / "an"
    assert main(["analyze", "design", str(abc_design / "D.json"), "--out", str(out)]) == 2
    assert "vfa analyze: error: figure failed" in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())
