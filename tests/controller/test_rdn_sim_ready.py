"""Gain-table designs are simulation-ready: certified, moderate observers, good baseline loops.

Documented in controller/NOTES.md, "Table designs for simulation":
- every table design's SPR/KYP certificate verifies (re-checked here from the JSON record);
- fastest observer pole ``max |Re eig(A - L C)| <= OBSERVER_POLE_MAX`` (the fixed-step RK4
  simulator with dt = 0.005 s is stable for ``|lambda dt| < 2.78``, i.e. 556 rad/s);
- the nominal baseline closed loop (linear design plant + observer-based ``u = -K x_m``)
  is stable, with return-difference input margins above ``GM_FLOOR_DB`` / ``PM_FLOOR_DEG``;
- on the thesis' own linearization (2.12) ((5.31)/(6.89) corrected) the rd3 table design
  and the rd2 "margin-first" design have the thesis' lower GM (Figs. 5-3, 6-5) and
  somewhat smaller PM / upper GM; the rd2 table K trades margin for speed (floors kept).
"""

import json

import numpy as np
import pytest
from vfa.controller.analysis.loop_gain import observer_loop
from vfa.controller.analysis.margins import return_difference_margins
from vfa.controller.design.designs import DESIGNS
from vfa.controller.design.rd_certificate import certificate_exists, kyp_pieces
from vfa.controller.design.rd_spr_pair import output_weights
from vfa.controller.plants.vfa_plant import (
    corrected_5_31,
    corrected_6_89,
    thesis_2_12,
    vfa_design_plant,
)
from vfa.controller.tables import (
    BRYSON_MAX,
    TABLE_PARAMS,
    bryson_weights,
    build_tables,
    table_params,
)

#: Documented bound on the fastest observer pole (rad/s).
OBSERVER_POLE_MAX = 400.0
#: Documented floor of the baseline return-difference margins on the default grid.
GM_FLOOR_DB = 6.0
PM_FLOOR_DEG = 30.0


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    import vfa.model as model
    from vfa.model.grid import write_trim_grid

    m = model.build_model("thesis")
    # corners of the default grid (eta0 10..12 deg, etadot0 -0.2..0.2 deg/s)
    g = model.trim_grid(m, eta0_deg=[10.0, 12.0], etadot0_deg_s=[-0.2, 0.2])
    path = write_trim_grid(tmp_path_factory.mktemp("grid") / "trim_grid.json", m, g)
    return build_tables(json.loads(path.read_text()))


def _arr(d, key):
    return np.array(d[key], dtype=float)


def _pieces(d):
    pl = d["plant"]
    A, B, C = _arr(pl, "A"), _arr(pl, "B"), _arr(pl, "C")
    L = _arr(d, "L_rho") if d["kind"] == "rd1" else _arr(d, "L")
    return A, B, C, _arr(d, "K"), L, _arr(d, "S"), _arr(d, "P"), _arr(d, "Bbar1")


def _designs(tables):
    for pt in tables["points"]:
        for name, d in pt["designs"].items():
            yield (pt["eta0_deg"], pt["etadot0_deg_s"], name), d


def test_table_designs_are_certified(tables):
    """Independent re-check of the KYP certificate from the JSON record."""
    assert len(tables["points"]) == 4
    for where, d in _designs(tables):
        A, B, C, K, L, S, P, Bb = _pieces(d)
        assert d["spr"]["certified"], where
        assert np.min(np.linalg.eigvalsh(0.5 * (P + P.T))) > 0, where
        assert np.linalg.norm(P @ Bb - (S @ C).T) <= 1e-8 * np.linalg.norm(P), where
        Acl = A - L @ C
        assert np.max(np.linalg.eigvalsh(Acl.T @ P + P @ Acl)) < 0, where
        SCB = S @ C @ Bb
        assert np.allclose(SCB, SCB.T, atol=1e-9 * np.abs(SCB).max()), where
        assert np.min(np.linalg.eigvalsh(0.5 * (SCB + SCB.T))) > 0, where


def test_observer_poles_within_documented_bound(tables):
    worst = {}
    for where, d in _designs(tables):
        A, B, C, K, L, *_ = _pieces(d)
        ev = np.linalg.eigvals(A - L @ C)
        assert np.max(ev.real) < 0, where
        fastest = float(np.max(np.abs(ev.real)))
        worst[where[2]] = max(worst.get(where[2], 0.0), fastest)
        assert fastest <= OBSERVER_POLE_MAX, (where, fastest)
    assert set(worst) == {"rd1", "rd2", "rd3"}


def test_baseline_closed_loop_stable_with_margins(tables):
    for where, d in _designs(tables):
        A, B, C, K, L, *_ = _pieces(d)
        n = A.shape[0]
        Acl = np.block([[A, -B @ K], [L @ C, A - B @ K - L @ C]])     # u = -K x_m
        assert np.max(np.linalg.eigvals(Acl).real) < 0, where
        assert Acl.shape == (2 * n, 2 * n)
        mg = return_difference_margins(observer_loop(A, B, C, K, L))
        assert mg.gm_db[0] <= -GM_FLOOR_DB and mg.gm_db[1] >= GM_FLOOR_DB, (where, mg.gm_db)
        assert mg.pm_deg >= PM_FLOOR_DEG, (where, mg.pm_deg)


def test_eps_is_the_recorded_multiple_of_the_exact_threshold(tables):
    """eps_rule = "min_certified": eps = factor x e_min, and no certificate below e_min."""
    for where, d in _designs(tables):
        if d["kind"] == "rd1":
            e_min, eps = d["params"]["eps_min_certified"], d["params"]["eps"]
            factor = TABLE_PARAMS["rd1"]["eps_factor"]
            assert d["params"]["eps_rule"].startswith("min_certified"), where
        else:
            e_min, eps, factor = d["eps_min_certified"], d["eps"], d["eps_margin"]
            assert d["eps_rule"] == "certificate-search", where
            assert d["params"]["eps_rule"] == "min_certified"
        assert e_min > 1 and eps == pytest.approx(factor * e_min, rel=1e-12), where
        A, B, C, K, L, S, P, Bb = _pieces(d)
        pc = kyp_pieces(A, Bb, C, float(d["params"]["shift"]), S=S)
        assert certificate_exists(pc, 1.001 * e_min)[0], where
        assert not certificate_exists(pc, 0.999 * e_min)[0], where


def test_output_weights_give_weighted_transpose_S(tables):
    """S = (C Bbar^1)^T D^2 with d_i = 1 / ||row_i(C Bbar^1)||."""
    for where, d in _designs(tables):
        A, B, C, K, L, S, P, Bb = _pieces(d)
        CB = C @ Bb
        dv = 1.0 / np.linalg.norm(CB, axis=1)
        assert np.allclose(output_weights(C, Bb, "rows"), dv)
        np.testing.assert_allclose(S, CB.T @ np.diag(dv**2), rtol=1e-10, atol=1e-12)
        DCB = np.diag(dv) @ CB
        # the normalised C Bbar^1 is better conditioned than in the thesis' units
        assert np.linalg.cond(DCB) < min(2.5, np.linalg.cond(CB)), where


#: The "margin-first" Bryson set of controller/NOTES.md (reproduces Figs. 5-3 / 6-5 margins).
MARGIN_FIRST = {"w_eta": 1.0, "w_Az": 31.6, "other": 10.0, "u": 0.1}


@pytest.mark.parametrize("name, bryson, thesis_gm_lo, thesis_gm_hi, thesis_pm",
                         [("rd2", MARGIN_FIRST, -15.7, 27.1, 57.1),
                          ("rd3", None, -14.8, 13.2, 47.9)])
def test_margins_vs_thesis_on_the_printed_linearization(name, bryson, thesis_gm_lo,
                                                        thesis_gm_hi, thesis_pm):
    """(5.31)/(6.89) corrected against Figs. 5-3 / 6-5.

    rd3 with its table parameters: the lower GM matches the thesis within 3 dB; PM and
    upper GM are lower (by up to 15 deg / 15 dB) because the table K is tuned for tracking
    speed. rd2's table K is faster still (``BRYSON_MAX_RD2``, next test), so the thesis'
    rd2 margins are checked with the "margin-first" set ([-26.5, 20.8] dB, 54.1 deg
    against [-15.7, 27.1] dB, 57.1 deg printed)."""
    P = corrected_5_31() if name == "rd2" else corrected_6_89()
    override = None
    if bryson is not None:
        Q, R = bryson_weights(P.state_names, P.m, bryson)
        override = {"Q": Q, "R": R}
    d = DESIGNS[name](P, **table_params(name, P, override))
    assert d.spr.certified
    mg = return_difference_margins(observer_loop(P.A, P.B, P.C, d.K, d.L))
    if bryson is None:
        assert mg.gm_db[0] == pytest.approx(thesis_gm_lo, abs=3.0)
    else:  # margin-first: lower GM wider than printed
        assert mg.gm_db[0] <= thesis_gm_lo
    assert thesis_pm - 15.0 <= mg.pm_deg <= thesis_pm
    assert 9.0 <= mg.gm_db[1] <= thesis_gm_hi
    # and our own numbers, pinned (the windows above are the thesis comparison)
    ours = {"rd2": (-26.49, 20.84, 54.08), "rd3": (-13.44, 10.03, 40.05)}[name]
    np.testing.assert_allclose([*mg.gm_db, mg.pm_deg], ours, atol=0.05)
    assert np.max(np.abs(np.linalg.eigvals(P.A - d.L @ P.C).real)) <= OBSERVER_POLE_MAX


def _settling_5pct(P, K, L, t_end=200.0):
    """5 % settling times (eta 1 deg step, A_z 0.5 ft/s^2 step; both outputs within 5 % of
    the step of their own channel) of the nominal observer-based loop u = -K x_m."""
    import control as ct

    Acl = np.block([[P.A, -P.B @ K], [L @ P.C, P.A - P.B @ K - L @ P.C]])
    sys = ct.ss(Acl, np.vstack([P.Bz, P.Bz]), np.hstack([P.Cz, 0 * P.Cz]), 0)
    t = np.linspace(0.0, t_end, 2001)
    steps, tol = [np.radians(1.0), 0.5], [np.radians(0.05), 0.025]
    out = []
    for j in range(2):
        u = np.zeros((2, t.size))
        u[j] = steps[j]
        y = ct.forced_response(sys, t, u).outputs
        late = [t[np.nonzero(np.abs(y[i] - (steps[j] if i == j else 0.0)) > tol[i])[0]]
                for i in range(2)]
        out.append(max((float(v[-1]) if v.size else 0.0) for v in late))
    return out


def test_rd2_table_K_is_faster_than_the_default_and_keeps_the_margin_floor(tmp_path):
    """``BRYSON_MAX_RD2`` (the rd2 / chapter-5 baseline K): on the reference trim the
    observer loop settles eta and A_z steps >= 3x faster than with ``BRYSON_MAX``, both
    within the shortest (30 s) command segment of the Fig. 5-1 scenarios (measured 19 s /
    12 s against 74 s / 77 s), and its margins keep
    the floors (the full-grid check is ``test_baseline_closed_loop_stable_with_margins``)."""
    import vfa.model as model
    from vfa.controller.plants.vfa_plant import plant_from_trim_point
    from vfa.model.grid import write_trim_grid

    m = model.build_model("thesis")
    g = model.trim_grid(m, eta0_deg=[10.0], etadot0_deg_s=[0.0])
    path = write_trim_grid(tmp_path / "trim_grid.json", m, g)
    P = plant_from_trim_point(json.loads(path.read_text())["points"][0], "first")
    d = DESIGNS["rd2"](P, **table_params("rd2", P))
    Q, R = bryson_weights(P.state_names, P.m, BRYSON_MAX)
    d0 = DESIGNS["rd2"](P, **table_params("rd2", P, {"Q": Q, "R": R}))
    fast, slow = _settling_5pct(P, d.K, d.L), _settling_5pct(P, d0.K, d0.L)
    assert max(fast) <= 30.0, fast
    assert min(slow) >= 3.0 * max(fast), (fast, slow)
    mg = return_difference_margins(observer_loop(P.A, P.B, P.C, d.K, d.L))
    assert mg.gm_db[0] <= -GM_FLOOR_DB and mg.gm_db[1] >= GM_FLOOR_DB, mg.gm_db
    assert mg.pm_deg >= PM_FLOOR_DEG, mg.pm_deg
    # the speed limit: the non-minimum-phase transmission zero of u -> (eta, A_z), on the
    # model's linearization and on the printed (2.12)
    import control as ct

    for plant, where in ((P, 0.413), (vfa_design_plant(*thesis_2_12(), V0=30.0,
                                                      actuator="first"), 0.131)):
        n = plant.n - 2
        zs = ct.zeros(ct.ss(plant.A[:n, :n], plant.B[:n], plant.Cz[:, :n], np.zeros((2, 2))))
        rhp = zs[zs.real > 0]
        assert rhp.size == 1 and abs(rhp[0].imag) < 1e-9
        assert rhp[0].real == pytest.approx(where, abs=0.002)


def test_thesis_defaults_are_not_simulation_ready():
    """The reason for the table parameters: with the design functions' thesis defaults the
    observers are far too fast for dt = 0.005 s (rd1 via the (4.22) bound, rd3 via the
    ft/s^2 w_Az output)."""
    P1 = vfa_design_plant(*thesis_2_12(), V0=30.0)
    d1 = DESIGNS["rd1"](P1, margins=False)
    P3 = corrected_6_89()
    d3 = DESIGNS["rd3"](P3, eps_margin=1.1)
    for P, L in ((P1, d1.L_rho), (P3, d3.L)):
        assert np.max(np.abs(np.linalg.eigvals(P.A - L @ P.C).real)) > 2.78 / 0.005
