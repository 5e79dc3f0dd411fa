"""No silently ignored options (issue 12, item 6): every registered design refuses a
parameter it does not use - misspelt, or another design's - naming the parameter, the
design and what the design accepts; the parameter sets the repository passes (tables,
CLI) are still accepted."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import vfa.controller.design.designs as designs
from vfa.controller.cli import PARAM_NAMES, run_design
from vfa.controller.design.designs import DESIGN_PARAMS, DESIGNS, accepted_params, signature_params
from vfa.controller.design.lqr import design_lqr
from vfa.controller.design.obltr import design_obltr
from vfa.controller.design.rd2 import design_rd2
from vfa.controller.design.rd3 import design_rd3
from vfa.controller.design.rd_general import RD_PARAMS, design_rd
from vfa.controller.design.spr import design_spr
from vfa.controller.errors import DesignError
from vfa.controller.plants.thesis_plants import thesis_plant_4_43
from vfa.controller.plants.vfa_plant import (
    corrected_5_31,
    corrected_6_89,
    thesis_2_12,
    vfa_design_plant,
)
from vfa.controller.tables import TABLE_DESIGNS, TABLE_PARAMS, design_point, table_params

#: every registered design -> (how to call it, its name in the messages)
CALLS = {name: ({"r": 3} if name == "rd" else {}, "rd (r=3)" if name == "rd" else name)
         for name in DESIGNS}

#: a parameter of another design, per design, and who uses it (as the message says)
FOREIGN = {
    "lqr": ("eps", "it is a parameter of rd1, rd2, rd3, rd4-rd9"),
    "rd1": ("v", "it is an obltr parameter"),
    "obltr": ("rho", "it is an rd1 parameter"),
    "rd2": ("gamma", "it is an rd3 parameter"),
    "rd3": ("rho", "it is an rd1 parameter"),
    "rd": ("Qv0", "it is an obltr parameter"),
}


def _refusal(name, **params):
    kw, label = CALLS[name]
    with pytest.raises(DesignError) as ei:
        DESIGNS[name](thesis_plant_4_43(), **kw, **params)   # refused before any computation
    msg = str(ei.value)
    assert msg.startswith(f"design {label} does not use parameter ")
    accepted = accepted_params(name, kw.get("r"))
    assert msg.endswith(f"; {label} accepts: {', '.join(accepted)}")
    return msg


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_misspelt_parameter_is_refused_and_named(name):
    msg = _refusal(name, epss=10.0)
    assert "'epss' (no design has it" in msg
    if "eps" in accepted_params(name, CALLS[name][0].get("r")):
        assert "did you mean 'eps'?" in msg


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_parameter_of_another_design_is_refused_and_named(name):
    param, why = FOREIGN.get(name, ("Lambda_max", "it is a parameter of rd1, rd2, rd3"))
    msg = _refusal(name, **{param: 1.0})
    assert f"{param!r} ({why})" in msg


def test_issue_examples():
    with pytest.raises(DesignError, match=r"design rd1 does not use parameter 'rhoo' \(no design "
                       r"has it; did you mean 'rho'\?\); rd1 accepts: Q, R, eps, rho, "):
        DESIGNS["rd1"](thesis_plant_4_43(), rhoo=99)
    with pytest.raises(DesignError, match=r"^design rd3 does not use parameter 'rho' \(it is an "
                       r"rd1 parameter\); rd3 accepts: a, Lambda_max, Psi_max, gamma, mu_xi, "
                       r"mu_nu, Q, R, eps, "):
        DESIGNS["rd3"](corrected_6_89(), rho=5.0)
    # rd2 used to drop gamma / mu_xi / mu_nu silently; several parameters in one message
    with pytest.raises(DesignError, match=r"parameters 'gamma' \(it is an rd3 parameter\), "
                       r"'mu_xi' \(it is an rd3 parameter\);"):
        DESIGNS["rd2"](corrected_5_31(), gamma=1.0, mu_xi=2.0)
    # a fixed-r design refuses r; the design functions themselves refuse as well
    with pytest.raises(DesignError, match=r"design rd4 does not use parameter 'r' \(it is an rd "
                       "parameter\\)"):
        DESIGNS["rd4"](thesis_plant_4_43(), r=4)
    P = thesis_plant_4_43()
    for func, label in ((design_lqr, "lqr"), (design_spr, "rd1"), (design_obltr, "obltr"),
                        (design_rd2, "rd2"), (design_rd3, "rd3")):
        with pytest.raises(DesignError, match=f"^design {label} does not use parameter 'x'"):
            func(P, x=1)
    with pytest.raises(DesignError, match=r"^design design_rd \(r=5\) does not use parameter "
                       r"'Psi_max' \(it is a parameter of rd1, rd2, rd3\)"):
        design_rd(P, 5, Psi_max=30.0)
    with pytest.raises(DesignError, match=r"design rd \(r=4\) does not use parameter 'gamma'"):
        DESIGNS["rd"](P, r=4, gamma=1.0)
    assert not hasattr(designs, "IGNORED_PARAMS")


def test_accepted_parameters_are_the_signatures():
    assert DESIGN_PARAMS["lqr"] == signature_params(design_lqr) == ("Q", "R", "margins")
    assert DESIGN_PARAMS["rd1"] == signature_params(design_spr)
    assert DESIGN_PARAMS["obltr"] == signature_params(design_obltr)
    assert set(RD_PARAMS) == set(signature_params(design_rd)) - {"r", "eps_bound_fn", "name"}
    for name, func in (("rd2", design_rd2), ("rd3", design_rd3)):
        assert set(DESIGN_PARAMS[name]) == set(signature_params(func)) | set(RD_PARAMS)
    for r in range(4, 10):
        assert DESIGN_PARAMS[f"rd{r}"] == RD_PARAMS
        assert accepted_params("rd", r) == ("r", *RD_PARAMS)
    assert accepted_params("rd", 3) == ("r", *DESIGN_PARAMS["rd3"])
    assert accepted_params("rd", 1) == ("r", *DESIGN_PARAMS["rd1"])


def test_every_cli_parameter_is_used_by_some_design():
    used = set().union(*(set(p) for p in DESIGN_PARAMS.values() if p))
    assert set(PARAM_NAMES) <= used, set(PARAM_NAMES) - used
    with pytest.raises(DesignError, match=r"design rd2 does not use parameter 'rho' \(it is an "
                       r"rd1 parameter\)"):
        run_design("rd2", corrected_5_31(), {"rho": 5.0})


def _table_plant(name):
    return {"rd1": vfa_design_plant(*thesis_2_12(), V0=30.0), "rd2": corrected_5_31(),
            "rd3": corrected_6_89()}[name]


@pytest.mark.parametrize("name", TABLE_DESIGNS)
def test_table_parameters_are_accepted(name):
    P = _table_plant(name)
    params = table_params(name, P)
    assert set(params) <= set(accepted_params(name)), set(params) - set(accepted_params(name))
    assert set(TABLE_PARAMS[name]) - {"bryson_max"} <= set(accepted_params(name))
    d = DESIGNS[name](P, **params)
    assert d.spr.certified


def test_design_point_on_a_trim_point():
    """The tables' own call path (``design_point``: table parameters per design)."""
    A6, B6 = thesis_2_12()
    B5 = np.zeros((6, 5))
    B5[:, 2:4] = B6
    pt = {"A6": A6, "B6": B5, "x0": [30.0, 0, 0, 0, 0, 0, 0], "eta0_deg": 10.0,
          "etadot0_deg_s": 0.0}
    recs = design_point(pt)
    assert set(recs) == set(TABLE_DESIGNS) and all(r.spr.certified for r in recs.values())
    with pytest.raises(DesignError, match="design rd2 does not use parameter 'rho'"):
        design_point(pt, ("rd2",), params={"rd2": {"rho": 5.0}})


def test_cli_refuses_an_unused_parameter(tmp_path):
    pj = tmp_path / "plant.json"
    pj.write_text(json.dumps(corrected_5_31().to_dict()))
    out = tmp_path / "out.json"
    exe = Path(sys.executable).with_name("vfa")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "vfa.sim.cli"]
    env = {k: v for k, v in os.environ.items() if k != "VFA_DEBUG"}
    res = subprocess.run([*cmd, "design", "rd2", "--plant", str(pj), "--param", "rho=5",
                          "--out", str(out)], cwd=tmp_path, capture_output=True, text=True,
                         timeout=120, env=env)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "design rd2 does not use parameter 'rho'" in lines[0], res.stderr
    assert not out.exists()
