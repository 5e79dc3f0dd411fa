"""The smallest certifiable eps (``min_certifiable_eps``): interpolation-guided search on the
exact bounded-real test. Same contract as the bisection it replaced - the returned eps is
certified, an eps within ``rtol`` below it is refused by the same exact test, and it agrees
with the bisection to ``rtol`` - with fewer H-infinity norms."""

from __future__ import annotations

import math

import numpy as np
import pytest
import vfa.controller.design.rd_certificate as rg
from vfa.controller.bench import bisection_search, vfa_like_plant
from vfa.controller.design.rd2 import design_rd2
from vfa.controller.design.rd3 import design_rd3
from vfa.controller.design.rd_certificate import certificate_exists, kyp_pieces, min_certifiable_eps
from vfa.controller.plants.vfa_plant import corrected_5_31, corrected_6_89

RTOL = 1e-6


def _bisection(pc, rtol=RTOL):
    """The bisection the search replaced (same initial bracket), and its number of tests."""
    calls = []
    exact = rg.certificate_exists

    def counted(pc_, e):
        calls.append(e)
        return exact(pc_, e)

    rg.certificate_exists = counted
    try:
        lo = pc.eps_gamma_min()
        hi = max(abs(lo), 1.0) * 2.0 if lo > 0 else 1.0
        while not counted(pc, hi)[0]:
            lo, hi = hi, hi * 4.0
        return bisection_search(pc, lo, hi, math.inf, 0.5, rtol), len(calls)
    finally:
        rg.certificate_exists = exact


def _pieces(design):
    """The KYP pieces of a design's certificate search (its ``Bbar1``, output weights)."""
    P = design.plant
    return kyp_pieces(P.A, design.Bbar1, P.C, d=design.extras.get("output_weights"))


def _counting(monkeypatch):
    calls = []
    exact = rg.certificate_exists

    def counted(pc, e):
        calls.append(e)
        return exact(pc, e)

    monkeypatch.setattr(rg, "certificate_exists", counted)
    return calls


CASES = {
    "(5.31) rd2": lambda: _pieces(design_rd2(corrected_5_31())),
    "(6.89) rd3": lambda: _pieces(design_rd3(corrected_6_89())),
    "vfa-like n=20 rd3": lambda: _pieces(design_rd3(vfa_like_plant(20, order=2),
                                                    output_scaling="rows")),
    "vfa-like n=40 rd3": lambda: _pieces(design_rd3(vfa_like_plant(40, order=2, seed=3),
                                                    output_scaling="rows")),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_search_meets_the_bisection_contract_with_fewer_norms(case, monkeypatch):
    pc = CASES[case]()
    ref, n_bisect = _bisection(pc)
    calls = _counting(monkeypatch)
    e = min_certifiable_eps(pc, rtol=RTOL)
    monkeypatch.undo()
    assert certificate_exists(pc, e)[0]                     # certified by the exact test
    assert not certificate_exists(pc, e * (1 - RTOL))[0]    # the threshold is within rtol
    assert abs(e - ref) <= RTOL * ref                       # the bisection's answer
    assert len(calls) <= 12 < n_bisect / 2 + 1              # ~24 norms for the bisection


def _fake_search(monkeypatch, gain, lo, hi, rtol=RTOL):
    """``_threshold_search`` on a known norm curve ``gain(eps)`` (monotone decreasing)."""
    seen = []

    def exact(pc, e):
        seen.append(e)
        g = gain(e)
        return g < 1.0, g

    monkeypatch.setattr(rg, "certificate_exists", exact)
    g_lo, g_hi = gain(lo), gain(hi)
    return rg._threshold_search(None, lo, hi, g_lo, g_hi, rtol), seen


@pytest.mark.parametrize("gain, lo, hi, root", [
    (lambda e: (3.0 / e) ** 2, 1.0, 40.0, 3.0),                     # smooth
    (lambda e: max(2.0 / e, (5.0 / e) ** 4), 0.5, 1e3, 5.0),         # peak switch (kink)
    (lambda e: 2.0 - e, -1.0, 5.0, 1.0),                             # lo <= 0: arithmetic
    (lambda e: math.inf if e < 7.0 else 0.5, 1.0, 64.0, 7.0),        # no norm below root
    (lambda e: 1.0 + 1e-3 * (1.0 - e / 2.0), 1.0, 4.0, 2.0),        # flat near 1
])
def test_search_brackets_the_root_of_any_monotone_norm_curve(monkeypatch, gain, lo, hi, root):
    e, seen = _fake_search(monkeypatch, gain, lo, hi)
    assert root <= e <= root * (1 + RTOL) + 1e-12
    assert gain(e) < 1.0
    assert len(seen) < 60


def test_threshold_on_the_vfa_like_rd3_plant_is_certified_and_strict():
    pc = CASES["vfa-like n=20 rd3"]()
    e = min_certifiable_eps(pc)
    ok, g = certificate_exists(pc, e)
    assert ok and g < 1.0
    ok_below, g_below = certificate_exists(pc, e * (1 - 2 * RTOL))
    assert not ok_below and g_below >= 1.0
    assert np.isfinite(g_below)
