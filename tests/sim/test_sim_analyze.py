"""``vfa analyze`` end to end, the run replay behind the snapshots, and ``vfa sim`` progress."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from vfa.controller.analysis.loop_gain import observer_loop
from vfa.controller.analysis.margins import input_loop_margins
from vfa.controller.cli import run_design
from vfa.controller.plants.thesis_plants import thesis_plant_4_44
from vfa.sim.analysis.snapshot import snapshot_loop, snapshots_of_run
from vfa.sim.analysis.snapshot_analysis import snapshot_statespace
from vfa.sim.cli import main
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.progress import Progress, terminal_progress
from vfa.sim.loop.replay import load_run, replay_states, run_law
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario

CH4 = {"Q": [1, 1, 0.01, 0.01, 0.01], "R": 10, "eps": 10, "shift": 0.2, "pshift": 0.0,
       "QI": 80, "rho": 5}
T_FINAL = 20.0


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    for kind in ("rd1", "baseline"):
        assert main(["sim", "fig4-5b", "--controller", kind, "--t-final", str(T_FINAL),
                     "--out", str(root / kind)]) == 0
    return root


def _doc(path):
    return json.loads((path / "analysis.json").read_text())


def test_analyze_design(tmp_path, capsys):
    P = thesis_plant_4_44()
    for name, method, params in (("D.json", "rd1", CH4),
                                 ("O.json", "obltr", {"Q": CH4["Q"], "R": 10, "v": 6e-4,
                                                      "Qv0": 1, "Rv0": 1e4})):
        (tmp_path / name).write_text(json.dumps(run_design(method, P, dict(params))))
    out = tmp_path / "an"
    assert main(["analyze", "design", str(tmp_path / "D.json"), "--compare",
                 str(tmp_path / "O.json"), "--out", str(out)]) == 0
    doc = _doc(out)
    assert doc["figures"] == ["fig4-4_loop_gain.png", "fig4-9_gang_of_six.png",
                              "fig4-2_spr_phase.png", "fig4-8_pole_zero.png",
                              "fig4-3_spr_phase_uncertain.png"]
    assert all((out / f).stat().st_size > 10_000 for f in doc["figures"])
    d = json.loads((tmp_path / "D.json").read_text())
    K, L = np.array(d["K"]), np.array(d["L_rho"])
    loop = observer_loop(P.A, P.B, P.C, K, L)
    ref = input_loop_margins(loop)
    assert doc["margins"]["gm_db"] == pytest.approx(list(ref.gm_db), rel=1e-12)
    assert doc["margins"]["pm_deg"] == pytest.approx(ref.pm_deg, rel=1e-12)
    lu = doc["gang_of_six"]["Lu"]
    w = np.array(lu["omega"])
    np.testing.assert_allclose(lu["sigma_max"], np.abs(loop.freqresp(w)[:, 0, 0]), rtol=1e-9)
    assert {"omega", "sigma_max", "sigma_min"} <= set(doc["gang_of_six"]["So"])
    assert "wrote" in capsys.readouterr().out


def test_replay_reproduces_the_run_and_its_controller_states(runs):
    run = load_run(runs / "rd1")
    law = run_law(run)
    t, xc = replay_states(run, law)
    np.testing.assert_array_equal(t, run.result.t)
    sc = load_scenario("fig4-5b").replace(t_final=T_FINAL)
    fresh = simulate(sc, build_controller(sc, "rd1"))
    np.testing.assert_array_equal(xc[0], law.initial_state())
    np.testing.assert_allclose(xc[-1], fresh.xc_final, rtol=0, atol=1e-12)
    np.testing.assert_allclose(law.adaptive_parameters(xc), run.result.params, atol=1e-12)


def test_analyze_snapshot(runs, tmp_path):
    out = tmp_path / "snap"
    assert main(["analyze", "snapshot", str(runs / "rd1"), "--at", "10", "--out", str(out)]) == 0
    doc = _doc(out)
    snaps = doc["snapshots"]
    assert [s["label"] for s in snaps] == ["nominal", "t=0", "t=10", "t=20"]
    assert doc["figures"] == ["fig4-6b_fig4-5b_rd1_snapshots.png", "fig4-5b_rd1_vz.png",
                              "fig4-6a_fig4-5b_rd1_parameters.png"]
    # the same instants through the existing snapshot API (snapshot_loop, fresh run)
    sc = load_scenario("fig4-5b").replace(t_final=T_FINAL)
    law = build_controller(sc, "rd1")
    ref = {s.label: s for s in snapshots_of_run(simulate(sc, law), law)}
    for label in ("nominal", "t=0", "t=20"):
        s, r = next(x for x in snaps if x["label"] == label), ref[label]
        assert s["stable"] == bool(np.max(r.closed_loop_eigs.real) < 0)
        if s["margins"] is not None:
            assert s["margins"]["gm_db"] == pytest.approx(list(r.margins.gm_db), rel=1e-9)
            assert s["margins"]["pm_deg"] == pytest.approx(r.margins.pm_deg, rel=1e-9)
        np.testing.assert_allclose(np.sort([p[0] for p in s["poles"]]),
                                   np.sort(r.closed_loop_eigs.real), atol=1e-9)
    for s in snaps:
        assert {"omega", "sigma_max", "sigma_min"} <= set(s["gang_of_six"]["So"])


def test_snapshot_refuses_an_instant_outside_the_run(runs, tmp_path, capsys):
    out = tmp_path / "bad"
    assert main(["analyze", "snapshot", str(runs / "rd1"), "--at", "99", "--out", str(out)]) == 2
    assert "--at 99 s is outside the run [0, 20] s" in capsys.readouterr().err
    assert not (out / "analysis.json").exists()


def test_replay_refuses_a_run_it_does_not_reproduce(runs, tmp_path, capsys):
    bad = tmp_path / "edited"
    bad.mkdir()
    (bad / "trajectory.npz").write_bytes((runs / "rd1" / "trajectory.npz").read_bytes())
    doc = json.loads((runs / "rd1" / "metrics.json").read_text())
    doc["meta"]["controller_options"] = {"gamma": 5.0}  # not the gain the run used
    (bad / "metrics.json").write_text(json.dumps(doc))
    assert main(["analyze", "snapshot", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "does not reproduce its stored u" in capsys.readouterr().err


def test_analyze_run_overlay_and_spectrum(runs, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["analyze", "run", str(runs / "rd1"), str(runs / "baseline"),
                 "--out", str(out)]) == 0
    doc = _doc(out)
    assert doc["figures"] == ["fig4-5b_tracking.png", "fig4-5b_surfaces.png",
                              "fig4-6a_fig4-5b_parameters.png",
                              "fig4-5b_spectrum_delta_e.png"]
    spec = doc["spectrum"]
    assert spec["signal"] == "delta_e" and set(spec["runs"]) == {"rd1", "baseline"}
    assert spec["runs"]["rd1"]["controller"] == "rd1"
    assert main(["analyze", "run", str(runs / "rd1"), "--signal", "delta_x",
                 "--out", str(tmp_path / "x")]) == 2
    assert "unknown signal 'delta_x'" in capsys.readouterr().err


def test_analyze_sweep(tmp_path):
    rows = [{"frequency_rad_s": w, "sigma": 0.0, "diverged": w > 2, "mmstd_eta_deg": 0.1 * w,
             "mmstd_delta_a_deg": None if w > 2 else 0.2, "settled_error": None}
            for w in (0.5, 1.5, 3.0)]
    (tmp_path / "sweep.json").write_text(json.dumps({"points": rows}))
    assert main(["analyze", "sweep", str(tmp_path), "--out", str(tmp_path / "o")]) == 0
    doc = _doc(tmp_path / "o")
    assert doc["figures"] == ["fig6-7_mmstd.png"] and len(doc["points"]) == 3
    assert doc["points"][2]["mmstd_delta_a_deg"] is None


def test_progress_on_a_terminal_only(runs, capsys):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    assert terminal_progress("x", io.StringIO()) is None
    assert isinstance(terminal_progress("x", Tty()), Progress)
    ticks = iter(np.arange(0.0, 10.0))
    p = Progress("case", io.StringIO(), min_interval=0.5, clock=lambda: float(next(ticks)))
    p(1.0, 10.0)
    p(2.0, 10.0)
    p.finish(3.0, 10.0)  # a run that stopped early still ends its line
    lines = p.stream.getvalue().split("\r")[1:]
    assert [ln.split(": ")[1].split(",")[0] for ln in lines] == ["t = 1 / 10 s (10 %)",
                                                                 "t = 2 / 10 s (20 %)",
                                                                 "t = 3 / 10 s (30 %)"]
    assert lines[-1].endswith(", stopped\n") and not lines[0].endswith("\n")
    seen = []
    sc = load_scenario("fig4-5a").replace(t_final=2.0)
    simulate(sc, build_controller(sc, "baseline"), progress=lambda t, tf: seen.append((t, tf)))
    ts = [t for t, _ in seen]
    assert ts == sorted(ts) and ts[-1] == pytest.approx(2.0) and len(ts) > 10
    assert all(tf == pytest.approx(2.0) for _, tf in seen)
    capsys.readouterr()
    assert main(["sim", "fig4-5a", "--controller", "baseline", "--t-final", "1",
                 "--out", str(runs / "quiet")]) == 0
    assert "[sim]" not in capsys.readouterr().err  # pytest's stderr is not a terminal


def test_snapshot_exports_named_python_control_systems():
    sc = load_scenario("fig4-5b")
    law, plant = build_controller(sc, "rd1"), build_plant(sc)
    xc = law.pack({**law.unpack(law.initial_state()), "Lambda": [[2.0]]})
    sys = snapshot_statespace(plant, law, xc)
    assert sys["plant"].input_labels == ["delta_e"]
    assert sys["plant"].output_labels == sys["controller"].input_labels == ["q", "Az"]
    assert sys["controller"].output_labels == ["delta_e"]
    assert sys["loop"].input_labels == ["v[delta_e]"]
    ref = snapshot_loop(plant, law, xc, "x", margins=False)
    got = np.sort_complex(sys["closed_loop"].poles())
    want = np.sort_complex(ref.closed_loop_eigs)
    np.testing.assert_allclose(got.real, want.real, atol=1e-8)
    np.testing.assert_allclose(np.abs(got.imag), np.abs(want.imag), atol=1e-8)
    np.testing.assert_allclose(sys["loop"](1j * 0.9), ref.loop.freqresp(np.array([0.9]))[0],
                               rtol=1e-12)
