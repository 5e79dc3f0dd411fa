"""A run's memory is bounded by what it logs, not by its number of steps (issue 24, 3.8).

The backends read the input tables window by window (``RunInputs.windows``); results do not
depend on the window size (bitwise, both backends, with noise, sinusoids and a run that
stops), and the traced allocations of a run with 10x the steps and the same log are not
larger.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
import vfa.sim.loop.run_inputs as run_inputs_module
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.run_inputs import run_inputs
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.disturbances import Disturbances
from vfa.sim.scenarios.scenario import NoiseSpec, SineSpec, load_scenario

FIELDS = ("t", "x", "y", "u", "z", "xc", "delta", "x_final", "xc_final")


def _same(a, b) -> None:
    for f in FIELDS:
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert (a.n_steps, a.diverged, a.reason, a.t_diverged) == \
        (b.n_steps, b.diverged, b.reason, b.t_diverged)


def test_noise_stream_equals_the_whole_table():
    d = Disturbances(input_std=np.array([0.3, 2.0]), output_std=np.array([1.0, 0.0, 5.0]))
    whole_in, whole_out = d.noise_table(1001, seed=7)
    s = d.noise_stream(1001, seed=7)
    parts = [s.rows(k) for k in (1, 400, 3, 597)]
    assert np.array_equal(np.vstack([p[0] for p in parts]), whole_in)
    assert np.array_equal(np.vstack([p[1] for p in parts]), whole_out)


def test_windows_rebuild_the_whole_tables():
    sc = load_scenario("fig6-6").replace(t_final=3.0, noise=NoiseSpec(0.1, 0.1, "deg"))
    plant = build_plant(sc)
    ri = run_inputs(sc, plant, build_controller(sc, "baseline"))
    r, noise = ri.whole()
    wins = list(ri.windows(70))
    assert [w[0] for w in wins] == list(range(0, ri.n_steps, 70))
    assert np.array_equal(np.vstack([w[2][:-1] for w in wins] + [wins[-1][2][-1:]]), r)
    assert np.array_equal(np.vstack([w[3][:-1] for w in wins] + [wins[-1][3][-1:]]), noise)


@pytest.mark.parametrize("backend", ["python", "compiled"])
@pytest.mark.parametrize("case", ["noise+sine", "stops"])
def test_results_do_not_depend_on_the_window(monkeypatch, tmp_path, backend, case):
    if case == "stops":   # the uncertain (4.44) plant: the baseline leaves the envelope
        sc = load_scenario("fig4-5b").replace(t_final=1e3, dt=0.02, log_dt=0.1)
    else:
        sc = load_scenario("fig6-6").replace(t_final=4.0, noise=NoiseSpec(0.05, 0.05, "deg"),
                                             sine=SineSpec(0.2, 2.0, True, True, "deg"))
    if backend == "python" and case == "stops":
        sc = sc.replace(t_final=150.0)
    law = build_controller(sc, "baseline")
    whole = simulate(sc, law, backend=backend, build_dir=tmp_path, check_dt=False)
    monkeypatch.setattr(run_inputs_module, "WINDOW_STEPS", 37)   # -> whole log intervals
    windowed = simulate(sc, law, backend=backend, build_dir=tmp_path, check_dt=False)
    assert whole.n_steps > 5 * 37
    if case == "stops" and backend == "compiled":
        assert whole.diverged
    _same(whole, windowed)


def _traced_peak(sc, law, dt: float, build_dir) -> int:
    tracemalloc.start()
    try:
        res = simulate(sc, law, backend="compiled", dt=dt, log_dt=0.1, build_dir=build_dir)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert not res.diverged and res.t.size == 101
    return peak


def test_memory_does_not_grow_with_the_number_of_steps(tmp_path, monkeypatch):
    """1e5 and 1e6 steps of 10 s, both logged every 0.1 s (101 rows), in windows of 10,000
    steps (one or ten log intervals): the larger run's traced peak is not larger; with the
    default window it is a fraction of the whole-run input tables a run held before."""
    sc = load_scenario("fig4-5a").replace(t_final=10.0)
    law = build_controller(sc, "baseline")
    simulate(sc, law, backend="compiled", dt=1e-4, log_dt=0.1, build_dir=tmp_path)  # build
    default = _traced_peak(sc, law, 1e-5, tmp_path)
    monkeypatch.setattr(run_inputs_module, "WINDOW_STEPS", 10_000)
    small = _traced_peak(sc, law, 1e-4, tmp_path)
    large = _traced_peak(sc, law, 1e-5, tmp_path)
    assert large < 1.1 * small + 1e5, (small, large)
    # the whole-run tables of the 1e6-step run, (2 n + 1) x nr + (n + 1) x nn doubles
    model = build_plant(sc).model
    n = 1_000_000
    tables = 8 * ((2 * n + 1) * model.exo_layout.size + (n + 1) * model.noise_layout.size)
    assert default < 0.25 * tables and large < 0.05 * tables, (default, large, tables)
