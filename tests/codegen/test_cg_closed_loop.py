"""Compiled closed loop (generated C) vs the Python simulator: same result record."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from vfa.codegen.run import run_compiled

KINDS = ("baseline", "rd1", "rd2", "rd3")
ARRAYS = ("t", "x", "u", "y", "z", "z_cmd", "z_cmd_raw", "params", "delta", "delta_rate",
          "surf")


def compare(rp, rc, tol: float, rows: int | None = None) -> None:
    """Every logged array agrees to ``tol`` relative to its max |value| over the first
    ``rows`` rows (default all, and then the same outcome and length are required)."""
    if rows is None:
        assert rp.diverged == rc.diverged, (rp.reason, rc.reason)
        assert rp.reason == rc.reason
        assert rp.n_steps == rc.n_steps
        assert rp.t.shape == rc.t.shape
        rows = rp.t.size
        for name in ("xc0", "x_final", "xc_final"):  # end states (snapshots use them)
            a, b = getattr(rp, name), getattr(rc, name)
            assert a.shape == b.shape and a.size, name
            err = np.abs(a - b).max() / max(np.abs(a).max(), 1e-300)
            assert err <= tol, f"{name}: relative difference {err:.3g} > {tol}"
    for name in ARRAYS:
        a, b = getattr(rp, name)[:rows], getattr(rc, name)[:rows]
        assert a.shape == b.shape, name
        if a.size:
            assert np.all(np.isfinite(a)) and np.all(np.isfinite(b)), name
            err = np.abs(a - b).max() / max(np.abs(a).max(), 1e-300)
            assert err <= tol, f"{name}: relative difference {err:.3g} > {tol} ({rows} rows)"


#: Relative size of the loop's own round-off sensitivity (response to a 1-ulp change of the
#: initial state) up to which a 1e-9 agreement of two implementations is meaningful.
SENSITIVITY_LIMIT = 1e-11


def roundoff_horizon(sc, ctrl, plant, build_dir, t_end: float) -> float:
    """Last logged time before which the loop amplifies a 1-ulp change of its initial state
    to less than :data:`SENSITIVITY_LIMIT` relative (in every logged array): where two
    correct implementations are still expected to agree to 1e-9 on this CPU, whatever its
    BLAS kernels do with the rounding. Measured with two compiled runs."""
    x0 = np.concatenate([plant.x0, ctrl.initial_state()])
    x1 = x0.copy()
    x1[0] = np.nextafter(x1[0], np.inf)
    a = run_compiled(sc, ctrl, plant=plant, t_final=t_end, build_dir=build_dir)
    b = run_compiled(sc, ctrl, plant=plant, t_final=t_end, build_dir=build_dir, x0=x1)
    n = min(a.t.size, b.t.size)
    worst = np.zeros(n)
    for name in ARRAYS:
        u, v = getattr(a, name)[:n], getattr(b, name)[:n]
        if u.size:
            scale = max(np.abs(u).max(), 1e-300)
            worst = np.maximum(worst, np.abs(u - v).reshape(n, -1).max(axis=1) / scale)
    over = np.flatnonzero(np.maximum.accumulate(worst) > SENSITIVITY_LIMIT)
    return float(a.t[over[0] - 1]) if over.size else float(a.t[n - 1])


@pytest.mark.parametrize("kind", KINDS)
def test_cg_fig6_1b_60s_matches_python_backend(fig6, controllers, libraries, build_dir, kind):
    """fig6-1b, t_final = 60 s, every controller, 1e-9 relative per array.

    The rule (issue 11): a loop that stays in the envelope in both backends is compared over
    the whole record. A loop that leaves it in either backend must leave it in both, at
    times within one log interval, and is compared up to 1 s before the earlier divergence
    - and no further than the loop's own round-off horizon (:func:`roundoff_horizon`): on a
    loop that is blowing up, the motion is amplified rounding noise and where the difference
    between NumPy (CPU-dependent BLAS kernels) and C lands depends on the CPU (rd1 reached
    1.2e-9 at 1 s before its divergence on one AMD EPYC, 2.4e-10 on another machine)."""
    from vfa.sim.simulate import simulate

    sc, plant = fig6
    ctrl = controllers[kind]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rp = simulate(sc, ctrl, plant=plant, t_final=60.0)
    rc = run_compiled(sc, ctrl, plant=plant, t_final=60.0, build_dir=build_dir)
    assert rc.extra["library"] == str(libraries[kind].shared)
    if not (rp.diverged or rc.diverged):
        compare(rp, rc, 1e-9)  # the whole record, same outcome
        return
    t_cut = compare_diverging(sc, ctrl, plant, build_dir, rp, rc, 60.0)
    print(f"{kind}: unstable loop in both backends ({rp.reason} at {rp.t_diverged} s), "
          f"compared to 1e-9 up to {t_cut:.2f} s")


def compare_diverging(sc, ctrl, plant, build_dir, rp, rc, t_end: float) -> float:
    """The rule for a loop that leaves the envelope (see the fig6-1b test): both backends
    leave it, for the same reason, within one log interval; the records agree to 1e-9 up to
    1 s before the earlier divergence and the loop's round-off horizon. Returns the time
    compared up to."""
    assert rp.diverged and rc.diverged, (rp.reason, rc.reason)
    assert rp.reason.split("=")[0] == rc.reason.split("=")[0], (rp.reason, rc.reason)
    assert abs(rc.t_diverged - rp.t_diverged) <= sc.log_dt + 1e-12
    t_cut = min(rp.t_diverged, rc.t_diverged) - 1.0
    t_cut = min(t_cut, roundoff_horizon(sc, ctrl, plant, build_dir, t_end))
    rows = int(np.sum(rp.t <= t_cut))
    assert rows > 20, rows
    compare(rp, rc, 1e-9, rows=rows)
    return t_cut


def test_cg_noise_sine_gust_scenario_matches_python(build_dir):
    """Noise (per-step table), sinusoids on inputs/outputs and a gust go through the same
    stage-time sampling as the Python simulator (fig5-1b structure, rd2)."""
    from vfa.sim.controllers import build_controller
    from vfa.sim.scenario import GustSpec, NoiseSpec, SineSpec, load_scenario
    from vfa.sim.simulate import simulate

    sc = load_scenario("fig5-1b").replace(
        t_final=8.0, noise=NoiseSpec(input_std=0.01, output_std=0.01),
        sine=SineSpec(amplitude=0.05, frequency_rad_s=1.5),
        gusts=(GustSpec(channel="w_g", start=1.0, duration=2.0, amplitude=0.5),))
    ctrl = build_controller(sc, "rd2")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rp = simulate(sc, ctrl)
    rc = run_compiled(sc, ctrl, build_dir=build_dir)
    assert not rp.diverged
    compare(rp, rc, 1e-9)


def test_cg_divergence_is_detected_like_python(fig6, build_dir):
    """A noisy loop that goes unstable (an LQR/LTR servo on the eta0 = 10 deg linearization,
    too aggressive for the uncertain plant) stops with the same reason within one log
    interval in both backends, and the records agree to 1e-9 as the rule for diverging loops
    allows (:func:`compare_diverging`)."""
    from vfa.controller.lqr import lqr_gain, ltr_observer
    from vfa.controller.runtime import make_controller
    from vfa.controller.runtime.gains import LawMatrices
    from vfa.controller.vfa_plant import vfa_design_plant
    from vfa.model import build_model
    from vfa.sim.plant import reference_trim
    from vfa.sim.scenario import NoiseSpec
    from vfa.sim.simulate import simulate

    sc, plant = fig6
    sc = sc.replace(noise=NoiseSpec(input_std=0.02, output_std=0.02))
    _, lin = reference_trim(build_model("thesis"), 10.0)
    P = vfa_design_plant(lin.A6, lin.B6[:, [2, 3]], V0=30.0, actuator="second")
    K, _ = lqr_gain(P.A, P.B, np.eye(P.n), 10.0 * np.eye(P.m))
    L, _ = ltr_observer(P.A, P.B, P.C, q=10.0)
    ctrl = make_controller("baseline", LawMatrices(A=P.A, B=P.B, C=P.C, Bz=P.Bz, K=K, L=L,
                                                   d=2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rp = simulate(sc, ctrl, plant=plant, t_final=40.0)
    rc = run_compiled(sc, ctrl, plant=plant, t_final=40.0, build_dir=build_dir)
    t_cut = compare_diverging(sc, ctrl, plant, build_dir, rp, rc, 40.0)
    print(f"LQG servo: {rp.reason} at {rp.t_diverged} s, compared up to {t_cut:.2f} s")


def _stable_law(sc, kind):
    """The ``kind`` law on a design it can integrate at the scenario's step: K, L of a mild
    LQG servo on the design plant of the reference trim (observer poles ~10 rad/s), with the
    output mixing S, R^-1 and the filter coefficients of the project's design record. Not a
    certified SPR design - a stable loop on which the two backends can be compared over a
    manoeuvre (the records' own observers are too fast for RK4 at dt = 0.005, see
    codegen/README.md)."""
    import dataclasses

    from vfa.controller.lqr import kalman_gain, lqr_gain
    from vfa.controller.runtime.gains import law_matrices_from_record
    from vfa.sim.controllers import build_design

    M = law_matrices_from_record(build_design(sc, kind))
    K, _ = lqr_gain(M.A, M.B, 0.1 * np.eye(M.n), 100.0 * np.eye(M.m))
    L, _ = kalman_gain(M.A, M.C, np.eye(M.n), np.eye(M.p))
    return dataclasses.replace(M, K=K, L=L)


@pytest.mark.parametrize("kind", KINDS)
def test_cg_stable_manoeuvre_full_record_matches(fig6, build_dir, kind):
    """A stable loop through an eta step and A_z steps: the whole record agrees to 1e-9."""
    from vfa.controller.runtime import make_controller
    from vfa.sim.scenario import CommandChannel, CommandSpec
    from vfa.sim.simulate import simulate

    sc, plant = fig6
    sc = sc.replace(t_final=9.0, commands=CommandSpec(channels=(
        ("eta_deg", CommandChannel(10.0, ((1.0, 10.5),))),
        ("az", CommandChannel(0.0, ((4.0, 0.5), (8.0, 0.0))))), shaping_tau=1.0))
    opts = {} if kind == "baseline" else {"sigma": 1e-3}
    ctrl = make_controller(kind, _stable_law(sc, kind), **opts)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rp = simulate(sc, ctrl, plant=plant)
    rc = run_compiled(sc, ctrl, plant=plant, build_dir=build_dir)
    assert not rp.diverged, rp.reason
    assert np.abs(rp.z[:, 0]).max() > np.radians(0.01)  # the manoeuvre happened (not rounding)
    if rp.params.size:
        assert np.abs(rp.params - rp.params[0]).max() > 0  # and the laws adapted
    compare(rp, rc, 1e-9)


@pytest.mark.parametrize(("name", "kind"), [("fig4-5b", "baseline"), ("fig4-5b", "rd1"),
                                            ("fig4-5c", "rd1")])
def test_cg_chapter4_linear_plant_matches_python(build_dir, name, kind):
    """The linear plant (4.44) with the chapter-4 SPR/LTR design (uncertain, Fig. 4-5b;
    with noise and disturbance, Fig. 4-5c): 60 s, four A_z steps, whole record to 1e-9."""
    from vfa.sim.controllers import build_controller
    from vfa.sim.plant import build_plant
    from vfa.sim.scenario import load_scenario
    from vfa.sim.simulate import simulate

    sc = load_scenario(name)
    plant = build_plant(sc)
    ctrl = build_controller(sc, kind)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rp = simulate(sc, ctrl, plant=plant, t_final=60.0)
    rc = run_compiled(sc, ctrl, plant=plant, t_final=60.0, build_dir=build_dir)
    assert np.abs(rp.z).max() > 0.5  # the A_z steps were tracked
    compare(rp, rc, 1e-9)
