"""Every loader of a hashed file verifies its content hash: trim grids (``vfa tables
--grid``), gain tables (``vfa sim --tables``, ``vfa codegen --tables``, the schedule loader)
and design records. An edited file is refused with exit 2, one error line naming the file and
the hash mismatch, and no output."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from vfa.model.provenance import ProvenanceError, content_hash


def _vfa(*args, cwd):
    exe = Path(sys.executable).with_name("vfa")
    cmd = [str(exe), *args] if exe.exists() else [sys.executable, "-m", "vfa.sim.cli", *args]
    env = {k: v for k, v in os.environ.items() if k != "VFA_DEBUG"}
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600, env=env)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A one-point trim grid, its rd2 tables and an rd1 design record, written by vfa."""
    import vfa.model as model
    from vfa.controller.cli import run_design
    from vfa.controller.plants.thesis_plants import thesis_plant_4_43
    from vfa.controller.tables import write_tables
    from vfa.model.grid import write_trim_grid
    from vfa.model.provenance import write_json_atomic

    d = tmp_path_factory.mktemp("hashed")
    m = model.build_model("thesis")
    grid = write_trim_grid(d / "trim_grid.json", m,
                           model.trim_grid(m, eta0_deg=[10.0], etadot0_deg_s=[0.0]))
    tables = write_tables(grid, d, designs=("rd2",), verbose=False)
    design = write_json_atomic(d / "D.json", run_design(
        "rd1", thesis_plant_4_43(), {"Q": [1, 1, .01, .01, .01], "R": 10.0, "eps": 10.0,
                                     "rho": 5.0, "shift": 0.2, "QI": 80.0}))
    return {"grid": grid, "tables": tables, "design": design}


def _edited(src: Path, dst: Path, edit) -> Path:
    doc = json.loads(src.read_text())
    edit(doc)
    dst.write_text(json.dumps(doc))
    return dst


def _times_ten_K(doc):
    K = np.array(doc["points"][0]["designs"]["rd2"]["K"])
    doc["points"][0]["designs"]["rd2"]["K"] = (10.0 * K).tolist()


def test_loaders_accept_vfa_files_and_refuse_edited_ones(files, tmp_path):
    from vfa.controller.design.designs import load_design
    from vfa.controller.schedule import load_tables
    from vfa.model.grid import load_trim_grid

    assert load_trim_grid(files["grid"]).points[0].eta0_deg == 10.0
    assert load_tables(files["tables"]).designs == ("rd2",)
    assert load_design(files["design"]).kind == "rd1"
    g = _edited(files["grid"], tmp_path / "g.json",
                lambda d: d["points"][0]["x0"].__setitem__(0, 31.0))
    t = _edited(files["tables"], tmp_path / "t.json", _times_ten_K)
    k = _edited(files["design"], tmp_path / "d.json",
                lambda d: d.__setitem__("K", (10.0 * np.array(d["K"])).tolist()))
    for loader, path in ((load_trim_grid, g), (load_tables, t), (load_design, k)):
        with pytest.raises(ProvenanceError, match="content hash mismatch"):
            loader(path)
    nohash = _edited(files["tables"], tmp_path / "n.json", lambda d: d["meta"].pop(
        "content_hash"))
    with pytest.raises(ProvenanceError, match="no meta.content_hash"):
        load_tables(nohash)


def test_tables_records_the_verified_grid_hash(files):
    doc = json.loads(files["tables"].read_text())
    grid = json.loads(files["grid"].read_text())
    assert doc["meta"]["grid_content_hash"] == content_hash(grid["points"])


@pytest.mark.parametrize("command", ["tables", "sim", "codegen"])
def test_cli_refuses_edited_input_without_output(files, tmp_path, command):
    """``vfa tables --grid``, ``vfa sim --tables``, ``vfa codegen --tables`` on an edited
    file: exit 2, one line naming the mismatch, nothing written."""
    out = tmp_path / "out"
    if command == "tables":
        bad = _edited(files["grid"], tmp_path / "g.json",
                      lambda d: d["points"][0]["x0"].__setitem__(0, 31.0))
        args = ["tables", "--grid", str(bad), "--out", str(out), "--quiet"]
    elif command == "sim":
        bad = _edited(files["tables"], tmp_path / "t.json", _times_ten_K)
        args = ["sim", "fig5-1a", "--controller", "rd2", "--tables", str(bad), "--t-final",
                "0.5", "--out", str(out)]
    else:
        bad = _edited(files["tables"], tmp_path / "t.json", _times_ten_K)
        args = ["codegen", "--tables", str(bad), "--controllers", "rd2", "--out", str(out)]
    res = _vfa(*args, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    last = res.stderr.strip().splitlines()[-1]
    assert f"vfa {command}: error:" in last and "content hash mismatch" in last, last
    assert str(bad) in last
    assert not out.exists() or not any(out.iterdir()), sorted(out.iterdir())


def test_cli_sim_accepts_the_unedited_tables(files, tmp_path):
    """The positive control of the refusal above: the file as written runs."""
    res = _vfa("sim", "fig5-1a", "--controller", "rd2", "--tables", str(files["tables"]),
               "--t-final", "0.5", "--out", str(tmp_path / "ok"), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "ok" / "metrics.json").is_file()
