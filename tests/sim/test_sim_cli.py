"""``vfa sim`` command line: outputs, failures without partial files, compiled backend."""

from __future__ import annotations

import json

import numpy as np
import pytest
from vfa.sim.cli import main


def test_compiled_backend_matches_python_backend(tmp_path):
    """`vfa sim --backend compiled` writes the same trajectory as the python backend."""
    import numpy as np

    for backend in ("python", "compiled"):
        assert main(["sim", "fig4-5a", "--controller", "rd1", "--backend", backend,
                     "--t-final", "30", "--out", str(tmp_path / backend)]) == 0
    tp = np.load(tmp_path / "python" / "trajectory.npz")
    tc = np.load(tmp_path / "compiled" / "trajectory.npz")
    for name in ("t", "x", "u", "z", "z_cmd", "y", "params"):
        a, b = tp[name], tc[name]
        assert a.shape == b.shape, name
        if a.size:
            assert np.abs(a - b).max() <= 1e-9 * max(np.abs(a).max(), 1e-300), name


def test_unknown_scenario_and_bad_dt(tmp_path, capsys):
    assert main(["sim", "nope", "--controller", "rd1", "--out", str(tmp_path / "o")]) == 2
    assert "unknown scenario" in capsys.readouterr().err
    assert main(["sim", "fig4-5a", "--controller", "rd1", "--dt", "fast",
                 "--out", str(tmp_path / "o")]) == 2
    assert "--dt must be a number" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_dt_above_rk4_limit_is_refused(tmp_path, capsys):
    rc = main(["sim", "fig4-5a", "--controller", "baseline", "--dt", "0.02", "--t-final", "1",
               "--out", str(tmp_path / "o")])
    assert rc == 2
    assert "exceeds the RK4 stability limit" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_sim_writes_metrics_and_trajectory(tmp_path):
    out = tmp_path / "run"
    rc = main(["sim", "fig4-5c", "--controller", "rd1", "--t-final", "3", "--plot",
               "--out", str(out)])
    assert rc == 0
    m = json.loads((out / "metrics.json").read_text())
    for key in ("diverged", "step_size", "settled_error", "success", "tracking_rms",
                "max_surface_rate_deg_s", "max_abs_parameter", "wall_time_s", "meta"):
        assert key in m
    assert m["step_size"] == {"Az": 1.0}
    assert m["meta"]["seed"] == 1 and m["meta"]["content_hash"].startswith("sha256:")
    assert m["meta"]["scenario"]["name"] == "fig4-5c"
    tr = np.load(out / "trajectory.npz")
    for key in ("t", "x", "u", "z", "z_cmd", "y", "params"):
        assert key in tr.files
    assert tr["t"][-1] == pytest.approx(3.0)
    assert tr["params"].shape[1] > 0
    assert (out / "fig4-5c_tracking.png").stat().st_size > 1000


def test_sweep_command_writes_points_plot_and_provenance(tmp_path, capsys):
    import json

    from vfa.model.provenance import content_hash

    out = tmp_path / "sw"
    rc = main(["sweep", "fig6-6", "--controller", "baseline", "--backend", "python",
               "--t-final", "12", "--frequencies", "0.5,3", "--sigmas", "0",
               "--out", str(out)])
    assert rc == 0
    doc = json.loads((out / "sweep.json").read_text())
    assert [p["frequency_rad_s"] for p in doc["points"]] == [0.5, 3.0]
    assert all(p["mmstd_eta_deg"] > 0 and not p["diverged"] for p in doc["points"])
    assert doc["meta"]["content_hash"] == content_hash(doc["points"])
    assert doc["meta"]["config"]["controller"] == "baseline"
    assert (out / "mmstd.png").stat().st_size > 0
    assert main(["sweep", "fig4-5a", "--controller", "baseline", "--out",
                 str(tmp_path / "x")]) == 2
    assert "no [sweep] table" in capsys.readouterr().err


@pytest.mark.parametrize(("args", "flag"), [
    (["--dt", "0"], "--dt"), (["--dt", "nan"], "--dt"), (["--dt", "-0.001"], "--dt"),
    (["--dt", "inf"], "--dt"), (["--t-final", "nan"], "--t-final"),
    (["--t-final", "0"], "--t-final"), (["--t-final", "-5"], "--t-final"),
    (["--t-final", "inf"], "--t-final"),
])
def test_bad_time_options_are_named_errors(tmp_path, capsys, args, flag):
    """`--dt 0` was a ZeroDivisionError traceback, `--dt nan` 'cannot convert float NaN'."""
    rc = main(["sim", "fig4-5a", "--controller", "rd1", *args, "--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith(f"vfa sim: error: {flag} must be a positive finite number of "
                          "seconds") and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("value", ["nan", "0", "-5", "inf"])
def test_bad_campaign_t_final_is_a_named_error(tmp_path, capsys, value):
    rc = main(["campaign", "actuators", "--out", str(tmp_path / "c"), "--t-final", value])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("vfa campaign: error: --t-final must be a positive finite number "
                          "of seconds"), err
    assert not (tmp_path / "c").exists()


def test_command_table_matches_what_the_modules_register():
    """``vfa.sim.cli.COMMANDS`` (which module a sub-command loads) equals what each module's
    ``register`` adds; ``vfa sim ...`` loads only vfa.sim.commands (no python-control)."""
    import argparse
    import importlib
    import subprocess
    import sys

    from vfa.sim.cli import COMMANDS, _modules_for

    for name, commands in COMMANDS.items():
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError:
            assert commands == (), name               # a layer without commands yet
            continue
        sub = argparse.ArgumentParser().add_subparsers()
        module.register(sub)
        assert tuple(sub.choices) == commands, name
    assert _modules_for(["sim", "fig6-1b"]) == ("vfa.sim.commands",)
    assert _modules_for(["--help"]) == tuple(COMMANDS)
    assert _modules_for(["nope"]) == tuple(COMMANDS)
    code = ("import sys\nfrom vfa.sim.cli import build_parser\n"
            "build_parser(['sim', 'fig6-1b', '--controller', 'rd3'])\n"
            "print('control' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[-1] == "False"


def test_sim_command_module_does_not_import_matplotlib():
    """`vfa sim` without --plot never loads matplotlib (0.45 s of start-up, issue 17): the
    command module imports the plotting modules only where a figure is drawn."""
    import subprocess
    import sys

    code = ("import sys, vfa.sim.commands; "
            "print(sorted(m for m in ('matplotlib', 'vfa.sim.figures.plots', 'vfa.sim.demo') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_sim_path_does_not_import_scipy_optimize():
    """`vfa sim` of a scheduled rd3 design never loads scipy.optimize (0.25 s CPU of
    start-up, issue 30): the design modules import it only inside the searches that use it
    (SPR q search, margin minimum, OBLTR), none of which a sim design runs."""
    import subprocess
    import sys

    code = ("import sys, vfa.sim.commands, vfa.controller.design.designs, "
            "vfa.controller.analysis.margins, "
            "vfa.controller.design.obltr, vfa.controller.design.spr_blocks; "
            "print('scipy.optimize' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.split()[-1] == "False", out.stdout
