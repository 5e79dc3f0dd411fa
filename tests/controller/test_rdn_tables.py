"""Gain tables on a small trim grid, scheduling, and the integrator-count README table."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from vfa.controller.schedule import GainTable, load_tables
from vfa.controller.tables import build_tables, content_hash

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def small_grid(tmp_path_factory):
    import vfa.model as model
    from vfa.model.grid import write_trim_grid

    m = model.build_model("thesis")
    g = model.trim_grid(m, eta0_deg=[10.0, 11.0, 12.0], etadot0_deg_s=[0.0, 0.2])
    path = tmp_path_factory.mktemp("grid") / "trim_grid.json"
    write_trim_grid(path, m, g)
    return path


@pytest.fixture(scope="module")
def tables(small_grid):
    return build_tables(json.loads(small_grid.read_text()))


def test_every_table_design_is_certified(tables):
    assert len(tables["points"]) == 6
    for pt in tables["points"]:
        assert set(pt["designs"]) == {"rd1", "rd2", "rd3"}
        for name, d in pt["designs"].items():
            assert d["spr"]["certified"], (name, pt["eta0_deg"], pt["etadot0_deg_s"])
            assert d["spr"]["lyap_max_eig"] < 0 and d["spr"]["kyp_residual"] < 1e-8
            for k in ("K", "S", "Rinv", "L", "P", "Bbar1", "B_s1", "plant"):
                assert k in d
        assert "margins" in pt["designs"]["rd1"] and "classical_margins" in pt["designs"]["rd1"]
        n = {k: np.array(v["plant"]["A"]).shape[0] for k, v in pt["designs"].items()}
        assert n == {"rd1": 8, "rd2": 10, "rd3": 12}
    assert tables["meta"]["content_hash"] == content_hash(tables["points"])


def test_all_75_default_grid_designs_are_certified(tmp_path):
    """Issue acceptance: 25 default grid points x rd1/rd2/rd3, every certificate verified."""
    import vfa.model as model
    from vfa.model.grid import write_trim_grid

    m = model.build_model("thesis")
    path = write_trim_grid(tmp_path / "trim_grid.json", m, model.trim_grid(m))
    tab = build_tables(json.loads(path.read_text()))
    flags = [(pt["eta0_deg"], pt["etadot0_deg_s"], name, d["spr"]["certified"])
             for pt in tab["points"] for name, d in pt["designs"].items()]
    assert len(flags) == 75
    assert all(ok for *_, ok in flags), [f for f in flags if not f[-1]]


def test_schedule_interpolates_and_clamps(tables):
    tab = GainTable.from_dict(tables)
    sch = tab.schedule("rd3")
    assert np.allclose(sch.eta_deg, [10.0, 11.0, 12.0])
    pts = sorted((p for p in tables["points"] if abs(p["etadot0_deg_s"]) < 1e-9),
                 key=lambda p: p["eta0_deg"])
    L = [np.array(p["designs"]["rd3"]["L"]) for p in pts]
    assert np.allclose(sch.at(11.0)["L"], L[1])
    assert np.allclose(sch.at(10.25)["L"], 0.75 * L[0] + 0.25 * L[1])
    assert np.allclose(sch.at(9.0)["L"], L[0]) and np.allclose(sch.at(30.0)["L"], L[2])
    # gains vary smoothly with eta (consistent pseudo-input signs across the grid)
    for name in ("rd2", "rd3"):
        S = tab.schedule(name).numeric["S"]
        rel = np.linalg.norm(np.diff(S, axis=0), axis=(1, 2)) / np.linalg.norm(S[0])
        assert np.all(rel < 0.5)
    with pytest.raises(ValueError):
        tab.schedule("rd3", etadot0_deg_s=0.1)


def _vfa(*args, cwd):
    exe = Path(sys.executable).with_name("vfa")
    cmd = [str(exe), *args] if exe.exists() else [sys.executable, "-m", "vfa.sim.cli", *args]
    env = {k: v for k, v in os.environ.items() if k != "VFA_DEBUG"}
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300, env=env)


def test_cli_tables(tmp_path, small_grid):
    res = _vfa("tables", "--grid", str(small_grid), "--out", str(tmp_path / "o"),
               "--designs", "rd2,rd3", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stderr.count("[tables]") == 6
    tab = load_tables(tmp_path / "o" / "tables.json")
    assert tab.designs == ("rd2", "rd3")
    assert tab.meta["content_hash"].startswith("sha256:")
    # a broken grid: refused, one line, no output
    bad = tmp_path / "bad.json"
    doc = json.loads(small_grid.read_text())
    doc["points"][0]["B6"] = np.zeros((6, 5)).tolist()       # no control authority
    doc["meta"]["content_hash"] = content_hash(doc["points"])  # a consistent file
    bad.write_text(json.dumps(doc))
    res = _vfa("tables", "--grid", str(bad), "--out", str(tmp_path / "b"), cwd=tmp_path)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) <= 2
    assert "error:" in res.stderr.strip().splitlines()[-1]
    assert "content hash" not in res.stderr  # refused by the design, not by the loader
    assert not (tmp_path / "b" / "tables.json").exists()


def test_integrator_table_in_readme():
    from vfa.controller.analysis.integrators import equation_counts, markdown_table
    from vfa.controller.design.designs import DESIGNS
    from vfa.controller.design.rd2 import design_rd2
    from vfa.controller.design.rd3 import design_rd3
    from vfa.controller.plants.vfa_plant import (
        corrected_5_31,
        corrected_6_89,
        thesis_2_12,
        vfa_design_plant,
    )

    r1 = DESIGNS["rd1"](vfa_design_plant(*thesis_2_12(), V0=30.0))
    md = markdown_table({"baseline": r1, "rd1": r1, "rd2": design_rd2(corrected_5_31()),
                         "rd3": design_rd3(corrected_6_89())})
    readme = (ROOT / "controller" / "README.md").read_text()
    assert md.strip() in readme
    # the two Table 6.1 columns that follow a formula: baseline = n, rd1 = n + m n_p + m^2
    # (6-state row of Table 6.1: 6 and 18 with m = d = 2, n_p = n - d = 4)
    assert equation_counts("baseline", 6, 2, 3, 2, 4)["total"] == 6
    assert equation_counts("rd1", 6, 2, 3, 2, 4)["total"] == 18
    assert equation_counts("rd1", 122, 2, 14, 2, 120)["total"] == 122 + 2 * 120 + 4  # != 366
