"""Certified vs usable (issue 24, 3.3 and 3.4): ``vfa design`` prints both, warns below the
floor, picks usable defaults on plants of the class (r = 1..4) or refuses with what to
change, and refuses an uncertified design unless ``--allow-uncertified``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from vfa.controller.analysis.loop_gain import observer_loop
from vfa.controller.analysis.margins import input_loop_margins
from vfa.controller.design.designs import DESIGNS
from vfa.controller.design.usable import FLOOR, assess
from vfa.controller.design.usable_defaults import usable_design, with_lqr_weight
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant_families import actuated_family, relative_degree
from vfa.controller.plants.thesis_plants import thesis_plant_4_44
from vfa.model.integrate import rk4_stability_limit
from vfa.sim.cli import main

CH4_EPS9 = ["Q=1,1,0.01,0.01,0.01", "R=10", "eps=9", "shift=0.2", "pshift=0", "QI=80",
            "rho=5"]


def _design_args(plant_json, out, method, params):
    args = ["design", method, "--plant", str(plant_json), "--out", str(out)]
    for p in params:
        args += ["--param", p]
    return args


def _write_plant(tmp_path, P):
    pj = tmp_path / "P.json"
    pj.write_text(json.dumps(P.to_dict()))
    return pj


def test_uncertified_design_exits_2_and_writes_nothing(tmp_path, capsys):
    pj = _write_plant(tmp_path, thesis_plant_4_44())
    out = tmp_path / "D.json"
    assert main(_design_args(pj, out, "rd1", CH4_EPS9)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "NOT certified" in err[0] and "lambda_max = 0.4484" in err[0]
    assert "--allow-uncertified" in err[0]
    assert not out.exists() and list(tmp_path.iterdir()) == [pj]


def test_allow_uncertified_is_recorded(tmp_path, capsys):
    pj = _write_plant(tmp_path, thesis_plant_4_44())
    out = tmp_path / "D.json"
    assert main([*_design_args(pj, out, "rd1", CH4_EPS9), "--allow-uncertified"]) == 0
    meta = json.loads(out.read_text())["meta"]
    assert meta["config"]["allow_uncertified"] is True
    assert meta["usable"]["certified"] is False and meta["usable"]["usable"] is False
    cap = capsys.readouterr()
    assert "rd1 design: NOT certified" in cap.out and "usable: NO" in cap.out
    assert "warning: design below the usable floor" in cap.err


def _check_floor_independently(rec):
    """The floor re-measured from the record's gains, not from the assessment."""
    P = rec.plant
    L = getattr(rec, "L_rho", None)
    L = rec.L if L is None else L
    mg = input_loop_margins(observer_loop(P.A, P.B, P.C, rec.K, L))
    eig = np.concatenate([np.linalg.eigvals(P.A - P.B @ rec.K), np.linalg.eigvals(P.A - L @ P.C)])
    assert np.max(eig.real) < 0
    assert mg.gm_db[0] <= -FLOOR.disk_gm_db and mg.gm_db[1] >= FLOOR.disk_gm_db
    assert mg.pm_deg >= FLOOR.disk_pm_deg
    c = mg.classical
    assert c.gm_db[0] <= -FLOOR.gm_db and c.gm_db[1] >= FLOOR.gm_db and c.pm_deg >= FLOOR.pm_deg
    assert rk4_stability_limit(eig) >= FLOOR.dt_min


@pytest.mark.parametrize("r,seed", [(1, 0), (1, 1), (1, 4), (2, 1), (2, 3), (3, 0), (3, 2),
                                    (3, 4), (4, 3)])
def test_defaults_are_usable_on_the_class(r, seed):
    P = actuated_family(r - 1, seed=seed)
    assert relative_degree(P) == r
    res = usable_design(f"rd{r}", P, {})
    assert res.usability.usable and res.record.spr.certified
    _check_floor_independently(res.record)
    # the rule only sets what the user did not give, and records it
    assert set(res.chosen) <= {"R", "a", "eps_rule"}


def test_thesis_defaults_certified_but_not_usable_the_rule_fixes_it():
    P = actuated_family(2, seed=0)
    thesis = assess(DESIGNS["rd3"](P))           # a = 1, Q = R = I
    assert thesis.certified and not thesis.usable
    assert thesis.gm_db[1] < 2.0 and thesis.pm_deg < 10.0
    assert usable_design("rd3", P, {}).usability.usable


@pytest.mark.parametrize("r,seed", [(1, 3)])
def test_refused_when_no_candidate_is_usable(r, seed):
    with pytest.raises(DesignError) as ei:
        usable_design(f"rd{r}", actuated_family(r - 1, seed=seed), {})
    msg = str(ei.value)
    assert "no default candidate meets" in msg and "yourself" in msg
    assert "closest:" in msg


def test_given_parameters_are_kept_and_below_floor_warns(tmp_path, capsys):
    pj = _write_plant(tmp_path, actuated_family(2, seed=0))
    out = tmp_path / "D.json"
    assert main(_design_args(pj, out, "rd3", ["a=1", "R=1"])) == 0
    cap = capsys.readouterr()
    assert "rd3 design: certified" in cap.out and "usable: NO" in cap.out
    assert "warning: design below the usable floor" in cap.err
    doc = json.loads(out.read_text())
    assert doc["params"]["a"] == [1.0, 2.0, 1.0] and "defaults" not in doc["meta"]


def test_cli_default_design_prints_certified_and_usable(tmp_path, capsys):
    pj = _write_plant(tmp_path, actuated_family(2, seed=0))
    out = tmp_path / "D.json"
    assert main(_design_args(pj, out, "rd3", [])) == 0
    cap = capsys.readouterr()
    assert "rd3 design: certified" in cap.out and "usable: yes" in cap.out
    assert "defaults chosen for a usable design" in cap.out and cap.err == ""
    meta = json.loads(out.read_text())["meta"]
    assert meta["usable"]["usable"] is True and meta["defaults"]["chosen"]


def test_search_reuses_the_observer_bit_for_bit():
    """The search designs the observer once per filter and changes only K across R:
    the record equals the one designed directly with that R."""
    P = actuated_family(3, seed=0)
    reused = with_lqr_weight(DESIGNS["rd4"](P, a=0.2), 10.0)
    direct = DESIGNS["rd4"](P, a=0.2, R=10.0)
    assert np.array_equal(reused.K, direct.K) and reused.to_dict() == direct.to_dict()
    # this is the design the rule picks on this plant (R = 10, a = 0.2; controller/README)
    _check_floor_independently(direct)
