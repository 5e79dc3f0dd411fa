"""Classical margins with all crossovers refined together (``vfa.controller.analysis.crossings``)
and the loop-at-a-time channels evaluated from the full loop's Schur form: the same crossovers and
margins as one Brent search per crossover on each channel's own state-space loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from vfa.controller.analysis import loop_gain as LG
from vfa.controller.analysis import margins as M
from vfa.controller.analysis.crossings import batched_roots
from vfa.controller.bench import brent_siso_margins, vfa_like_plant
from vfa.controller.design.designs import DESIGNS
from vfa.controller.plants.vfa_plant import corrected_6_89


def _reference_channels(loop: LG.LoopGain, omega: np.ndarray):
    """Each channel on its own state-space loop, one Brent search per crossover."""
    Lw = M._grid_response(loop, omega)
    out = []
    m = loop.B.shape[1]
    for i in range(m):
        o = [j for j in range(m) if j != i]
        Ai = loop.A - loop.B[:, o] @ loop.C[o, :]
        li = LG.LoopGain(Ai, loop.B[:, [i]], loop.C[[i], :], np.zeros((1, 1)))
        out.append(brent_siso_margins(li, omega, M._channel_grid(Lw, i)))
    return out


def _loops():
    rd1 = DESIGNS["rd1"](vfa_like_plant(20), margins=False)
    P = rd1.plant
    rd3 = DESIGNS["rd3"](corrected_6_89())
    Q = rd3.plant
    return {"rd1 vfa-like n=20 observer loop": LG.observer_loop(P.A, P.B, P.C, rd1.lqr.K,
                                                               rd1.L_rho),
            "rd1 vfa-like n=20 LQR loop": LG.lqr_loop(P.A, P.B, rd1.lqr.K),
            "rd3 (6.89) observer loop": LG.observer_loop(Q.A, Q.B, Q.C, rd3.K, rd3.L)}


LOOPS = _loops()


@pytest.mark.parametrize("name", sorted(LOOPS))
def test_channel_margins_equal_the_per_crossover_brent_searches(name):
    loop = LOOPS[name]
    omega = LG.default_omega(loop)
    Lw = M._grid_response(loop, omega)
    for i, ref in enumerate(_reference_channels(loop, omega)):
        o = [j for j in range(loop.B.shape[1]) if j != i]
        Ai = loop.A - loop.B[:, o] @ loop.C[o, :]
        li = M._ChannelLoop(Ai, loop.B[:, [i]], loop.C[[i], :], np.zeros((1, 1)), loop, i)
        got = M._siso_margins(li, omega, M._channel_grid(Lw, i))
        for a, b in ((got.gm_db[0], ref.gm_db[0]), (got.gm_db[1], ref.gm_db[1]),
                     (got.pm_deg, ref.pm_deg), (got.w_gc, ref.w_gc), (got.w_pc, ref.w_pc)):
            assert a == b or abs(a - b) <= 1e-9 * abs(b) or (math.isnan(a) and math.isnan(b)), \
                (name, i, a, b)
        assert math.isfinite(got.pm_deg) or math.isfinite(got.gm_db[0]) \
            or math.isfinite(got.gm_db[1])          # some crossover was refined


@pytest.mark.parametrize("name", sorted(LOOPS))
def test_loop_at_a_time_margins_are_the_worst_reference_channel(name):
    loop = LOOPS[name]
    cm = M.classical_margins(loop)
    refs = _reference_channels(loop, LG.default_omega(loop))
    lo = max(r.gm_db[0] for r in refs)
    hi = min(r.gm_db[1] for r in refs)
    pm = min(r.pm_deg for r in refs)
    for a, b in ((cm.gm_db[0], lo), (cm.gm_db[1], hi), (cm.pm_deg, pm)):
        assert a == b or abs(a - b) <= 1e-9 * abs(b)


def test_batched_roots_agree_with_brent_and_widen_like_it():
    rng = np.random.default_rng(4)
    c = rng.normal(size=6)

    def f(x):
        x = np.asarray(x, dtype=float)
        return np.sin(3 * x) + 0.3 * np.cos(7 * x + c[0]) + 0.1 * c[1]

    grid = np.linspace(-3.0, 3.0, 61)
    v = f(grid)
    idx = np.nonzero(np.sign(v[:-1]) != np.sign(v[1:]))[0]
    got = batched_roots(f, grid, idx)
    ref = [brentq(lambda x: float(f(x)), grid[i], grid[i + 1], xtol=1e-13) for i in idx]
    assert len(idx) >= 5
    assert np.max(np.abs(np.array(got) - np.array(ref))) <= 3e-13
    # a grid sign change the point values do not confirm: the neighbours' bracket is used
    shifted = batched_roots(lambda x: f(np.asarray(x) - 0.04), grid, idx)
    assert all(r is not None and abs(float(f(r - 0.04))) < 1e-10 for r in shifted)
    # no sign change anywhere near: no root
    assert batched_roots(lambda x: np.ones_like(np.asarray(x, dtype=float)), grid, [5]) == [None]
