"""Default-parameter rules of the rd1 design: eps from (4.22), the certificate fallback,
(4.18) enforcement, and that an uncertified design is reported, never hidden."""

import numpy as np
import pytest
from vfa.controller.design.designs import design_rd1
from vfa.controller.errors import DesignError
from vfa.controller.plants.thesis_plants import thesis_plant_4_43, thesis_plant_4_44

LQR = dict(Q=[1, 1, 0.01, 0.01, 0.01], R=10)


def test_default_design_uses_bound_and_certifies():
    d = design_rd1(thesis_plant_4_43(), **LQR, margins=False)
    assert d.params["qi_rule"] == "min-eps-bound"
    assert d.params["eps"] > d.bounds["eps_bar"] > 0
    assert 0 < d.params["mu"] < abs(d.bounds["mu_max"])
    assert d.spr.certified and d.spr_L.certified
    assert d.params["rho"] == 0 and d.bounds["rho_star"] is None


def test_fallback_finds_smallest_certifying_eps():
    # eps_factor < 1 puts eps below the bound; with the thesis' conventions that does not
    # certify, so the design must search the smallest eps that does, and say so.
    kw = dict(**LQR, shift=0.2, pshift=0.0, QI=80, margins=False)
    d = design_rd1(thesis_plant_4_43(), eps_factor=0.3, **kw)
    assert d.params["eps_rule"].startswith("smallest eps whose certificate verifies")
    assert d.spr_L.certified
    eps = d.params["eps"]
    assert eps < 10  # the thesis' eps = 10 certifies; the smallest one is below it
    below = design_rd1(thesis_plant_4_43(), eps=0.99 * eps, **kw)
    assert not below.spr_L.certified
    assert "does not satisfy the bound (4.22)" in " ".join(below.notes)


def test_given_eps_too_small_is_reported_not_certified():
    d = design_rd1(thesis_plant_4_43(), **LQR, eps=2.0, shift=0.2, pshift=0.0, QI=80,
                   margins=False)
    assert not d.spr_L.certified
    assert d.spr_L.lyap_max_eig > 0
    assert "not negative definite" in d.spr_L.reason
    assert d.to_dict()["spr_L"]["certified"] is False


def test_mu_outside_4_18_refused():
    with pytest.raises(DesignError, match=r"\(4\.18\) violated"):
        design_rd1(thesis_plant_4_43(), **LQR, mu=0.2, margins=False)


def test_rho_from_4_29_when_bounds_given():
    d = design_rd1(thesis_plant_4_44(), **LQR, eps=10, shift=0.2, pshift=0.0, QI=80,
                   Lambda_max=1.1, Theta_max=32, margins=False)
    # (4.27) with the stated bounds: 1/4 * 1.1^2 * 32^2 * ||S1 C|| = 309.76
    assert d.bounds["Psi_max"] == pytest.approx(309.76, rel=1e-6)
    assert d.params["rho"] > d.bounds["rho_star"] > 1e6  # far from the printed 4.92
    assert d.spr.certified and d.spr_uncertain.certified
    np.testing.assert_allclose(d.L_rho, d.L + d.params["rho"] * d.Bbar @ d.S)
