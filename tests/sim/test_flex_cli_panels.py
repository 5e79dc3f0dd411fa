"""``vfa flex build`` accepts every odd N >= 3, and its N = 3 (three-wing) output is the
3-wing model of :mod:`vfa.model` (issue 24, 3.7)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vfa.model import build_model, linearize, trim
from vfa.model.flex import build_flex_model, three_wing_parameters
from vfa.model.flex.io import load_model_json
from vfa.model.flex.three_wing import three_wing_maps
from vfa.sim.cli import main

TOL = 1e-9


@pytest.mark.parametrize("n", [3, 5])
def test_small_odd_panel_counts_are_built(tmp_path, n):
    assert main(["flex", "build", "--panels", str(n), "--out", str(tmp_path)]) == 0
    doc = load_model_json(tmp_path / "model.json")
    assert doc["meta"]["parameters"]["n_panels"] == n
    assert abs(doc["model"]["trim"]["residual"]) < 1e-9


@pytest.mark.parametrize("args", [["--panels", "1"], ["--panels", "4"],
                                  ["--panels", "5", "--airframe", "three-wing"]])
def test_refused_panel_counts_exit_2_and_write_nothing(tmp_path, capsys, args):
    out = tmp_path / "o"
    try:
        rc = main(["flex", "build", *args, "--out", str(out)])
    except SystemExit as exc:  # argparse refuses the value itself
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "panels" in err
    assert not out.exists()


@pytest.mark.parametrize("eta0_deg", [4.0, 10.0])
def test_cli_three_panel_output_is_the_three_wing_model(tmp_path, eta0_deg):
    assert main(["flex", "build", "--panels", "3", "--airframe", "three-wing",
                 "--eta0-deg", str(eta0_deg), "--out", str(tmp_path)]) == 0
    mdl = load_model_json(tmp_path / "model.json")["model"]
    m3 = build_model("corrected")
    tp3 = trim(m3, eta0=math.radians(eta0_deg))
    lin3 = linearize(m3, tp3)
    E, G, GD = three_wing_maps(build_flex_model(three_wing_parameters()))
    names = mdl["state_names"]
    rows = [i for i, n in enumerate(names) if n != "x_N"]
    assert np.allclose(mdl["trim"]["x0"], E @ np.ravel(tp3.x0), rtol=0, atol=TOL)
    scale = np.abs(lin3.A).max()
    A, B, Bd = (np.asarray(mdl[k]) for k in ("A", "B", "Bd"))
    assert np.abs((A @ E - E @ lin3.A)[rows]).max() <= TOL * scale
    assert np.abs((B @ G - E @ lin3.B)[rows]).max() <= TOL * scale
    assert np.abs((Bd @ GD - E @ lin3.Bd)[rows]).max() <= TOL * scale
    # and the Vulture stand-in at N = 3 is another aircraft: the comparison sees it
    main(["flex", "build", "--panels", "3", "--out", str(tmp_path / "v")])
    Av = np.asarray(load_model_json(tmp_path / "v" / "model.json")["model"]["A"])
    assert np.abs((Av @ E - E @ lin3.A)[rows]).max() > 1e-3 * scale
