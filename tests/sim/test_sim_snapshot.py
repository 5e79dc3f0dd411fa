"""Snapshot loops: the assembled loop reproduces the closed loop; the exact controller
linearization with the adaptive components frozen; the sweep."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from vfa.controller.runtime.law import LawSymbols
from vfa.model.layout import Layout
from vfa.sim.analysis.snapshot import (
    controller_linearization,
    frozen_components,
    plant_linearization,
    snapshot_loop,
)
from vfa.sim.analysis.sweep import mmstd
from vfa.sim.loop.plant import build_plant
from vfa.sim.scenarios.scenario import load_scenario


def test_snapshot_closed_loop_matches_direct_assembly(lqg_factory):
    sc = load_scenario("fig4-5b")
    p = build_plant(sc)
    c = lqg_factory(build_plant(load_scenario("fig4-5a")))  # designed on the nominal plant
    snap = snapshot_loop(p, c.law, c.law.initial_state(), "t=0")
    A, B, C, _ = plant_linearization(p)
    n, nz = A.shape[0], c.nz
    Kx, Kw = c.K[:, : c.n], c.K[:, c.n:]
    Acl = np.block([
        [A, -B @ Kw, -B @ Kx],
        [C[c.zi], np.zeros((nz, nz)), np.zeros((nz, c.n))],
        [c.L @ C, -c.B @ Kw, c.A - c.B @ Kx - c.L @ c.C],
    ])
    want = np.sort_complex(np.linalg.eigvals(Acl))
    got = np.sort_complex(snap.closed_loop_eigs)
    assert got == pytest.approx(want, rel=1e-5, abs=1e-6)
    assert n == 5
    assert snap.summary()["stable"] == bool(np.max(want.real) < 0)


def test_controller_linearization_is_the_lqg_matrices(lqg_factory):
    """The exact Jacobians of the law's rhs are the servo's own matrices."""
    c = lqg_factory(build_plant(load_scenario("fig4-5a")))
    Ak, Bk, Ck, Dk, free = controller_linearization(c.law, c.law.initial_state(), 0.0, [])
    nz, n = c.nz, c.n
    Kx, Kw = c.K[:, :n], c.K[:, n:]
    E = np.eye(len(c.law.y_names))[c.zi]
    assert free.tolist() == list(range(nz + n))
    np.testing.assert_allclose(Ak, np.block([[np.zeros((nz, nz)), np.zeros((nz, n))],
                                             [-c.B @ Kw, c.A - c.B @ Kx - c.L @ c.C]]),
                               rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(Bk, np.vstack([E, c.L]), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(Ck, -np.hstack([Kw, Kx]), rtol=1e-13, atol=1e-13)
    assert np.array_equal(Dk, np.zeros_like(Dk))


def _adaptive_law(adaptive=("Theta",)):
    """``u = -Theta^T x_m``, ``Theta' = -x_m y_1``, ``x_m' = -x_m + y``, ``w_z' = z - z_cmd``."""
    sym = LawSymbols(Layout.of([("w_z", 1), ("x_m", 2), ("Theta", 2)]), 2, 1)
    x_m, th = sym.part("x_m"), sym.part("Theta")
    u = -ca.dot(th, x_m)
    rates = {"w_z": sym.z - sym.zcmd, "x_m": -x_m + sym.y, "Theta": -x_m * sym.y[0]}
    return sym.law("adapt", rates, u, xc0=np.zeros(5), names=("q", "z"), z_names=("z",),
                   u_names=("u",), parameter_components=("Theta",),
                   adaptive_components=adaptive)


def test_frozen_components_are_the_laws_adaptive_components():
    law = _adaptive_law()
    assert frozen_components(law) == ["Theta"]
    xc = law.pack({"x_m": [0.3, -0.2], "Theta": [2.0, -5.0]})
    Ak, Bk, Ck, Dk, free = controller_linearization(law, xc, 0.0, frozen_components(law))
    # Theta held; w_z (w_z' = z - z_cmd) does not reach u: dropped (snapshot._reaching_u)
    assert free.tolist() == [1, 2]
    # the frozen law is linear in the remaining states, with Theta at its snapshot value
    np.testing.assert_array_equal(Ak, np.diag([-1.0, -1.0]))
    np.testing.assert_array_equal(Bk, [[1.0, 0.0], [0.0, 1.0]])
    np.testing.assert_array_equal(Ck, [[-2.0, 5.0]])
    np.testing.assert_array_equal(Dk, [[0.0, 0.0]])
    # without freezing, Theta's own (nonlinear) adaptation enters the linearization
    Ak_all, *_, free_all = controller_linearization(law, xc, 0.0, [])
    assert free_all.tolist() == [1, 2, 3, 4] and Ak_all.shape == (4, 4)
    assert _adaptive_law(adaptive=()).adaptive_components == ()


def test_mmstd_of_sine_and_constant():
    t = np.arange(0.0, 200.0, 0.01)
    assert mmstd(t, np.full(t.size, 3.0), 10.0) == pytest.approx(0.0, abs=1e-9)
    amp = 0.4
    x = amp * np.sin(2 * np.pi * t / 5.0)  # 2 periods per 10 s window
    assert mmstd(t, x, 10.0) == pytest.approx(amp / np.sqrt(2), rel=1e-3)


def test_sweep_runs_and_sees_the_disturbance():
    from vfa.sim.analysis.sweep import run_sweep
    from vfa.sim.loop.controllers import build_controller, build_design

    sc = load_scenario("fig6-6").replace(t_final=12.0)
    design = build_design(sc, "baseline")
    pts = run_sweep(sc, lambda sigma: build_controller(sc, "baseline", design=design),
                    frequencies=[0.5, 3.0], sigmas=[0.0], window=5.0)
    assert [p.frequency_rad_s for p in pts] == [0.5, 3.0]
    for p in pts:
        assert not p.diverged
        assert p.mmstd_eta_deg > 0 and p.mmstd_delta_a_deg > 0


def test_sweep_compiled_backend_equals_python(tmp_path):
    from vfa.sim.analysis.sweep import run_sweep
    from vfa.sim.loop.controllers import build_controller, build_design

    sc = load_scenario("fig6-6").replace(t_final=12.0)
    design = build_design(sc, "baseline")
    kw = dict(frequencies=[0.5, 3.0], sigmas=[0.0], window=5.0)
    py = run_sweep(sc, lambda s: build_controller(sc, "baseline", design=design), **kw)
    cc = run_sweep(sc, lambda s: build_controller(sc, "baseline", design=design), **kw,
                   backend="compiled", build_dir=tmp_path)
    for a, b in zip(py, cc, strict=True):
        assert a.diverged == b.diverged
        assert b.mmstd_eta_deg == a.mmstd_eta_deg  # the same Functions: bit-identical
        assert b.mmstd_delta_a_deg == a.mmstd_delta_a_deg
    with pytest.raises(ValueError, match="backend"):
        run_sweep(sc, lambda s: None, backend="fortran")


def test_rd3_snapshot_freezes_the_whole_adaptation_and_reduces_to_the_baseline():
    """rd3: the snapshot holds Omega', Phi', both tuner states and the held time scales (its
    parameter outputs alone are not state components); the nominal snapshot at the initial
    parameters is the design's observer-based baseline loop, so its margins equal the design's."""
    from vfa.controller.analysis.loop_gain import observer_loop
    from vfa.controller.analysis.margins import return_difference_margins
    from vfa.sim.analysis.snapshot import snapshot_margins
    from vfa.sim.loop.controllers import build_controller, build_design

    sc = load_scenario("fig6-1b")
    c = build_controller(sc, "rd3")
    frozen = frozen_components(c)
    assert set(frozen) == {"Omega_p", "X1d_Omega", "X2_Omega", "Phi_p", "X1d_Phi", "X2_Phi",
                           "g_Omega", "g_Phi"}        # + the held tuner time scales
    # the logged parameters Omega = Omega' + X1d, Phi = Phi' + X1d: sums of frozen parts
    assert {n for p in c.parameter_components for n in p} < set(frozen)
    nominal = snapshot_margins(sc, c, {})[0]
    assert nominal.label == "nominal" and np.max(nominal.closed_loop_eigs.real) < 0
    d = build_design(sc.replace(controller=()), "rd3")   # fixed gains: the 10 deg design
    ref = return_difference_margins(observer_loop(d.plant.A, d.plant.B, d.plant.C, d.K, d.L))
    np.testing.assert_allclose(nominal.margins.gm_db, ref.gm_db, atol=1e-3)
    assert nominal.margins.pm_deg == pytest.approx(ref.pm_deg, abs=1e-3)


def test_listed_adaptive_components_must_exist():
    with pytest.raises(ValueError, match=r"adaptive_components \['nope'\] are not state "
                                         r"components \['w_z', 'x_m', 'Theta'\]"):
        _adaptive_law(adaptive=("nope",))
