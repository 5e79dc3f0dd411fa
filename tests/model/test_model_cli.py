"""The ``vfa trim-grid`` / ``vfa plot-trim`` commands (subprocess of .venv/bin/vfa)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from vfa.model.cli import parse_holds, parse_spec

VFA = Path(sys.executable).with_name("vfa")


def _run(*args):
    return subprocess.run([str(VFA), *args], capture_output=True, text=True, timeout=120)


def test_infeasible_trim_exits_nonzero_without_file(tmp_path):
    out = tmp_path / "out"
    r = _run("trim-grid", "--V0", "5", "--out", str(out))
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    assert "infeasible trim" in lines[0] and "residual" in lines[0] and "d_ao" in lines[0]
    assert not out.exists()


def test_trim_grid_and_plot(tmp_path):
    out = tmp_path / "out"
    r = _run("trim-grid", "--eta", "10,11", "--etadot=-0.1:0.1:0.1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "[trim-grid] 6/6" in r.stderr
    doc = json.loads((out / "trim_grid.json").read_text())
    assert len(doc["points"]) == 6
    p = doc["points"][0]
    assert len(p["x0"]) == 7 and len(p["u0"]) == 5
    assert len(p["A"]) == 7 and len(p["B"][0]) == 5 and p["residual"] <= 1e-9
    for key in ("variant", "parameters", "rules", "code_version", "content_hash"):
        assert key in doc["meta"]
    r = _run("plot-trim", str(out / "trim_grid.json"), "--out", str(out / "plots"))
    assert r.returncode == 0, r.stderr
    assert (out / "plots" / "trim_values.png").stat().st_size > 1000
    assert (out / "plots" / "eigenvalues.png").stat().st_size > 1000


def test_bad_hold_is_a_one_line_error(tmp_path):
    r = _run("trim-grid", "--hold", "beta=3", "--out", str(tmp_path / "o"))
    assert r.returncode != 0 and "Traceback" not in r.stderr and "bad hold" in r.stderr
    assert not (tmp_path / "o").exists()


def test_parse_spec():
    assert parse_spec("10:12:0.5") == [10.0, 10.5, 11.0, 11.5, 12.0]
    assert parse_spec("-0.2:0.2:0.1") == [-0.2, -0.1, 0.0, 0.1, 0.2]
    assert parse_spec("11") == [11.0]
    assert parse_spec("12:10:-1") == [12.0, 11.0, 10.0]
    for bad in ("", "a", "1:2", "1:2:0", "2:1:1", "nan"):
        with pytest.raises(ValueError):
            parse_spec(bad)


def test_parse_holds_units():
    h = parse_holds(["alpha=9", "T=120"])
    assert h == {"alpha": pytest.approx(0.15707963267948966), "T": 120.0}
    assert parse_holds(None) is None
