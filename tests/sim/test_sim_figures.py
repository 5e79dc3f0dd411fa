"""Run figures read back as matplotlib objects: titles, axis labels with units, legend
entries, number and content of lines, shaded windows (Agg, headless)."""

from __future__ import annotations

import dataclasses

import matplotlib
import numpy as np
import pytest
from matplotlib.patches import Polygon, Rectangle
from vfa.controller.design.designs import DESIGNS
from vfa.controller.plants.vfa_plant import corrected_6_89
from vfa.controller.runtime import make_controller
from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.analysis.spectrum import amplitude_spectrum, uniform_prefix
from vfa.sim.analysis.sweep import SweepPoint
from vfa.sim.figures.figure_style import figure_stem, thesis_figure
from vfa.sim.figures.run_figures import (
    parameter_blocks,
    parameters_figure,
    run_signal,
    spectrum_figure,
    surfaces_figure,
    sweep_figure,
    tracking_figure,
    verdict,
)
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.simulate import law_layout, simulate
from vfa.sim.scenarios.scenario import load_scenario

T_FINAL = 65.0  # the first fig4-5 command segment [10, 60) is complete: the run is judged


@pytest.fixture(scope="module")
def runs():
    sc = load_scenario("fig4-5b").replace(t_final=T_FINAL)
    return [simulate(sc, build_controller(sc, kind)) for kind in ("rd1", "baseline")]


def _legend_texts(ax):
    leg = ax.get_legend()
    return [] if leg is None else [t.get_text() for t in leg.get_texts()]


def _spans(ax, color):
    """x-extents of the axvspans of ``color`` (Rectangle in mpl >= 3.9, Polygon before)."""
    out = []
    for p in ax.patches:
        if isinstance(p, Rectangle | Polygon) and np.allclose(
                p.get_facecolor()[:3], matplotlib.colors.to_rgb(color)):
            xs = p.get_xy()[:, 0] if isinstance(p, Polygon) else \
                [p.get_x(), p.get_x() + p.get_width()]
            out.append((round(float(min(xs)), 9), round(float(max(xs)), 9)))
    return sorted(out)


def test_backend_is_headless():
    assert matplotlib.get_backend().lower() == "agg"


def test_tracking_figure(runs):
    fig = tracking_figure(runs)
    (ax,) = fig.axes
    title = fig._suptitle.get_text()
    assert title.startswith("Fig. 4-5b counterpart: fig4-5b: tracking")
    for r in runs:  # the verdict line of each run, from its metrics
        m = compute_metrics(r)
        word = "SUCCEEDS" if m["success"] else "FAILS"
        assert f"{r.controller_name}: {word}" in title
        assert "5% of step 1" in title and "ft/s^2" in title
    assert ax.get_ylabel() == r"$A_z$ (ft/s$^2$)" and ax.get_xlabel() == "time (s)"
    assert _legend_texts(ax) == ["command segment", "settled window (last 10 s)", "command",
                                 "rd1", "baseline"]
    lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
    assert len(lines) == 3
    np.testing.assert_allclose(lines[1].get_ydata(), runs[0].z[:, 0])
    # segments start at each command step (the scenario's own step list) and end at the
    # next one or at the end of the run; the settled window is the last 10 s of each,
    # clipped to the segment (metrics.py); every other segment is shaded grey
    steps = sorted({t for t, _ in runs[0].scenario.commands.channel("Az").steps
                    if 0 < t < T_FINAL})
    segments = list(zip(steps, [*steps[1:], T_FINAL], strict=True))
    assert _spans(ax, "tab:green") == [(max(a, b - 10.0), b) for a, b in segments]
    assert _spans(ax, "0.93") == segments[::2]
    assert len(steps) >= 2  # the test needs a complete segment and a running one


def test_verdict_names_the_threshold(runs):
    rd1, base = runs
    m = compute_metrics(rd1)
    err = m["settled_error"]["Az"]
    word = "SUCCEEDS" if err <= 0.05 else "FAILS"
    rel = "<=" if err <= 0.05 else ">"
    assert verdict(rd1) == (f"rd1: {word} (settled |z - z_cmd| Az {err:.3g} {rel} 0.05 "
                            "ft/s^2 = 5% of step 1)")


def test_surfaces_figure_linear_plant_is_labelled_deviation(runs):
    fig = surfaces_figure(runs)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["delta_e: actuator deflection (deviation from trim)",
                      "delta_e: effective surface Lambda* (delta + Theta*^T dx) (deviation "
                      "from trim)", "delta_e: actuator rate"]
    assert [ax.get_ylabel() for ax in fig.axes] == ["deflection (deg)", "deflection (deg)",
                                                   "rate (deg/s)"]
    for ax in fig.axes:  # one legend per panel, one line per run
        assert _legend_texts(ax) == ["rd1", "baseline"]
    np.testing.assert_allclose(fig.axes[2].get_lines()[1].get_ydata(),
                               np.degrees(runs[1].delta_rate[:, 0]))
    # the first run is drawn widest: a later trace never hides it
    w = [ln.get_linewidth() for ln in fig.axes[2].get_lines()]
    assert w[0] > w[1]


def test_surfaces_figure_vfa_is_absolute():
    sc = load_scenario("fig6-1a").replace(t_final=1.0)
    res = simulate(sc, build_controller(sc, "baseline"))
    fig = surfaces_figure([res])
    assert fig.axes[0].get_title() == "u_e -> d_ao: actuator deflection (absolute: trim + " \
                                      "deviation)"
    trim = np.degrees(res.plant.trim_deflections)
    row0 = [ax for ax in fig.axes if "actuator deflection" in ax.get_title()]
    assert len(row0) == 2
    for j, ax in enumerate(row0):  # absolute = trim + deviation
        assert ax.get_lines()[0].get_ydata()[0] == pytest.approx(trim[j] + np.degrees(
            res.delta[0, j]), abs=1e-12)
        assert abs(trim[j]) > 0.1  # a real trim offset, not zero
    assert "left the envelope" not in fig._suptitle.get_text()


def test_parameters_figure_block_norms_and_instants(runs):
    rd1 = runs[0]
    assert rd1.extra["law_layout"]["parameter_components"] == ["Theta", "Lambda"]
    fig = parameters_figure(runs, instants=[10.0, 40.0])
    (ax,) = fig.axes  # the baseline has no parameters: one panel
    assert fig._suptitle.get_text().startswith("Fig. 4-6a counterpart")
    assert _legend_texts(ax) == ["|Theta|", "|Lambda|", "snapshot instants"]
    theta, lam = ax.get_lines()[:2]
    n_theta = rd1.params.shape[1] - 1
    np.testing.assert_allclose(theta.get_ydata(), np.linalg.norm(rd1.params[:, :n_theta], axis=1))
    assert lam.get_ydata()[0] == pytest.approx(1.0)  # Lambda(0) = I (m = 1)
    vlines = [ln for ln in ax.get_lines() if ln.get_label().startswith("_")
              and len(ln.get_xdata()) == 2 and ln.get_xdata()[0] == ln.get_xdata()[1]]
    assert sorted(float(v.get_xdata()[0]) for v in vlines) == [10.0, 40.0]
    assert "Frobenius" in ax.get_ylabel()
    with pytest.raises(ValueError, match="no run with adaptive parameters"):
        parameters_figure(runs[1:])


def test_parameter_blocks_partition_the_rd3_log_by_the_laws_own_layout():
    """(6.58): Omega^T = [Lambda^T, Psi_1^T, Psi_2^T, Psi_3^T], Phi^T = [psi_3^1, psi_3^2,
    Lambda_phi]; checked against the law's own unpacking of a random state."""
    law = make_controller("rd3", DESIGNS["rd3"](corrected_6_89()))
    layout = law_layout(law)
    blocks = parameter_blocks(layout)
    xc = np.random.default_rng(0).standard_normal(law.n_xc)
    logged = law.adaptive_parameters(xc)
    assert sorted(i for v in blocks.values() for i in v) == list(range(logged.size))
    m, n = 2, int(np.prod(law.shapes["x_m"]))
    names = list(blocks)
    assert names[:4] == ["Lambda", "Psi_1", "Psi_2", "Psi_3"]
    assert names[4:] == ["psi_3^1", "psi_3^2", "Lambda_phi"]
    assert len(blocks["Lambda"]) == m * m and len(blocks["Psi_2"]) == n * m
    assert len(blocks["Psi_3"]) == n * m
    parts = law.unpack(xc)
    om_entry, phi_entry = law.parameter_components  # a group of components is summed
    omega = sum(parts[c] for c in ((om_entry,) if isinstance(om_entry, str) else om_entry))
    phi = sum(parts[c] for c in ((phi_entry,) if isinstance(phi_entry, str) else phi_entry))
    n_p = omega.shape[0] - m - 2 * n
    np.testing.assert_array_equal(logged[blocks["Lambda"]], omega[:m].ravel())
    np.testing.assert_array_equal(logged[blocks["Psi_3"]], omega[m + n_p + n:].ravel())
    np.testing.assert_array_equal(logged[blocks["Lambda_phi"]], phi[2 * m:].ravel())


def test_parameter_blocks_rd2_rule():
    layout = {"kind": "rd2", "shapes": {"x_m": (10,), "Omega": (22, 2), "psi": (3, 2)},
              "parameter_components": ["Omega", "psi"]}
    b = parameter_blocks(layout)
    assert {k: (v[0], len(v)) for k, v in b.items()} == {
        "Lambda": (0, 4), "Psi_1": (4, 20), "Psi_2": (24, 20), "psi_2^1": (44, 6)}


def test_amplitude_spectrum_of_a_sine_and_its_refusals():
    t = np.arange(0.0, 200.0, 0.05)
    x = 0.7 * np.sin(2 * np.pi * 1.25 * t) + 0.2 * np.cos(2 * np.pi * 0.4 * t) - 3.0
    f, a = amplitude_spectrum(t, x)
    assert f[1] == pytest.approx(1 / 200.0)
    for f0, amp in ((1.25, 0.7), (0.4, 0.2)):
        k = int(np.argmin(np.abs(f - f0)))
        assert a[k] == pytest.approx(amp, rel=1e-12)
    assert a[0] == pytest.approx(0.0, abs=1e-12)  # the mean is removed
    with pytest.raises(ValueError, match="uniformly sampled"):
        amplitude_spectrum(np.r_[t[:-1], t[-1] + 0.01], x)
    tt, xx = uniform_prefix(np.r_[t, t[-1] + 0.01], np.r_[x, 1.0])
    assert tt.size == t.size


def test_spectrum_figure(runs):
    fig = spectrum_figure(runs, "delta_e")
    (ax,) = fig.axes
    assert ax.get_xlabel() == "frequency (Hz)"
    assert ax.get_ylabel() == "amplitude of delta_e actuator deflection (deg)"
    assert _legend_texts(ax) == ["rd1", "baseline"]
    f, a = amplitude_spectrum(runs[0].t, np.degrees(runs[0].delta[:, 0]))
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), a[1:])
    with pytest.raises(ValueError, match="unknown signal 'delta_a'; known: delta_e, q, Az"):
        run_signal(runs[0], "delta_a")


def test_sweep_figure():
    pts = [SweepPoint(w, s, w > 2.5 and s == 0.0, 0.1 * w + s, 0.2 * w, None)
           for s in (0.0, 0.001) for w in (0.5, 1.5, 3.0)]
    fig = sweep_figure(pts)
    top, bottom = fig.axes
    assert fig._suptitle.get_text().startswith("Fig. 6-7 counterpart")
    assert top.get_ylabel() == r"MMSTD $\eta$ (deg)" and bottom.get_ylabel() == \
        r"MMSTD $\delta_a$ (deg)"
    assert bottom.get_xlabel() == "disturbance frequency (rad/s)"
    assert _legend_texts(top) == ["sigma = 0", "sigma = 0: left the envelope", "sigma = 0.001"]
    x_marks = top.get_lines()[1]
    assert list(x_marks.get_xdata()) == [3.0]


def test_thesis_numbers_and_file_stems():
    assert [thesis_figure("5-1b", k) for k in ("tracking", "parameters", "snapshots")] == \
        ["5-1b", "5-2", "5-3"]
    assert thesis_figure("6-1c", "vz") == "6-4" and thesis_figure("6-1b", "spectrum") == "6-3"
    assert thesis_figure("", "parameters") is None
    assert figure_stem("6-5", "fig6-1b_rd3") == "fig6-5_fig6-1b_rd3"
    with pytest.raises(ValueError, match="unknown figure kind 'bode'"):
        thesis_figure("6-1b", "bode")


def test_a_diverging_run_does_not_flatten_the_others(runs):
    rd1, base = runs
    wild = dataclasses.replace(base, z=base.z * 100.0, diverged=True, t_diverged=60.0,
                               reason="|q| > 1 rad/s")
    fig = tracking_figure([rd1, wild])
    (ax,) = fig.axes
    lo, hi = ax.get_ylim()
    z = np.concatenate([rd1.z[:, 0], rd1.z_cmd[:, 0]])
    assert lo <= z.min() and hi >= z.max()
    assert np.max(np.abs(wild.z)) > max(abs(lo), abs(hi))  # the diverging trace leaves the panel
    assert "baseline left the envelope" in _legend_texts(ax)
    assert "baseline: left the envelope at t = 60 s (|q| > 1 rad/s)" in fig._suptitle.get_text()
