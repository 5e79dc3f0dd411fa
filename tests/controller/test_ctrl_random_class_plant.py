"""The random plants of the class (2.2) (``plant_families.random_class_plant``): minimum
phase, relative degree r, matched uncertainty, the stated distribution."""

from __future__ import annotations

import numpy as np
import pytest
from vfa.controller.design.system_invariants import transmission_zeros
from vfa.controller.errors import PlantError
from vfa.controller.plants.plant_families import random_class_plant, relative_degree

ACT = {0: {}, 1: {"tau": 0.2}, 2: {"omega_n": 5.0, "zeta": 0.7},
       3: {"tau": 0.2, "omega_n": 5.0, "zeta": 0.7}}


def _unaugmented(P):
    """(A, B, C, Cz) without the integral-error states (the last d)."""
    d = P.Cz.shape[0]
    n, p = P.n - d, P.p - d
    return P.A[:n, :n], P.B[:n], P.C[:p, :n], P.Cz[:, :n]


@pytest.mark.parametrize("order", [0, 1, 2, 3])
@pytest.mark.parametrize("seed", [0, 1, 2, 7])
def test_minimum_phase_relative_degree_and_matching(order, seed):
    rp = random_class_plant(order, seed, **ACT[order])
    P = rp.design_plant()
    r = order + 1
    A, B, C, Cz = _unaugmented(P)
    m = B.shape[1]
    # relative degree r, uniform: C A^j B = 0 for j < r - 1, C A^(r-1) B of rank m
    assert relative_degree(P) == r and rp.relative_degree == r
    for j in range(r - 1):
        assert np.abs(C @ np.linalg.matrix_power(A, j) @ B).max() < 1e-12
    assert np.linalg.matrix_rank(Cz @ np.linalg.matrix_power(A, r - 1) @ B) == m
    # minimum phase: the square tracked channel's zeros (the airframe's; actuators add none)
    z = transmission_zeros(A, B, Cz)
    assert z.size == A.shape[0] - r * m and np.max(z.real) <= -0.1
    np.testing.assert_allclose(np.sort_complex(z),
                               np.sort_complex(transmission_zeros(rp.Ap, rp.Bp, rp.Cpz)),
                               atol=1e-7)
    # matching: A* - A and B* - B lie in span(B, AB, ..., A^(r-1) B) (uncertainty through
    # the airframe's input path)
    At, Bt, _, _ = _unaugmented(rp.true_plant())
    K = np.hstack([np.linalg.matrix_power(A, j) @ B for j in range(r)])
    rk = np.linalg.matrix_rank(K)
    assert np.linalg.matrix_rank(np.hstack([K, At - A, Bt - B])) == rk
    assert np.abs(At - A).max() > 1e-3            # the truth differs from the design plant
    # Lambda* diagonal in [0.2, 1], Theta* on the airframe states
    lam = np.diag(rp.Lambda)
    assert np.all((lam >= 0.2) & (lam <= 1.0)) and np.count_nonzero(rp.Lambda - np.diag(lam)) == 0
    assert rp.Theta.shape == (m, rp.Ap.shape[0])


def test_true_plant_at_nominal_uncertainty_is_the_design_plant():
    rp = random_class_plant(2, 3, **ACT[2])
    a, b = rp.design_plant(), rp.true_plant(np.eye(2), np.zeros((2, 4)))
    np.testing.assert_array_equal(a.A, b.A)
    np.testing.assert_array_equal(a.B, b.B)


def test_deterministic_in_seed_and_distinct_across_seeds():
    a, b = random_class_plant(1, 5, tau=0.2), random_class_plant(1, 5, tau=0.2)
    np.testing.assert_array_equal(a.Ap, b.Ap)
    np.testing.assert_array_equal(a.Lambda, b.Lambda)
    assert not np.allclose(a.Ap, random_class_plant(1, 6, tau=0.2).Ap)


def test_lambda_range_over_many_draws():
    """The stated law: Lambda* entries uniform on [0.2, 1] (mean 0.6)."""
    lam = np.concatenate([np.diag(random_class_plant(0, s).Lambda) for s in range(200)])
    assert lam.min() >= 0.2 and lam.max() <= 1.0
    assert abs(lam.mean() - 0.6) < 0.03


@pytest.mark.parametrize("kw, msg", [
    ({"inputs": 3, "outputs": 2}, "inputs m <= outputs p"),
    ({"lambda_low": 0.0}, "0 < lambda_low"),
])
def test_refuses_bad_sizes(kw, msg):
    with pytest.raises(PlantError, match=msg):
        random_class_plant(0, 0, **kw)


def test_order_zero_refuses_actuator_constants():
    with pytest.raises(PlantError, match="takes no actuator constants"):
        random_class_plant(0, 0, tau=0.1)
