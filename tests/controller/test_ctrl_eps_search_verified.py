"""The eps search reports only an eps whose certificate it built and verified (issue 24, 3.5).

Before: the search took 1.1 x the bounded-real threshold without building its certificate;
on the (2.12) VFA plant with third-order actuators (rd4, default filter) the threshold is
3.389 and the design then died at eps = 3.728 with "bounded-real Riccati equation has no
solution" (the Hamiltonian Schur CARE fails there; a Newton/Lyapunov solver now builds it).
"""

from __future__ import annotations

import numpy as np
import pytest
from vfa.controller.design.certificates import SPRCertificate, check_spr
from vfa.controller.design.rd_certificate import _care_W, _newton_W, kyp_pieces, min_certifiable_eps
from vfa.controller.design.rd_eps import VERIFY_FACTORS, choose_eps
from vfa.controller.design.rd_general import design_rd
from vfa.controller.design.rd_operators import filter_coefficients, input_paths
from vfa.controller.design.rd_spr_pair import square_up_rd
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant_families import actuated_family
from vfa.controller.plants.vfa_plant import thesis_2_12, vfa_design_plant


def _pieces(r=3, seed=0):
    P = actuated_family(r - 1, seed=seed)
    coeffs = filter_coefficients(None, r)
    B1 = input_paths(P.A, P.B, coeffs)[0]
    sq = square_up_rd(P.A, P.B, P.C, coeffs, r)
    return kyp_pieces(P.A, np.hstack([B1, sq.B_s1]), P.C)


def _cert(ok: bool) -> SPRCertificate:
    return SPRCertificate(certified=ok, lyap_max_eig=-1.0 if ok else 1.0, kyp_residual=0.0,
                          p_min_eig=1.0, p_sym_residual=0.0, observer_max_re=-1.0,
                          uncertain=False, reason="" if ok else "lambda_max = 1")


def test_search_returns_only_a_checked_eps():
    pc = _pieces()
    e_min = min_certifiable_eps(pc)
    e0 = max(e_min, 0.0) + 0.1 * max(abs(e_min), 1.0)
    calls = []

    def certify(e):      # the first candidate cannot be built, the second does not verify
        calls.append(e)
        if e < 1.2 * e0:
            raise DesignError(f"eps = {e:g}: bounded-real Riccati equation has no solution")
        return _cert(e > 1.7 * e0)

    eps, rule, e_min2 = choose_eps(pc, None, None, certify, rule="min_certified")
    assert e_min2 == e_min
    assert eps in calls and certify(eps).certified
    assert eps == pytest.approx(VERIFY_FACTORS[2] * e0)
    assert rule == "certificate-search (x2 for numerical verification)"


def test_search_that_verifies_nothing_says_so():
    pc = _pieces()
    with pytest.raises(DesignError) as ei:
        choose_eps(pc, None, None, lambda e: _cert(False), rule="min_certified")
    msg = str(ei.value)
    assert "bounded-real test" in msg and "no certificate could be built and verified" in msg
    assert msg.count(",") >= len(VERIFY_FACTORS) - 1      # every eps tried is named


def test_vfa_rd4_default_certifies_at_the_reported_eps():
    """The Hamiltonian-Schur CARE fails here for every delta (eigenvalue cluster at the
    filter roots -1, uncontrollable modes); Newton's method builds the certificate."""
    P = vfa_design_plant(*thesis_2_12(), 30.0, actuator="third")
    d = design_rd(P, 4)
    assert d.eps_rule == "certificate-search"
    assert d.eps_min_certified == pytest.approx(3.389, abs=1e-3)
    assert d.eps == pytest.approx(1.1 * d.eps_min_certified, rel=1e-12)
    again = check_spr(P.A, d.L, P.C, d.Bbar1, d.S, d.P)    # independent re-check
    assert d.spr.certified and again.certified and again.lyap_max_eig < 0


def test_newton_riccati_equals_the_schur_solution():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 6))
    A -= (np.max(np.linalg.eigvals(A).real) + 1.0) * np.eye(6)
    B = 0.3 * rng.normal(size=(6, 2))
    Q = np.eye(6)
    W_schur, W_newton = _care_W(A, B, Q), _newton_W(A, B, Q)
    assert W_schur is not None and W_newton is not None
    np.testing.assert_allclose(W_newton, W_schur, rtol=1e-8, atol=1e-10)
