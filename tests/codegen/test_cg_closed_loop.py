"""The closed loop three ways: the compiled backend (generated C), the Python backend (CasADi's
VM evaluating the same Functions) and the NumPy oracle loop (``tests/oracles``: the laws of
sessions 1-3 written in NumPy, around the scenario plant's ``f``, ``g``, RK4 written out)
give the same result record.

Per scenario (issue 12):

(a) compiled vs Python backend of the product: on a stable loop the whole record agrees to
    1e-9 relative per array (it is bit-identical on the machines measured so far; that is
    printed, not asserted - another CPU or libm may differ in the last bit);
(b) product (both backends) vs the oracle loop with the same design and options: the whole
    record to 1e-9 on a stable loop;
(c) a loop that leaves the envelope follows :func:`compare_diverging` for (a) and (b): both
    runs leave it, for the same reason, within one log interval, and agree to 1e-9 up to 1 s
    before the earlier divergence - and no further than the loop's round-off horizon
    (:func:`roundoff_horizon`).
    The fig6-1b runs start their commands at 5 s (``conftest.early_commands``).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from oracles.compare import rel as _rel
from oracles.factory import make_oracle
from oracles.loop import oracle_simulate
from vfa.sim.loop.simulate import simulate

KINDS = ("baseline", "rd1", "rd2", "rd3")
#: Logged arrays of a ``SimResult`` (the oracle record has all but ``z_cmd``, ``z_cmd_raw``
#: and ``delta``, which are not functions of the loop's state).
ARRAYS = ("t", "x", "u", "y", "z", "z_cmd", "z_cmd_raw", "params", "delta", "delta_rate",
          "surf")
#: Arrays every record (product and oracle) has.
COMMON = ("t", "x", "u", "y", "z", "params", "delta_rate", "surf")
END_STATES = ("xc0", "x_final", "xc_final")  # snapshots use them
TOL = 1e-9


def _names(ra, rb) -> list[str]:
    names = [n for n in ARRAYS if hasattr(ra, n) and hasattr(rb, n)]
    assert set(COMMON) <= set(names), names
    return names


def compare(ra, rb, tol: float = TOL, rows: int | None = None) -> float:
    """Every logged array both records have agrees to ``tol`` relative to its max |value|
    over the first ``rows`` rows (default all, and then the same outcome, length and end
    states are required). Returns the worst relative difference."""
    worst = 0.0
    if rows is None:
        assert ra.diverged == rb.diverged, (ra.reason, rb.reason)
        assert ra.reason == rb.reason
        assert ra.n_steps == rb.n_steps
        assert ra.t.shape == rb.t.shape
        rows = ra.t.size
        for name in END_STATES:
            a, b = getattr(ra, name), getattr(rb, name)
            assert a.shape == b.shape and a.size, name
            err = _rel(a, b)
            assert err <= tol, f"{name}: relative difference {err:.3g} > {tol}"
            worst = max(worst, err)
    for name in _names(ra, rb):
        a, b = getattr(ra, name)[:rows], getattr(rb, name)[:rows]
        assert a.shape == b.shape, name
        if a.size:
            assert np.all(np.isfinite(a)) and np.all(np.isfinite(b)), name
            err = _rel(a, b)
            assert err <= tol, f"{name}: relative difference {err:.3g} > {tol} ({rows} rows)"
            worst = max(worst, err)
    return worst


def bit_identical(ra, rb) -> bool:
    """Whether every logged array and end state is equal bit for bit (recorded only)."""
    return all(np.array_equal(getattr(ra, n), getattr(rb, n))
               for n in (*_names(ra, rb), *END_STATES)) and ra.n_steps == rb.n_steps


#: Relative size of the loop's own round-off sensitivity (response to a 1-ulp change of the
#: initial state) up to which a 1e-9 agreement of two implementations is meaningful.
SENSITIVITY_LIMIT = 1e-11


def roundoff_horizon(sc, law, plant, build_dir, t_end: float, base=None) -> float:
    """Last logged time before which the loop amplifies a 1-ulp change of its initial state
    to less than :data:`SENSITIVITY_LIMIT` relative (in every logged array): where two
    correct implementations are still expected to agree to 1e-9 on this CPU, whatever the
    rounding of their arithmetic (NumPy's BLAS kernels in the oracle, CasADi's VM, gcc's C).
    Measured with two compiled runs (``base``: the unperturbed one, if already done)."""
    x0 = np.concatenate([plant.x0, law.initial_state()])
    x1 = x0.copy()
    x1[0] = np.nextafter(x1[0], np.inf)
    a = base if base is not None else simulate(sc, law, backend="compiled", plant=plant,
                                               t_final=t_end, build_dir=build_dir)
    b = simulate(sc, law, backend="compiled", plant=plant, t_final=t_end,
                 build_dir=build_dir, x0=x1)
    n = min(a.t.size, b.t.size)
    worst = np.zeros(n)
    for name in ARRAYS:
        u, v = getattr(a, name)[:n], getattr(b, name)[:n]
        if u.size:
            scale = max(np.abs(u).max(), 1e-300)
            worst = np.maximum(worst, np.abs(u - v).reshape(n, -1).max(axis=1) / scale)
    over = np.flatnonzero(np.maximum.accumulate(worst) > SENSITIVITY_LIMIT)
    return float(a.t[over[0] - 1]) if over.size else float(a.t[n - 1])


def compare_diverging(sc, ra, rb, horizon: float) -> tuple[float, float]:
    """The rule for a loop that leaves the envelope (module docstring, (c)): both records
    leave it, for the same reason, within one log interval; they agree to 1e-9 up to 1 s
    before the earlier divergence and the loop's round-off horizon ``horizon``. Returns the
    time compared up to and the worst relative difference there.

    On a loop that is blowing up, the motion is amplified rounding noise, and where the
    difference between two implementations' last bits lands depends on the CPU (rd1 on
    fig6-1b reached 1.2e-9 at 1 s before its divergence on one AMD EPYC, 2.4e-10 on another
    machine, NumPy vs C), hence the horizon."""
    assert ra.diverged and rb.diverged, (ra.reason, rb.reason)
    assert ra.reason.split("=")[0] == rb.reason.split("=")[0], (ra.reason, rb.reason)
    assert abs(rb.t_diverged - ra.t_diverged) <= sc.log_dt + 1e-12, \
        (ra.t_diverged, rb.t_diverged)
    t_cut = min(min(ra.t_diverged, rb.t_diverged) - 1.0, horizon)
    rows = int(np.sum(ra.t <= t_cut))
    assert rows > 20, rows
    return t_cut, compare(ra, rb, TOL, rows=rows)


def three_way(label: str, sc, law, oracle, plant, build_dir, t_final=None):
    """Run the scenario with both backends and the oracle loop; check (a), (b), (c) of the
    module docstring; print the measured agreement. Returns ``(python, compiled, oracle)``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rp = simulate(sc, law, backend="python", plant=plant, t_final=t_final)
        rc = simulate(sc, law, backend="compiled", plant=plant, t_final=t_final,
                      build_dir=build_dir)
        ro = oracle_simulate(sc, oracle, plant=plant, t_final=t_final)
    assert (rp.extra["backend"], rc.extra["backend"]) == ("python", "compiled")
    bits = bit_identical(rp, rc)
    if not (rp.diverged or rc.diverged or ro.diverged):
        a = compare(rp, rc)  # (a) the whole record, same outcome
        b = max(compare(rp, ro), compare(rc, ro))  # (b)
        print(f"\n[{label}] stable, whole record ({rp.t[-1]:g} s): python vs compiled "
              f"{a:.3g} (bit-identical: {bits}); product vs oracle {b:.3g}")
        return rp, rc, ro
    t_end = t_final if t_final is not None else sc.t_final
    horizon = roundoff_horizon(sc, law, plant, build_dir, t_end, base=rc)
    t_a, a = compare_diverging(sc, rp, rc, horizon)  # (c) applied to (a)
    t_b, b = compare_diverging(sc, rp, ro, horizon)  # (c) applied to (b)
    _, b2 = compare_diverging(sc, rc, ro, horizon)
    print(f"\n[{label}] leaves the envelope ({rp.reason} at {rp.t_diverged:g} s; oracle at "
          f"{ro.t_diverged:g} s), round-off horizon {horizon:.2f} s: python vs compiled "
          f"{a:.3g} up to {t_a:.2f} s (bit-identical over the whole record: {bits}); "
          f"product vs oracle {max(b, b2):.3g} up to {t_b:.2f} s")
    return rp, rc, ro


@pytest.mark.parametrize("kind", KINDS)
def test_cg_fig6_1b_60s_three_way(fig6, controllers, oracle_laws, libraries, build_dir,
                                  kind):
    """fig6-1b, t_final = 60 s, every controller: (a), (b), (c) of the module docstring
    (rd1 and rd2 leave the envelope before 60 s on this plant; baseline and rd3 stay)."""
    sc, plant = fig6
    _, rc, _ = three_way(f"fig6-1b {kind}", sc, controllers[kind], oracle_laws[kind], plant,
                         build_dir, t_final=60.0)
    assert rc.extra["library"] == str(libraries[kind].shared)
    assert rc.extra["build_key"] == libraries[kind].key


def test_cg_noise_sine_gust_scenario_three_way(build_dir):
    """Noise (per-step table), sinusoids on inputs/outputs and a gust reach the loop through
    the same stage-time tables in all three (fig5-1b structure, rd2, 8 s, whole record)."""
    from vfa.controller.runtime import make_controller
    from vfa.sim.loop.controllers import build_design, law_options
    from vfa.sim.loop.plant import build_plant
    from vfa.sim.scenarios.scenario import GustSpec, NoiseSpec, SineSpec, load_scenario

    sc = load_scenario("fig5-1b").replace(
        t_final=8.0, noise=NoiseSpec(input_std=0.01, output_std=0.01),
        sine=SineSpec(amplitude=0.05, frequency_rad_s=1.5),
        gusts=(GustSpec(channel="w_g", start=1.0, duration=2.0, amplitude=0.5),))
    plant = build_plant(sc)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        design = build_design(sc, "rd2")
    opts = law_options(sc, "rd2")
    rp, _, _ = three_way("fig5-1b rd2 noise+sine+gust", sc,
                         make_controller("rd2", design, **opts),
                         make_oracle("rd2", design, **law_options(sc, "rd2")), plant, build_dir)
    assert not rp.diverged
    iz = list(plant.z_index)
    assert np.abs(rp.y[:, iz] - rp.z).max() > 1e-4  # noise and sinusoid reached y


def test_cg_divergence_is_detected_alike(fig6, build_dir):
    """A noisy loop that goes unstable (an LQR/LTR servo on the eta0 = 10 deg linearization,
    too aggressive for the uncertain plant) stops with the same reason within one log
    interval in both backends and in the oracle loop, and the records agree to 1e-9 as the
    rule for diverging loops allows (:func:`compare_diverging`)."""
    from vfa.controller.design.lqr import lqr_gain, ltr_observer
    from vfa.controller.plants.vfa_plant import vfa_design_plant
    from vfa.controller.runtime import make_controller
    from vfa.controller.runtime.gains import LawMatrices
    from vfa.model import build_model
    from vfa.sim.loop.plant import reference_trim
    from vfa.sim.scenarios.scenario import NoiseSpec

    sc, plant = fig6
    sc = sc.replace(noise=NoiseSpec(input_std=0.02, output_std=0.02))
    _, lin = reference_trim(build_model("thesis"), 10.0)
    P = vfa_design_plant(lin.A6, lin.B6[:, [2, 3]], V0=30.0, actuator="second")
    K, _ = lqr_gain(P.A, P.B, np.eye(P.n), 10.0 * np.eye(P.m))
    L, _ = ltr_observer(P.A, P.B, P.C, q=10.0)
    M = LawMatrices(A=P.A, B=P.B, C=P.C, Bz=P.Bz, K=K, L=L, d=2)
    rp, rc, ro = three_way("LQG servo, noisy fig6-1b", sc, make_controller("baseline", M),
                           make_oracle("baseline", M), plant, build_dir, t_final=40.0)
    assert rp.diverged and rc.diverged and ro.diverged


def _stable_law(sc, kind):
    """The ``kind`` law on a design it can integrate at the scenario's step: K, L of a mild
    LQG servo on the design plant of the reference trim (observer poles ~10 rad/s), with the
    output mixing S, R^-1 and the filter coefficients of the project's design record. Not a
    certified SPR design - a stable loop on which the implementations can be compared over a
    manoeuvre (the records' own observers are too fast for RK4 at dt = 0.005, see
    codegen/README.md)."""
    import dataclasses

    from vfa.controller.design.lqr import kalman_gain, lqr_gain
    from vfa.sim.loop.controllers import build_design

    M = build_design(sc, kind).reference      # fig6-1b schedules: its eta0 = 10 deg point
    K, _ = lqr_gain(M.A, M.B, 0.1 * np.eye(M.n), 100.0 * np.eye(M.m))
    L, _ = kalman_gain(M.A, M.C, np.eye(M.n), np.eye(M.p))
    return dataclasses.replace(M, K=K, L=L)


@pytest.mark.parametrize("kind", KINDS)
def test_cg_stable_manoeuvre_full_record_matches(fig6, build_dir, kind):
    """A stable loop through an eta step and A_z steps: the whole record agrees to 1e-9
    (python vs compiled, product vs oracle), and the laws did adapt."""
    from vfa.controller.runtime import make_controller
    from vfa.sim.scenarios.scenario import CommandChannel, CommandSpec

    sc, plant = fig6
    sc = sc.replace(t_final=9.0, commands=CommandSpec(channels=(
        ("eta_deg", CommandChannel(10.0, ((1.0, 10.5),))),
        ("az", CommandChannel(0.0, ((4.0, 0.5), (8.0, 0.0))))), shaping_tau=1.0))
    opts = {} if kind == "baseline" else {"sigma": 1e-3}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        M = _stable_law(sc, kind)
    rp, _, _ = three_way(f"stable manoeuvre {kind}", sc, make_controller(kind, M, **opts),
                         make_oracle(kind, M, **opts), plant, build_dir)
    assert not rp.diverged, rp.reason
    assert np.abs(rp.z[:, 0]).max() > np.radians(0.01)  # the manoeuvre happened (not rounding)
    if rp.params.size:
        assert np.abs(rp.params - rp.params[0]).max() > 0  # and the laws adapted


@pytest.mark.parametrize(("name", "kind"), [("fig4-5b", "baseline"), ("fig4-5b", "rd1"),
                                            ("fig4-5c", "rd1")])
def test_cg_chapter4_linear_plant_three_way(build_dir, name, kind):
    """The linear plant (4.44) (``[plant] kind = "linear"``, thesis_4_43.json) with the
    chapter-4 SPR/LTR design (uncertain, Fig. 4-5b; with noise and disturbance, Fig. 4-5c):
    60 s, the first A_z steps, whole record to 1e-9 in (a) and (b)."""
    from vfa.sim.loop.controllers import build_controller, build_design, law_options
    from vfa.sim.loop.plant import build_plant
    from vfa.sim.scenarios.scenario import load_scenario

    sc = load_scenario(name)
    plant = build_plant(sc)
    assert plant.kind == "linear" and plant.z_names == ("Az",)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        design = build_design(sc, kind)
    law = build_controller(sc, kind, design=design)
    oracle = make_oracle(kind, design, **law_options(sc, kind))
    rp, _, _ = three_way(f"{name} {kind}", sc, law, oracle, plant, build_dir, t_final=60.0)
    assert np.abs(rp.z).max() > 0.5  # the A_z steps were tracked
