"""Model reduction (Appendix C): unstable/stable split, minimal realization, balanced
truncation with its a-priori error bound, residualization (C.69), modal frequency response."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from vfa.controller.reduction.balanced import (
    LinearSystem,
    ModalResponse,
    balanced_reduction,
    hankel_singular_values,
    minimal,
    observable_states,
    sigma_bounds,
    stable_unstable_split,
    without_unobservable,
)

W = np.logspace(-3, 3, 300)


def _random_system(seed: int, n: int = 12, m: int = 2, p: int = 3, n_unstable: int = 2):
    rng = np.random.default_rng(seed)
    poles = np.concatenate([-np.logspace(-1, 2, n - n_unstable),
                            rng.uniform(0.05, 0.5, n_unstable)])
    T = rng.normal(size=(n, n))
    A = T @ np.diag(poles) @ np.linalg.inv(T)
    return LinearSystem(A, rng.normal(size=(n, m)), rng.normal(size=(p, n)),
                        rng.normal(size=(p, m)))


def _hinf_on_grid(a: LinearSystem, b: LinearSystem) -> float:
    return float(np.linalg.svd(a.freqresp(W) - b.freqresp(W), compute_uv=False)[:, 0].max())


def test_split_is_an_exact_additive_decomposition():
    sys = _random_system(0)
    st_, un, T = stable_unstable_split(sys)
    assert np.linalg.eigvals(st_.A).real.max() < 0
    assert np.sort(np.linalg.eigvals(un.A).real).tolist() == pytest.approx(
        np.sort(np.linalg.eigvals(sys.A).real)[-2:].tolist(), rel=1e-9)
    G = sys.freqresp(W)
    assert np.abs(st_.freqresp(W) + un.freqresp(W) - G).max() <= 1e-9 * np.abs(G).max()
    assert T.shape == (sys.n, sys.n)


@settings(max_examples=10)
@given(seed=st.integers(0, 10_000), order=st.integers(2, 8))
def test_truncation_error_within_twice_the_tail_of_hankel_values(seed, order):
    """||G - G_r||_inf <= 2 sum of the discarded Hankel singular values (the unstable part
    is kept exactly, so the bound is that of the stable part)."""
    sys = _random_system(seed)
    red = balanced_reduction(sys, order=order)
    assert red.n_unstable == 2 and red.reduced.n == order
    tail = 2 * red.hsv[order - 2:].sum()
    assert _hinf_on_grid(sys, red.reduced) <= tail * (1 + 1e-8) + 1e-12
    assert np.all(np.diff(red.hsv) <= 1e-12 * red.hsv[0])


def test_residualization_keeps_the_dc_gain_and_truncation_does_not():
    sys = _random_system(1, n_unstable=0)
    G0 = sys.C @ np.linalg.solve(-sys.A, sys.B) + sys.D
    res = balanced_reduction(sys, order=3, method="residualize").reduced
    tr = balanced_reduction(sys, order=3, method="truncate").reduced
    dc = lambda s: s.C @ np.linalg.solve(-s.A, s.B) + s.D  # noqa: E731
    assert np.abs(dc(res) - G0).max() <= 1e-9 * np.abs(G0).max()
    assert np.abs(dc(tr) - G0).max() > 1e-6 * np.abs(G0).max()
    assert np.abs(res.D - sys.D).max() > 0          # (C.69): a direct term appears


def test_minimal_and_structural_observability_drop_what_cannot_be_seen_or_reached():
    A = np.diag([-1.0, -2.0, -3.0])
    B = np.array([[1.0], [1.0], [0.0]])          # mode -3 uncontrollable
    C = np.array([[1.0, 0.0, 1.0]])              # mode -2 unobservable
    r = minimal(LinearSystem(A, B, C, [[0.0]]))
    assert r.n == 1 and np.linalg.eigvals(r.A)[0] == pytest.approx(-1.0)
    chain = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # x1 <- x0, x2 <- x1
    assert observable_states(chain, np.array([[1.0, 0.0, 0.0]])).tolist() == [0]
    sys, keep = without_unobservable(LinearSystem(chain, np.ones((3, 1)), [[0.0, 1.0, 0.0]],
                                                  [[0.0]]))
    assert keep.tolist() == [0, 1] and sys.n == 2


def test_modal_response_and_sigma_bounds_equal_the_direct_ones():
    sys = _random_system(2)
    G = sys.freqresp(W)
    assert np.abs(ModalResponse(sys)(W) - G).max() <= 1e-9 * np.abs(G).max()
    smax, smin = sigma_bounds(sys, W)
    sv = np.linalg.svd(G, compute_uv=False)
    assert np.allclose(smax, sv[:, 0], rtol=1e-9) and np.allclose(smin, sv[:, -1], rtol=1e-8)


def test_hsv_cutoff_and_refusals():
    sys = _random_system(3)
    hsv = hankel_singular_values(stable_unstable_split(sys)[0])
    red = balanced_reduction(sys, hsv_cutoff=float(hsv[4]))
    assert red.n_stable == 4 and red.reduced.n == 6
    with pytest.raises(ValueError, match="method must be one of"):
        balanced_reduction(sys, order=4, method="hankel")
    with pytest.raises(ValueError, match="below the 2 unstable modes"):
        balanced_reduction(sys, order=1)
    with pytest.raises(ValueError, match="exactly one of order"):
        balanced_reduction(sys)
