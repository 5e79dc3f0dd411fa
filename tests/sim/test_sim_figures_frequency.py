"""Frequency-domain figures read back (Figs. 4-2, 4-3, 4-4, 4-8, 4-9, 4-6b/5-3/6-5, 6-4)."""

from __future__ import annotations

import numpy as np
import pytest
from vfa.controller.analysis.design_analysis import analyze_design
from vfa.controller.analysis.gang_of_six import GANG, GANG_TITLES
from vfa.controller.analysis.loop_gain import lqr_loop
from vfa.controller.design.designs import DESIGNS, design_lqr, design_rd1
from vfa.controller.plants.thesis_plants import thesis_plant_4_44
from vfa.controller.plants.vfa_plant import corrected_5_31
from vfa.sim.analysis.snapshot_analysis import analyze_snapshot
from vfa.sim.figures.frequency_figures import (
    gang_of_six_figure,
    loop_gain_figure,
    margins_text,
    pole_zero_figure,
    snapshots_figure,
    spr_phase_figure,
    vz_figure,
)
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.scenarios.scenario import load_scenario

CH4 = dict(Q=[1, 1, 0.01, 0.01, 0.01], R=10, eps=10, shift=0.2, pshift=0.0, QI=80, rho=5)
OMEGA = np.logspace(-3, 4, 200)


@pytest.fixture(scope="module")
def rd1():
    return design_rd1(thesis_plant_4_44(), **CH4)


@pytest.fixture(scope="module")
def analysis(rd1):
    return analyze_design(rd1, omega=OMEGA)


def _labels(ax):
    leg = ax.get_legend()
    return [] if leg is None else [t.get_text() for t in leg.get_texts()]


def test_gang_of_six_figure(rd1, analysis):
    fig = gang_of_six_figure(analysis)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in visible] == [GANG_TITLES[k] for k in (*GANG, "So_int")]
    assert fig._suptitle.get_text().startswith("Fig. 4-9 counterpart: gang of six, rd1 design "
                                               "(baseline GM [-44.7, 42.2] dB, PM 59.5 deg)")
    lu = visible[0]
    assert lu.get_xscale() == "log" and lu.get_ylabel() == "singular value (dB)"
    assert lu.get_xlabel() == "frequency (rad/s)"
    assert _labels(lu) == ["baseline: max", "LQR (full state): max"]  # SISO L_u: one sigma
    Ls = lqr_loop(rd1.plant.A, rd1.plant.B, rd1.K).freqresp(OMEGA)
    np.testing.assert_allclose(lu.get_lines()[1].get_ydata(), 20 * np.log10(np.abs(Ls[:, 0, 0])),
                               rtol=1e-10)
    so = visible[1]  # S_o is 2 x 2 (q, w_Az): max and min for both loops
    assert _labels(so) == ["baseline: max", "baseline: min", "LQR (full state): max",
                           "LQR (full state): min"]
    to = visible[2]  # T_o of a single-input loop has rank 1: its sigma_min (0) is not drawn
    assert _labels(to) == ["baseline: max", "LQR (full state): max"]


def test_loop_gain_figure_nyquist(analysis):
    fig = loop_gain_figure(analysis)
    nyq, ltr, rd = fig.axes
    assert nyq.get_title() == r"Nyquist of $L_u(j\omega)$"
    assert _labels(nyq) == ["LQR", "rd1 (L_rho)", "unit circle around -1"]
    lqr = nyq.get_lines()[0]
    L = analysis.loop_gain["LQR"][:, 0, 0]
    np.testing.assert_allclose(lqr.get_xdata(), L.real)
    np.testing.assert_allclose(lqr.get_ydata(), L.imag)
    circle = [ln for ln in nyq.get_lines() if ln.get_label() == "unit circle around -1"][0]
    np.testing.assert_allclose(np.hypot(circle.get_xdata() + 1, circle.get_ydata()), 1.0)
    assert ltr.get_yscale() == "log" and ltr.get_xlabel() == "frequency (rad/s)"
    assert rd.get_ylabel() == "minimum singular value"
    assert len(rd.get_lines()) == 4  # sigma_min(I + L), sigma_min(I + L^-1), two loops
    title = fig._suptitle.get_text()
    assert "baseline " + margins_text(analysis.margins) in title
    assert "LQR " + margins_text(analysis.lqr_margins) in title


def test_spr_phase_figures(analysis):
    fig = spr_phase_figure(analysis)
    mag, ph = fig.axes
    assert fig._suptitle.get_text().startswith("Fig. 4-2 counterpart")
    assert ph.get_ylabel() == "phase of G (deg)" and mag.get_ylabel() == "|G| (dB)"
    bounds = sorted(ln.get_ydata()[0] for ln in ph.get_lines() if ln.get_linestyle() == "--")
    assert bounds == [-90, 90]
    assert _labels(mag) == ["rd1: L, nominal: SPR condition holds",
                            "rd1: L_rho, nominal: SPR condition holds"]
    fig3 = spr_phase_figure(analysis, uncertain=True)
    assert fig3._suptitle.get_text().startswith("Fig. 4-3 counterpart")
    assert all(t.endswith("uncertain: SPR condition holds") for t in _labels(fig3.axes[0]))


def test_pole_zero_figure(analysis):
    fig = pole_zero_figure(analysis)
    full, zoom = fig.axes
    pz = analysis.pole_zero[0]
    poles, zeros = full.get_lines()[:2]
    np.testing.assert_allclose(np.sort(poles.get_xdata()), np.sort(pz.poles.real))
    assert len(zeros.get_xdata()) == len(pz.zeros) == 4
    assert zoom.get_xlim()[0] == -15.0 and zoom.get_title() == "zoom: |s| <= 15 rad/s"


def test_lqr_design_has_no_spr_or_pole_zero_figure():
    a = analyze_design(design_lqr(thesis_plant_4_44(), Q=CH4["Q"], R=10), omega=OMEGA)
    with pytest.raises(ValueError, match="no nominal SPR error model"):
        spr_phase_figure(a)
    with pytest.raises(ValueError, match="no error model"):
        pole_zero_figure(a)


@pytest.fixture(scope="module")
def snaps():
    sc = load_scenario("fig4-5b")
    law = build_controller(sc, "rd1")
    plant = build_plant(sc)
    x1 = law.pack({**law.unpack(law.initial_state()), "Lambda": [[3.0]]})
    return [analyze_snapshot(plant, law, law.initial_state(), "t=0", 0.0, OMEGA),
            analyze_snapshot(plant, law, x1, "t=50", 50.0, OMEGA)]


def test_snapshots_and_vz_figures(snaps):
    fig = snapshots_figure(snaps, "4-6b", "fig4-5b, rd1")
    visible = [ax for ax in fig.axes if ax.get_visible()]
    titles = [ax.get_title() for ax in visible]
    assert titles[:3] == [GANG_TITLES["Lu"], GANG_TITLES["So"], GANG_TITLES["So_z"]]
    assert titles[-2:] == [r"return difference $\sigma_{min}(I + L_u)$",
                           "frozen closed-loop poles (Re >= -15 shown)"]
    head = fig._suptitle.get_text()
    assert head.startswith("Fig. 4-6b counterpart: frozen-parameter snapshots, fig4-5b, rd1")
    for s in snaps:
        assert f"{s.label}: {margins_text(s.margins)}" in head
    poles = visible[-1]
    assert [ln.get_label().split(":")[0] for ln in poles.get_lines()[:2]] == ["t=0", "t=50"]
    np.testing.assert_allclose(poles.get_lines()[0].get_xdata(), snaps[0].poles.real)
    vz = vz_figure(snaps, "fig4-5b, rd1")
    (ax,) = vz.axes
    assert ax.get_ylabel() == "|V_z / delta_e| (dB, (ft/s) / rad)"
    assert _labels(ax) == ["t=0", "t=50"]


def test_mimo_design_figures_use_singular_values_and_hermitian_part():
    a = analyze_design(DESIGNS["rd2"](corrected_5_31()), omega=OMEGA)
    nyq = loop_gain_figure(a).axes[0]
    assert nyq.get_title() == "$L_u$ singular values"
    assert _labels(nyq) == ["LQR: max", "LQR: min", "rd2 (L): max", "rd2 (L): min"]
    mag, herm = spr_phase_figure(a).axes
    assert herm.get_ylabel() == r"$\lambda_{min}(G + G^H)$" and herm.get_yscale() == "symlog"
    np.testing.assert_allclose(herm.get_lines()[0].get_ydata(), a.spr[0].min_eig)
    assert _labels(herm) == ["rd2: L, nominal", "SPR needs > 0"]
