"""Every figure the product writes keeps its titles, labels and legends inside the figure
(issue 24, 3.10): each saved figure is drawn with the Agg renderer and the window extent of
every visible text artist and legend is checked against the figure's bounding box."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure
from vfa.controller.analysis.design_analysis import analyze_design
from vfa.controller.design.designs import design_rd1
from vfa.controller.plants.thesis_plants import thesis_plant_4_44
from vfa.model import build_model, trim_grid, write_trim_grid
from vfa.model.figure_fit import texts_outside
from vfa.model.grid import load_trim_grid
from vfa.model.plot import plot_trim_grid
from vfa.sim.analysis.snapshot_analysis import analyze_snapshot
from vfa.sim.analysis.sweep import SweepPoint
from vfa.sim.campaign.write import write_all
from vfa.sim.figures.figure_style import save
from vfa.sim.figures.frequency_figures import (
    gang_of_six_figure,
    loop_gain_figure,
    pole_zero_figure,
    snapshots_figure,
    spr_phase_figure,
    vz_figure,
)
from vfa.sim.figures.plots import plot_run, plot_sweep
from vfa.sim.figures.run_figures import spectrum_figure
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario

OMEGA = np.logspace(-3, 4, 60)


@pytest.fixture
def saved(monkeypatch):
    """Every figure saved while the test runs: file name -> texts outside the figure."""
    seen: dict[str, list[str]] = {}
    original = Figure.savefig

    def checked(fig, fname, *args, **kwargs):
        seen[str(getattr(fname, "name", fname)).rsplit("/", 1)[-1]] = texts_outside(fig)
        return original(fig, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", checked)
    return seen


def _assert_inside(seen: dict[str, list[str]], at_least: int) -> None:
    assert len(seen) >= at_least, sorted(seen)
    bad = {k: v for k, v in seen.items() if v}
    assert not bad, "\n".join(f"{k}: {v[:4]}" for k, v in bad.items())


def test_run_figures_fit(saved, tmp_path):
    """Tracking (judged verdicts of two runs: the demo's long title lines), surfaces,
    parameters, spectrum and sweep figures of a linear and a VFA case."""
    lin = load_scenario("fig4-5b").replace(t_final=65.0)
    runs = [simulate(lin, build_controller(lin, k)) for k in ("rd1", "baseline")]
    plot_run(runs, tmp_path / "lin")
    vfa = load_scenario("fig6-1b").replace(t_final=1.0)
    vruns = [simulate(vfa, build_controller(vfa, k)) for k in ("baseline", "rd3")]
    plot_run(vruns, tmp_path / "vfa")
    save(spectrum_figure(runs, "delta_e"), tmp_path / "spectrum.png")
    pts = [SweepPoint(w, s, w > 2.5 and s == 0.0, 0.1 * w + s, 0.2 * w, None)
           for s in (0.0, 0.001) for w in (0.5, 1.5, 3.0)]
    plot_sweep(pts, tmp_path / "sweep.png")
    assert any(k.endswith("fig4-5b_tracking.png") for k in saved)
    _assert_inside(saved, 8)


def test_frequency_figures_fit(saved, tmp_path):
    rd1 = design_rd1(thesis_plant_4_44(), Q=[1, 1, 0.01, 0.01, 0.01], R=10, eps=10,
                     shift=0.2, pshift=0.0, QI=80, rho=5)
    a = analyze_design(rd1, omega=OMEGA)
    for name, fig in (("loop", loop_gain_figure(a)), ("gang", gang_of_six_figure(a)),
                      ("spr", spr_phase_figure(a)), ("pz", pole_zero_figure(a)),
                      ("spr_unc", spr_phase_figure(a, uncertain=True))):
        save(fig, tmp_path / f"{name}.png")
    _assert_inside(saved, 5)


def test_snapshot_figures_fit(saved, tmp_path):
    sc = load_scenario("fig4-5b")
    law, plant = build_controller(sc, "rd1"), build_plant(sc)
    x1 = law.pack({**law.unpack(law.initial_state()), "Lambda": [[3.0]]})
    snaps = [analyze_snapshot(plant, law, law.initial_state(), "t=0", 0.0, OMEGA),
             analyze_snapshot(plant, law, x1, "t=50", 50.0, OMEGA)]
    save(snapshots_figure(snaps, "4-6b", "fig4-5b, rd1"), tmp_path / "snaps.png")
    if any(s.vz is not None for s in snaps):
        save(vz_figure(snaps, "fig4-5b, rd1"), tmp_path / "vz.png")
    _assert_inside(saved, 1)


def test_campaign_and_trim_grid_figures_fit(saved, tmp_path):
    from vfa.sim.campaign.job import Job, execute_job
    from vfa.sim.campaign.spec import parse_spec

    syn = "vfa.sim.campaign.synthetic:run"
    spec = parse_spec({
        "campaign": {"scenario": "none", "controllers": ["baseline", "rd1", "rd3"], "runs": 12,
                     "seed": 9, "backend": "python", "t_final": 15.0},
        "parameters": {"actuator": {
            "omega_n": {"dist": "log-uniform", "low": 0.3, "high": 3.0},
            "zeta": {"dist": "uniform", "low": 0.3, "high": 2.5}}}})
    recs = [execute_job(Job(run=i, controller=c, params=spec.parameters_of(i), scenario="none",
                            backend="python", runner=syn))
            for i in range(spec.runs) for c in spec.controllers]
    (tmp_path / "campaign").mkdir()
    write_all(tmp_path / "campaign", spec, recs, runner=syn, write_plots=True)
    m = build_model("corrected")
    grid = trim_grid(m, eta0_deg=(10.0, 11.0), etadot0_deg_s=(0.0,))
    path = write_trim_grid(tmp_path / "grid.json", m, grid)
    plot_trim_grid(load_trim_grid(path), tmp_path / "plots")
    _assert_inside(saved, 3)


def test_flex_workflow_figures_fit(saved, tmp_path):
    from vfa.sim.flex.plots import plot_workflow
    from vfa.sim.flex.workflow import WorkflowConfig, run_workflow

    res = run_workflow(WorkflowConfig(n_panels=5, closed_loop=False))
    tmp_path.mkdir(exist_ok=True)
    plot_workflow(res, tmp_path)
    _assert_inside(saved, 3)
