"""Acceptance: a seeded noisy run of fig4-5c (rd1) is bit-for-bit reproducible, on both
backends; another seed differs."""

from __future__ import annotations

import numpy as np
import pytest
from vfa.sim.loop.controllers import build_controller, build_design
from vfa.sim.loop.output import trajectory_arrays, trajectory_hash
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario


def test_fig4_5c_seeded_noise_bit_reproducible():
    sc = load_scenario("fig4-5c").replace(t_final=4.0)
    p = build_plant(sc)
    d = build_design(sc, "rd1")
    runs = [simulate(sc, build_controller(sc, "rd1", design=d), plant=p) for _ in range(2)]
    other = simulate(sc, build_controller(sc, "rd1", design=d), plant=p, seed=7)
    a, b = (trajectory_arrays(r) for r in runs)
    for key in ("x", "u", "y", "z", "params"):
        assert np.array_equal(a[key], b[key]), key
    assert trajectory_hash(a) == trajectory_hash(b)
    assert not np.array_equal(a["y"], trajectory_arrays(other)["y"])
    assert trajectory_hash(a) != trajectory_hash(trajectory_arrays(other))
    assert np.std(a["y"][:, 0] - a["x"][:, p.index("q")]) > 0  # the noise is really there


def test_fig4_5c_compiled_backend_is_bit_identical(tmp_path):
    """Both backends run the same closed-loop Functions: the seeded noisy run hashes the
    same in generated C as in CasADi's virtual machine."""
    from vfa.codegen.toolchain import ToolchainError, find_compiler

    try:
        find_compiler()
    except ToolchainError as exc:  # pragma: no cover - machines without gcc
        pytest.skip(f"no C compiler: {exc}")
    sc = load_scenario("fig4-5c").replace(t_final=4.0)
    p = build_plant(sc)
    law = build_controller(sc, "rd1")
    py = simulate(sc, law, plant=p)
    cc = simulate(sc, law, plant=p, backend="compiled", build_dir=tmp_path)
    assert cc.extra["backend"] == "compiled"
    assert trajectory_hash(trajectory_arrays(py)) == trajectory_hash(trajectory_arrays(cc))
