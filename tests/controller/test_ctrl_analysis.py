"""Analysis helpers: snapshot loop gain vs (C.48), gang of six identities, LTR observer."""

import numpy as np
from vfa.controller.analysis.closed_loop import observer_controller, snapshot
from vfa.controller.analysis.gang_of_six import gang_of_six
from vfa.controller.analysis.loop_gain import observer_loop
from vfa.controller.analysis.margins import input_loop_margins
from vfa.controller.design.lqr import design_lqr, ltr_observer
from vfa.controller.plants.thesis_plants import thesis_plant_4_43

LQR = dict(Q=[1, 1, 0.01, 0.01, 0.01], R=10)


def test_gang_of_six_consistent_with_observer_loop():
    P = thesis_plant_4_43()
    K = design_lqr(P, **LQR, margins=False).K
    L, _ = ltr_observer(P.A, P.B, P.C, q=100.0)
    ctrl = observer_controller(P.A, P.B, P.C, K, L)
    w = np.logspace(-2, 2, 7)
    g6 = gang_of_six(P.A, P.B, P.C, ctrl, w)
    Lu = observer_loop(P.A, P.B, P.C, K, L).freqresp(w)[:, 0, 0]
    np.testing.assert_allclose(g6["Lu"], np.abs(Lu), rtol=1e-9)
    np.testing.assert_allclose(g6["Si"], 1 / np.abs(1 + Lu), rtol=1e-9)
    np.testing.assert_allclose(g6["Ti"], np.abs(Lu) / np.abs(1 + Lu), rtol=1e-9)
    snap = snapshot(P.A, P.B, P.C, ctrl)
    assert snap.stable
    # snapshot margins are those of the same loop
    ref = input_loop_margins(observer_loop(P.A, P.B, P.C, K, L))
    assert abs(snap.margins.r_S - ref.r_S) < 1e-9


def test_ltr_observer_recovers_lqr_margins():
    P = thesis_plant_4_43()
    lq = design_lqr(P, **LQR)
    w = np.logspace(-2, 1, 30)
    ref = lq.margins
    errs = []
    for q in (1.0, 30.0, 1000.0):
        L, _ = ltr_observer(P.A, P.B, P.C, q=q)
        Lu = observer_loop(P.A, P.B, P.C, lq.K, L).freqresp(w)[:, 0, 0]
        errs.append(np.abs(Lu - _lqr_fr(P, lq.K, w)).max())
    assert errs[2] < errs[1] < errs[0]
    L, _ = ltr_observer(P.A, P.B, P.C, q=1000.0)
    mg = input_loop_margins(observer_loop(P.A, P.B, P.C, lq.K, L))
    assert abs(mg.classical.pm_deg - ref.classical.pm_deg) < 2.0


def _lqr_fr(P, K, w):
    return np.array([(K @ np.linalg.solve(1j * wi * np.eye(P.n) - P.A, P.B))[0, 0] for wi in w])


def test_lemma_4_6_ltr_as_eps_grows():
    """Lemma 4.6 i): L_u(s) -> L_u*(s) pointwise as eps -> inf (same K, L from (4.20))."""
    from vfa.controller.design.designs import design_rd1

    P = thesis_plant_4_43()
    w = np.logspace(-2, 2, 25)
    errs = []
    for eps in (20.0, 200.0, 2000.0):
        d = design_rd1(P, **LQR, eps=eps, shift=0.2, pshift=0.0, QI=80, margins=False)
        Lu = observer_loop(P.A, P.B, P.C, d.K, d.L).freqresp(w)[:, 0, 0]
        ref = _lqr_fr(P, d.K, w)
        errs.append(np.max(np.abs(Lu - ref) / np.abs(ref)))
    assert errs[2] < errs[1] < errs[0]
    assert errs[2] < 0.05 * errs[0]
