"""The design's shortcuts equal what they replace (issue 17): one SVD per conjugate pair in
the PBH test and only the closed right half-plane for stabilizability, the modal search grid
of the margins, the once-factorised Lyapunov equation (4.24) of the Q_I search."""

import numpy as np
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st
from vfa.controller.analysis.loop_gain import LoopGain, default_omega, observer_loop
from vfa.controller.analysis.margins import input_loop_margins
from vfa.controller.analysis.schur_response import ModalResponse
from vfa.controller.design.pbh import pbh_margins, uncontrollable_modes
from vfa.controller.design.spr_blocks import ZeroDynamicsLyapunov, lyapunov_PI


def _naive_pbh(A, B):
    """Every eigenvalue its own SVD (the definition)."""
    n = A.shape[0]
    scale = max(1.0, np.linalg.norm(np.hstack([A, B]), 2))
    lams = np.linalg.eigvals(A)
    return {complex(lam): float(np.linalg.svd(np.hstack([A - lam * np.eye(n), B]),
                                              compute_uv=False)[-1] / scale) for lam in lams}


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 9), st.integers(1, 3), st.integers(0, 2**31 - 1))
def test_pbh_margins_equal_one_svd_per_eigenvalue(n, m, seed):
    rng = np.random.default_rng(seed)
    A, B = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    if seed % 3 == 0:
        B[: n // 2] = 0.0  # some modes uncontrollable
    ref = _naive_pbh(A, B)
    got = pbh_margins(A, B)
    assert len(got) == len(ref)
    for lam, s in got:
        assert abs(s - ref[lam]) <= 1e-12 * max(1.0, ref[lam])
    unstable = [lam for lam, _ in pbh_margins(A, B, unstable_only=True)]
    assert unstable == [lam for lam, _ in got if lam.real >= 0]


def test_stabilizability_test_ignores_stable_uncontrollable_modes():
    A = np.diag([-1.0, 2.0, -3.0])
    B = np.array([[0.0], [0.0], [1.0]])
    assert uncontrollable_modes(A, B) == [-1.0 + 0j, 2.0 + 0j]
    assert uncontrollable_modes(A, B, unstable_only=True) == [2.0 + 0j]


def _observer_loop(n, seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n)) - 0.5 * np.sqrt(n) * np.eye(n)
    B, C = rng.normal(size=(n, 2)), rng.normal(size=(3, n))
    K = sla.solve_continuous_are(A, B, np.eye(n), np.eye(2))
    K = B.T @ K
    L = sla.solve_continuous_are(A.T, C.T, np.eye(n), np.eye(3)) @ C.T
    return observer_loop(A, B, C, K, L)


def test_modal_grid_equals_the_schur_response():
    loop = _observer_loop(12, 4)
    w = default_omega(loop)
    mod = loop.modal
    assert mod is not None
    G = mod.transfer(1j * w)
    H = loop.freqresp(w)
    assert np.abs(G - H).max() <= 1e-10 * np.abs(H).max()


def test_defective_or_ill_conditioned_loop_falls_back_to_schur():
    J = np.array([[-1.0, 1.0], [0.0, -1.0]])  # a Jordan block: no eigenvector basis
    loop = LoopGain(J, np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1)))
    assert ModalResponse.of(loop.A, loop.B, loop.C) is None
    assert loop.modal is None
    assert input_loop_margins(loop).r_S > 0


def test_margins_are_the_same_with_the_schur_grid(monkeypatch):
    from vfa.controller.analysis import schur_response as mg

    loop = _observer_loop(10, 7)
    fast = input_loop_margins(loop).to_summary()
    monkeypatch.setattr(mg, "MODAL_MAX_COND", 0.0)
    slow = input_loop_margins(LoopGain(loop.A, loop.B, loop.C, loop.D)).to_summary()
    assert fast == slow


def test_factorised_lyapunov_is_scipys_bit_for_bit():
    rng = np.random.default_rng(2)
    k = 30
    Z = rng.normal(size=(k, k)) - 2.0 * np.sqrt(k) * np.eye(k)
    M, N = np.eye(k), np.eye(k)
    zl = ZeroDynamicsLyapunov.of(Z, M, N)
    for q in (1e-4, 1.0, 80.0):
        P = sla.solve_continuous_lyapunov(Z.T, -q * np.eye(k))
        assert np.array_equal(zl.solve(q), 0.5 * (P + P.T))
        assert np.array_equal(lyapunov_PI(Z, M, N, q), zl.solve(q))
        R = zl.solve(q) @ Z + Z.T @ zl.solve(q) + q * np.eye(k)
        assert np.abs(R).max() <= 1e-10 * q * k


@settings(max_examples=15, deadline=None)
@given(st.integers(3, 40), st.integers(1, 4), st.integers(0, 2**31 - 1))
def test_iterative_pbh_equals_the_svd(n, m, seed):
    """Hessenberg + Givens + inverse iteration (used from 64 states on) against one dense SVD
    per eigenvalue: equal to rounding of ||[A, B]||, and to 1e-9 relative on every value."""
    from vfa.controller.design.pbh import pbh_sigma_min

    rng = np.random.default_rng(seed)
    A, B = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    if seed % 4 == 0:
        B[: n // 2] *= 1e-7  # nearly uncontrollable modes
    lams = np.linalg.eigvals(A)
    got = pbh_sigma_min(A, B, lams)
    want = np.array([np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)[-1]
                     for lam in lams])
    scale = np.linalg.norm(np.hstack([A, B]), 2)
    assert np.abs(got - want).max() <= 1e-14 * scale
    big = want > 1e-6 * scale
    assert np.all(np.abs(got - want)[big] <= 1e-9 * want[big])


def test_iterative_pbh_on_a_large_vfa_like_plant():
    from vfa.controller.bench import vfa_like_plant
    from vfa.controller.design.pbh import PBH_ITERATIVE_MIN_N

    P = vfa_like_plant(80)
    assert P.n >= PBH_ITERATIVE_MIN_N
    for A, B in ((P.A, P.B), (P.A.T, P.C.T)):
        got = dict(pbh_margins(A, B))
        ref = _naive_pbh(A, B)
        assert got.keys() == ref.keys()
        assert max(abs(got[k] - ref[k]) for k in got) <= 1e-14


def test_qi_search_with_the_linear_grid_equals_the_exact_grid(monkeypatch):
    """The Q_I search brackets its minimum on P_I(q I) = q P_I(I); with every grid point
    solved exactly it picks the same Q_I and bound (thesis plant (4.44) and a 42-state
    VFA-like plant)."""
    from scipy.optimize import minimize_scalar
    from vfa.controller.bench import vfa_like_plant
    from vfa.controller.design import spr_nominal
    from vfa.controller.design.designs import DESIGNS
    from vfa.controller.plants.thesis_plants import thesis_plant_4_44
    from vfa.controller.tables import TABLE_DESIGNS  # noqa: F401 (registers the designs)

    fast = spr_nominal.qi_minimising_eps_bound
    seen = []

    def both(*a):
        got = fast(*a)
        lyap = ZeroDynamicsLyapunov.of(a[1], a[4], a[5])

        def exact(q):
            return spr_nominal.eps_bound(*a, q, PI=lyap.solve(q))

        def f(lq):
            return exact(float(np.exp(lq))).eps_bar
        grid = np.linspace(np.log(1e-6), np.log(1e8), 57)
        vals = [f(g) for g in grid]
        i = int(np.argmin(vals))
        res = minimize_scalar(f, bounds=(grid[max(i - 1, 0)], grid[min(i + 1, 56)]),
                              method="bounded", options={"xatol": 1e-6})
        q = float(np.exp(res.x)) if res.fun <= vals[i] else float(np.exp(grid[i]))
        seen.append((got.QI, got.eps_bar, exact(q)))
        return got

    monkeypatch.setattr(spr_nominal, "qi_minimising_eps_bound", both)
    for P in (thesis_plant_4_44(), vfa_like_plant(40)):
        DESIGNS["rd1"](P)
    assert len(seen) == 2
    for qi, eps_bar, exact in seen:
        assert qi == exact.QI and eps_bar == exact.eps_bar
