"""Bad plants are refused with the violated assumption named (API and CLI)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from vfa.controller.design.rd2 import design_rd2
from vfa.controller.design.rd3 import design_rd3
from vfa.controller.design.rd_general import design_rd
from vfa.controller.design.system_invariants import transmission_zeros
from vfa.controller.errors import AssumptionError
from vfa.controller.plants.plant import Plant
from vfa.controller.plants.vfa_plant import corrected_5_31, corrected_6_89


def rank_deficient(P: Plant) -> Plant:
    """Both inputs through the same path: rank(C A^(r-1) B) = 1 < m = 2."""
    B = np.column_stack([P.B[:, 0], 2.0 * P.B[:, 0]])
    return Plant(A=P.A, B=B, C=P.C)


def unstable_zero_plant(r: int) -> Plant:
    """Non-square (m = 1, p = 2) plant of relative degree ``r`` whose input passes through
    (s - 1)/(s + 2) first: a transmission zero at +1 shared by all outputs."""
    n = 1 + r + 2
    A = np.zeros((n, n))
    A[0, 0] = -2.0                        # x0' = -2 x0 + u ; v = -3 x0 + u = (s-1)/(s+2) u
    A[1, 0] = -3.0                        # x1' = v
    for i in range(1, r):
        A[i + 1, i] = 1.0                 # x_(i+1)' = x_i
    A[r + 1, r] = 1.0                     # two extra lags driven by x_r
    A[r + 1, r + 1] = -1.0
    A[r + 2, r + 1] = 1.0
    A[r + 2, r + 2] = -3.0
    A[1:r + 1, 1:r + 1] -= 0.5 * np.eye(r)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    B[1, 0] = 1.0
    C = np.zeros((2, n))
    C[0, r] = 1.0
    C[1, r + 2] = 1.0
    C[1, r] = 0.5
    return Plant(A=A, B=B, C=C)


@pytest.mark.parametrize("r,design,label", [(2, design_rd2, "5.3"), (3, design_rd3, "6.3")])
def test_rank_deficient_markov_parameter(r, design, label):
    P = corrected_5_31() if r == 2 else corrected_6_89()
    with pytest.raises(AssumptionError) as ei:
        design(rank_deficient(P))
    assert ei.value.assumption == label
    assert "rank(CA" in str(ei.value)


@pytest.mark.parametrize("r,label", [(2, "5.2"), (3, "6.2"), (4, "7.2")])
def test_unstable_transmission_zero(r, label):
    P = unstable_zero_plant(r)
    z = transmission_zeros(P.A, P.B, P.C)
    assert np.any(np.isclose(z, 1.0))
    with pytest.raises(AssumptionError) as ei:
        design_rd(P, r)
    assert ei.value.assumption == label
    assert "unstable transmission zero" in str(ei.value)


def test_wrong_relative_degree_vfa():
    with pytest.raises(AssumptionError, match="Assumption 5.3"):
        design_rd2(corrected_6_89())
    with pytest.raises(AssumptionError, match="Assumption 6.3"):
        design_rd3(corrected_5_31())


def _vfa(*args, cwd):
    exe = Path(sys.executable).with_name("vfa")
    cmd = [str(exe), *args] if exe.exists() else [sys.executable, "-m", "vfa.sim.cli", *args]
    env = {k: v for k, v in os.environ.items() if k != "VFA_DEBUG"}
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=120, env=env)


@pytest.mark.parametrize("method,params,plant,label", [
    ("rd2", [], "rd3_plant", "5.3"),
    ("rd3", [], "rank_deficient", "6.3"),
    ("rd", ["--param", "r=4"], "unstable_zero", "7.2"),
])
def test_cli_refuses_bad_plants(tmp_path, method, params, plant, label):
    P = {"rd3_plant": corrected_6_89(), "rank_deficient": rank_deficient(corrected_6_89()),
         "unstable_zero": unstable_zero_plant(4)}[plant]
    pj = tmp_path / "plant.json"
    pj.write_text(json.dumps(P.to_dict()))
    out = tmp_path / "out.json"
    res = _vfa("design", method, "--plant", str(pj), *params, "--out", str(out), cwd=tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and f"Assumption {label} violated" in lines[0]
    assert "Traceback" not in res.stderr
    assert not out.exists() and not any(p.name.startswith(".out.json") for p in tmp_path.iterdir())


def test_cli_design_writes_out_json(tmp_path):
    pj = tmp_path / "plant.json"
    pj.write_text(json.dumps(corrected_5_31().to_dict()))
    out = tmp_path / "out.json"
    res = _vfa("design", "rd2", "--plant", str(pj), "--param", "a=0.2", "--param", "Q=1",
               "--out", str(out), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    d = json.loads(out.read_text())
    for k in ("K", "S", "Rinv", "L", "P", "Bbar1", "B_s1", "plant", "spr", "meta"):
        assert k in d
    assert d["spr"]["certified"] and d["spr"]["lyap_max_eig"] < 0
    assert d["meta"]["content_hash"].startswith("sha256:")
    assert np.array(d["L"]).shape == (10, 3)
