"""Property tests: random non-square plants of uniform relative degree 2, 3, 4."""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from vfa.controller.design.certificates import check_spr
from vfa.controller.design.rd_certificate import certificate_exists, kyp_pieces
from vfa.controller.design.rd_general import design_rd
from vfa.controller.design.system_invariants import input_relative_degree
from vfa.controller.errors import AssumptionError
from vfa.controller.plants.plant import Plant


def random_rd_plant(seed: int, r: int) -> Plant:
    """Input normal form (3.14) with ``p - m`` extra outputs on (xi_r, eta), in random
    well-conditioned coordinates: uniform relative degree ``r``, ``C A^(r-1) B`` of full
    rank ``m`` with condition number <= 4 (nearly rank-deficient draws need eps ~ 1e6 and
    cannot be verified in double precision), generically minimal, no transmission zeros
    (non-square)."""
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 3))
    p = m + int(rng.integers(1, 3))
    k = p + int(rng.integers(0, 3))           # zero-dynamics states (room for squaring-up)
    n = r * m + k
    A = np.zeros((n, n))
    for i in range(r - 1):                    # xi_(i+1)' = xi_i + R_(i+1) xi_r
        A[(i + 1) * m:(i + 2) * m, i * m:(i + 1) * m] = np.eye(m)
    A[: r * m, (r - 1) * m: r * m] = rng.normal(size=(r * m, m))
    A[:m, r * m:] = rng.normal(size=(m, k))   # V
    A[r * m:, (r - 1) * m: r * m] = rng.normal(size=(k, m))   # U
    Z = rng.normal(size=(k, k))
    A[r * m:, r * m:] = Z - (max(np.linalg.eigvals(Z).real) + 0.5) * np.eye(k)
    B = np.zeros((n, m))
    B[:m] = np.eye(m)
    C = np.zeros((p, n))
    U, _ = np.linalg.qr(rng.normal(size=(p, m)))           # C A^(r-1) B = U diag(sv) V^T:
    V, _ = np.linalg.qr(rng.normal(size=(m, m)))           # well conditioned (cond <= 4)
    C[:, (r - 1) * m: r * m] = U @ np.diag(rng.uniform(0.5, 2.0, size=m)) @ V.T
    C[m:, r * m:] = rng.normal(size=(p - m, k))
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))          # well-conditioned coordinates
    T = Q * rng.uniform(0.5, 2.0, size=n)
    Ti = np.linalg.inv(T)
    return Plant(A=T @ A @ Ti, B=T @ B, C=C @ Ti)


@given(seed=st.integers(0, 2**31 - 1), r=st.sampled_from([2, 3, 4]))
def test_default_design_certifies_and_perturbation_is_detected(seed, r):
    P = random_rd_plant(seed, r)
    assert input_relative_degree(P.A, P.B, P.C) == (r,) * P.m
    try:
        d = design_rd(P, r)
    except AssumptionError:
        assume(False)  # e.g. a nearly uncontrollable random draw
        return
    assert d.spr.certified, d.spr.reason
    # independent re-check (plain numpy)
    Acl = P.A - d.L @ P.C
    assert np.linalg.eigvalsh(Acl.T @ d.P + d.P @ Acl).max() < 0
    assert np.linalg.eigvalsh(d.P).min() > 0
    assert np.allclose(d.P @ d.Bbar1, P.C.T @ d.S.T, atol=1e-7 * np.abs(P.C.T @ d.S.T).max())
    # squared-up system: Lemma 5.1 / 6.10 properties
    assert input_relative_degree(P.A, np.hstack([P.B, d.B_s1]), P.C) == \
        (r,) * P.m + (1,) * (P.p - P.m)
    assert np.all(d.zeros.real < 0)
    # perturbation 1: eps below the certifiable threshold -> no P at all, and D1's check
    # of the design's P fails
    pc = kyp_pieces(P.A, d.Bbar1, P.C)
    e_bad = d.eps_min_certified - 0.5 * abs(d.eps_min_certified) - 1e-3
    bad = d.L + (e_bad - d.eps) * d.Bbar1 @ d.S
    assert not certificate_exists(pc, e_bad)[0]
    assert not check_spr(P.A, bad, P.C, d.Bbar1, d.S, d.P).certified
    # perturbation 2: a random direction, growing until the certificate breaks
    rng = np.random.default_rng(seed + 1)
    E = rng.normal(size=d.L.shape)
    for t in np.logspace(-2, 6, 33):
        Lt = d.L + t * np.abs(d.L).max() * E
        c = check_spr(P.A, Lt, P.C, d.Bbar1, d.S, d.P)
        Acl = P.A - Lt @ P.C
        indep = np.linalg.eigvalsh(Acl.T @ d.P + d.P @ Acl).max() < 0
        assert c.certified == indep or abs(c.lyap_max_eig) < 1e-9 * np.abs(d.P).max()
        if not c.certified:
            break
    else:
        pytest.fail("a large perturbation of L kept the certificate")


@pytest.mark.parametrize("r", [2, 3, 4])
def test_wrong_relative_degree_is_refused(r):
    P = random_rd_plant(12345 + r, r)
    other = r + 1 if r < 4 else r - 1
    with pytest.raises(AssumptionError) as ei:
        design_rd(P, other)
    label = {2: "5.3", 3: "6.3"}.get(other, "7.3")
    assert ei.value.assumption == label
