"""The rd3 design at scale (issue 30, section 2) computes the same record as before, with
fewer Riccati solves: the certificate's delta scan skips the deltas without a stabilising
solution by bisection (`rd_certificate._first_solvable`), the PBH test's distinct
eigenvalues come from one distance matrix, and `to_jsonable` returns a finite float
array's `tolist()` directly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from vfa.controller.bench import vfa_like_plant
from vfa.controller.design import rd_certificate as rc
from vfa.controller.design.designs import DESIGNS
from vfa.controller.design.pbh import _distinct
from vfa.controller.plants.plant import to_jsonable
from vfa.controller.tables import TABLE_DESIGNS  # noqa: F401  (registers rd3)
from vfa.model.provenance import content_hash


def _counting(monkeypatch):
    solves = []
    real = rc._care_W_or_raise

    def counted(*a):
        solves.append(1)
        return real(*a)

    monkeypatch.setattr(rc, "_care_W_or_raise", counted)
    return solves


def _recording_bisection(monkeypatch):
    """Every ``_first_solvable`` call as (indices it solved, boundary it returned)."""
    calls = []
    real = rc._first_solvable

    def recorded(solve_at, k):
        probes = []

        def probing(i):
            probes.append(i)
            return solve_at(i)

        b = real(probing, k)
        calls.append((probes, b, k))
        return b

    monkeypatch.setattr(rc, "_first_solvable", recorded)
    return calls


@pytest.mark.parametrize("n", [40, 80])
def test_bisected_delta_scan_gives_the_full_scans_record(n, monkeypatch):
    """Same record as the full scan; the bisection probes at most 1 + ceil(log2 k) deltas
    per scan and saves every delta below the boundary it returns, so it solves at most
    ``k_full - sum(b) + sum(probes)`` (fewer whenever a boundary exceeds the probes).
    Where the boundary lies depends on how this CPU rounds the Hamiltonian near the
    imaginary axis, so the count is checked against that bound, not a fixed number."""
    P = vfa_like_plant(n, order=2)
    solves = _counting(monkeypatch)
    calls = _recording_bisection(monkeypatch)
    now = DESIGNS["rd3"](P)
    k_now = len(solves)
    monkeypatch.setattr(rc, "_first_solvable", lambda solve_at, k: 0)  # the full scan
    full = DESIGNS["rd3"](P)
    k_full = len(solves) - k_now
    assert now.spr.certified and full.spr.certified
    assert content_hash(now.to_dict()) == content_hash(full.to_dict())
    assert np.array_equal(now.P, full.P) and np.array_equal(now.L, full.L)
    assert calls
    for probes, b, k in calls:
        assert len(probes) <= 1 + math.ceil(math.log2(k)), (probes, b)
        assert 0 <= b <= k
    bound = k_full - sum(b for _, b, _ in calls) + sum(len(set(p)) for p, _, _ in calls)
    assert k_now <= bound, (k_now, k_full, calls)


def test_first_solvable_skips_only_what_has_no_solution():
    def at(boundary, other=()):
        def solve_at(i):
            if i < boundary:
                raise rc._NoStabilisingSolution("axis")
            return None if i in other else np.eye(1)
        return solve_at

    assert rc._first_solvable(at(0), 16) == 0
    assert rc._first_solvable(at(16), 16) == 16            # none solvable: scan nothing
    for b in range(17):
        assert rc._first_solvable(at(b), 16) == b
    # a failure that is not "no stabilising solution" bounds the search from above:
    # nothing at or above it is skipped
    assert rc._first_solvable(at(3, other={8}), 16) == 3


def _distinct_greedy(eigs, tol):
    out = []
    for lam in eigs:
        if all(abs(lam - mu) > tol for mu in out):
            out.append(complex(lam))
    return out


def test_distinct_is_the_greedy_scan():
    rng = np.random.default_rng(3)
    for _ in range(20):
        centres = rng.normal(size=8) + 1j * rng.normal(size=8)
        eigs = np.repeat(centres, 4) + 1e-9 * rng.normal(size=32) * rng.integers(0, 3, 32)
        rng.shuffle(eigs)
        for tol in (1e-12, 1e-9, 3e-9, 1.0):
            assert _distinct(eigs, tol) == _distinct_greedy(eigs, tol)


def test_to_jsonable_fast_path_is_the_element_path():
    def types(x):
        return [types(v) for v in x] if isinstance(x, list) else type(x)

    for a in (np.eye(3), np.array([[1.5, -0.0]]), np.arange(4), np.array([True, False]),
              np.array(2.5), np.array([1.0, np.inf, np.nan]), np.array([1 + 2j]),
              np.zeros((0, 3))):
        element = to_jsonable(a.tolist())          # the path every array took before
        got = to_jsonable(a)
        assert got == element and types(got) == types(element), a
    assert to_jsonable(np.array([1.0, np.inf, np.nan])) == [1.0, None, None]
