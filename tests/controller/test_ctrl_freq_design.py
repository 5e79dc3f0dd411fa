"""Design analysis (Figs. 4-2, 4-3, 4-4, 4-8) and the ``vfa design`` summary.

Independent references: the phase of ``G(jw) = S_1 C (jw I - A + L C)^-1 B`` by a direct
solve, the transmission zeros as the finite generalized eigenvalues of the Rosenbrock
pencil (scipy), the LTR error from the loop gains of :mod:`vfa.controller.analysis.margins`.
"""

import json

import numpy as np
import pytest
import scipy.linalg as sla
from vfa.controller.analysis.closed_loop import spr_frequency_check
from vfa.controller.analysis.design_analysis import analyze_design
from vfa.controller.analysis.design_summary import RK4_REAL_LIMIT, design_summary
from vfa.controller.analysis.loop_gain import lqr_loop, observer_loop
from vfa.controller.analysis.margins import input_loop_margins
from vfa.controller.cli import run_design
from vfa.controller.design.designs import design_lqr, design_obltr, design_rd1
from vfa.controller.plants.plant import Plant
from vfa.controller.plants.thesis_plants import thesis_plant_4_44
from vfa.sim.cli import main

CH4 = dict(Q=[1, 1, 0.01, 0.01, 0.01], R=10, eps=10, shift=0.2, pshift=0.0, QI=80, rho=5)
OMEGA = np.logspace(-3, 4, 300)


@pytest.fixture(scope="module")
def rd1():
    return design_rd1(thesis_plant_4_44(), **CH4)


@pytest.fixture(scope="module")
def analysis(rd1):
    ob = design_obltr(thesis_plant_4_44(), Q=CH4["Q"], R=10, v=6e-4, Qv0=1, Rv0=1e4)
    return analyze_design(rd1, compare=(ob,), omega=OMEGA)


def _G(A, B, C, w):
    return np.array([(C @ np.linalg.solve(1j * x * np.eye(A.shape[0]) - A, B))[0, 0]
                     for x in w])


def test_spr_phase_figs_4_2_4_3(rd1, analysis):
    P = rd1.plant
    curves = {c.label: c for c in analysis.spr}
    assert set(curves) == {"rd1: L, nominal", "rd1: L_rho, nominal", "rd1: L, uncertain",
                           "rd1: L_rho, uncertain", "obltr: L_v, nominal",
                           "obltr: L_v, uncertain"}
    for label, Ae in (("rd1: L_rho, nominal", P.A), ("rd1: L_rho, uncertain", P.uncertain_A())):
        G = _G(Ae - rd1.L_rho @ P.C, P.B, rd1.S1 @ P.C, OMEGA)
        c = curves[label]
        np.testing.assert_allclose(c.phase_deg, np.degrees(np.angle(G)), atol=1e-9)
        np.testing.assert_allclose(c.magnitude, np.abs(G), rtol=1e-10)
        np.testing.assert_allclose(c.min_eig, 2 * G.real, rtol=1e-9, atol=1e-15)
        assert c.passes and np.max(np.abs(c.phase_deg)) < 90
    ref = spr_frequency_check(P.A - rd1.L_rho @ P.C, P.B, rd1.S1 @ P.C, OMEGA)
    assert ref.max_abs_phase_deg == pytest.approx(
        np.max(np.abs(curves["rd1: L_rho, nominal"].phase_deg)), abs=1e-9)


def _same_roots(a, b, rtol):
    """Every root of ``a`` has a root of ``b`` within ``rtol |b|`` (and the counts agree)."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.size == b.size
    for z in a:
        assert np.min(np.abs(b - z)) <= rtol * max(abs(z), 1.0), (z, b)


def test_pole_zero_map_fig_4_8(rd1, analysis):
    P = rd1.plant
    pz = {z.label: z for z in analysis.pole_zero}
    assert set(pz) == {"rd1: L_rho, nominal", "obltr: L_v, nominal"}
    A = P.A - rd1.L_rho @ P.C
    B, C = P.B, rd1.S1 @ P.C
    n = A.shape[0]
    M = np.block([[A, B], [C, np.zeros((1, 1))]])
    N = np.block([[np.eye(n), np.zeros((n, 1))], [np.zeros((1, n + 1))]])
    ev = sla.eigvals(M, N)
    zeros = ev[np.isfinite(ev)]
    z = pz["rd1: L_rho, nominal"]
    _same_roots(z.zeros, zeros, 1e-7)
    _same_roots(z.poles, np.linalg.eigvals(A), 1e-10)
    assert np.all(z.zeros.real < 0)  # minimum phase error model (Assumption 4.3)


def test_loop_gain_ltr_error_and_return_difference(rd1, analysis):
    P = rd1.plant
    Lb = observer_loop(P.A, P.B, P.C, rd1.K, rd1.L_rho).freqresp(OMEGA)[:, 0, 0]
    Ls = lqr_loop(P.A, P.B, rd1.K).freqresp(OMEGA)[:, 0, 0]
    assert set(analysis.loop_gain) == {"LQR", "rd1 (L_rho)", "obltr (L_v)"}
    np.testing.assert_allclose(analysis.ltr_error["rd1 (L_rho)"], np.abs(Lb - Ls) / np.abs(Ls),
                               rtol=1e-9)
    rs, rt = analysis.return_difference["rd1 (L_rho)"]
    np.testing.assert_allclose(rs, np.abs(1 + Lb), rtol=1e-10)
    np.testing.assert_allclose(rt, np.abs(1 + 1 / Lb), rtol=1e-10)
    # the margins are the refined minima of these curves
    assert analysis.margins.r_S <= rs.min() + 1e-12 and analysis.margins.r_S > rs.min() - 1e-3


def test_analysis_json_payload(analysis):
    doc = json.loads(json.dumps(analysis.to_dict(), allow_nan=False))
    assert [round(v, 1) for v in doc["margins"]["gm_db"]] == [-44.7, 42.2]
    assert round(doc["margins"]["pm_deg"], 1) == 59.5
    for who in (doc["gang_of_six"], doc["lqr"]["gang_of_six"]):
        assert {"Lu", "So", "To", "CSo", "PSi", "Si", "Ti", "So_int"} <= set(who)
        for tr in who.values():
            assert len(tr["omega"]) == len(tr["sigma_max"]) == len(tr["sigma_min"]) == 300
            assert all(a >= b for a, b in zip(tr["sigma_max"], tr["sigma_min"], strict=True))
    assert doc["lqr"]["margins"]["gm_db"][1] is None  # +inf -> null (Kalman: infinite GM)


def test_lqr_record_analysis_has_no_observer_parts():
    d = design_lqr(thesis_plant_4_44(), Q=CH4["Q"], R=10)
    a = analyze_design(d, omega=OMEGA)
    assert list(a.gang) == ["lqr"] and a.spr == [] and a.pole_zero == []
    assert a.margins.r_S == a.lqr_margins.r_S


def test_compare_with_a_design_of_another_plant_is_refused(rd1):
    other = Plant(A=-np.eye(2), B=np.ones((2, 1)), C=np.eye(2))
    with pytest.raises(ValueError, match="was made for another plant"):
        analyze_design(rd1, compare=(design_lqr(other, Q=[1, 1], R=1),))


def test_design_summary_lines(rd1):
    lines = design_summary(rd1)
    P = rd1.plant
    base = input_loop_margins(observer_loop(P.A, P.B, P.C, rd1.K, rd1.L_rho))
    assert lines[0] == ("rd1 design: certified (spr_L: certified, spr: certified, "
                        "spr_uncertain: certified)")
    assert lines[1].strip().startswith("eps = 10 (given; bound (4.22) 17.88")
    lo, hi = base.gm_db
    assert f"GM [{lo:.1f}, {hi:.1f}] dB, PM {base.pm_deg:.1f} deg" in lines[2]
    fast = np.max(np.abs(np.linalg.eigvals(P.A - rd1.L_rho @ P.C)))
    assert f"{-fast:.4g}" in lines[3] and f"{RK4_REAL_LIMIT / fast:.2g} s" in lines[3]


def test_vfa_design_prints_the_summary_and_quiet_silences_it(tmp_path, capsys):
    plant = tmp_path / "P.json"
    plant.write_text(json.dumps(thesis_plant_4_44().to_dict()))
    args = ["design", "rd1", "--plant", str(plant), "--out", str(tmp_path / "D.json")]
    args += [f"--param={k}={','.join(map(str, v)) if isinstance(v, list) else v}"
             for k, v in CH4.items()]
    assert main(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("rd1 design: certified") and out[-1].startswith("wrote ")
    assert any("margins at the plant input (baseline, L_rho): GM [-44.7, 42.2] dB" in s
               for s in out)
    assert main([*args, "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    doc = run_design("rd1", thesis_plant_4_44(), dict(CH4))
    assert json.loads((tmp_path / "D.json").read_text())["K"] == doc["K"]
