"""JSBSim plants (issue 28): linearization against JSBSim's own run, design, closed loop on
both backends, failures, bad inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg as sl
from vfa.controller.errors import DesignError

pytest.importorskip("jsbsim")

from vfa.controller.design.designs import DESIGNS  # noqa: E402
from vfa.controller.plants.plant import load_plant_file  # noqa: E402
from vfa.controller.runtime import make_controller  # noqa: E402
from vfa.sim.cli import main  # noqa: E402
from vfa.sim.jsbsim.fdm import (  # noqa: E402
    STATE_PROPERTIES,
    JSBSimError,
    Trim,
    open_fdm,
    restore_trim,
)
from vfa.sim.jsbsim.linearize import check_tables, linearize, set_point  # noqa: E402
from vfa.sim.jsbsim.loop import run_jsbsim  # noqa: E402
from vfa.sim.jsbsim.output import jsbsim_metrics  # noqa: E402
from vfa.sim.jsbsim.scenario import Failure, load_jsbsim_scenario  # noqa: E402
from vfa.sim.scenarios.scenario import CommandChannel, CommandSpec  # noqa: E402

#: Reference magnitudes that make the columns of the discrete maps dimensionless.
REF = {"velocities/u-fps": 10.0, "velocities/v-fps": 10.0, "velocities/w-fps": 10.0,
       "velocities/p-rad_sec": 0.1, "velocities/q-rad_sec": 0.1, "velocities/r-rad_sec": 0.1,
       "attitude/phi-rad": 0.1, "attitude/theta-rad": 0.1}
H_STATE = {"velocities/u-fps": 0.5, "velocities/v-fps": 0.5, "velocities/w-fps": 0.5}


def _run_fd(fdm, lin, T):
    """Our own central differences of JSBSim's *run*: perturb one state or input at the trim
    (the product's :func:`set_point`, the point the linearization differentiates at),
    integrate T seconds with JSBSim, difference the end states."""
    fcs = lin.config["with_fcs"]
    keys = lin.inputs if fcs else lin.surfaces
    cols = []
    for kind, name in [("x", s) for s in lin.states] + [("u", s) for s in keys]:
        h = H_STATE.get(name, 2e-3)
        ends = []
        for sign in (1.0, -1.0):
            dx, du = ({name: sign * h}, {}) if kind == "x" else ({}, {name: sign * h})
            set_point(fdm, lin.trim, dx, du, with_fcs=fcs)
            for _ in range(round(T / fdm.dt)):
                fdm.exec.run()
            ends.append(np.array([fdm[s] for s in lin.states]))
        cols.append((ends[0] - ends[1]) / (2 * h))
    M = np.array(cols).T
    n = len(lin.states)
    return M[:, :n], M[:, n:]


@pytest.mark.parametrize("axis, with_fcs", [("longitudinal", False), ("lateral", False),
                                            ("longitudinal", True)])
def test_f16_linear_model_matches_jsbsim_run_to_1_percent(axis, with_fcs):
    """expm of the linear model over 0.05 s equals the central differences of JSBSim's run
    (Richardson-extrapolated over 600 / 1200 Hz to remove JSBSim's O(dt) integration error),
    column by column, to 1 %; bare airframe, and with the f16's own FCS in the loop (pilot
    command as input)."""
    T = 0.05
    maps = []
    for rate in (600.0, 1200.0):
        fdm = open_fdm("f16", rate)
        lin = linearize("f16", 10000.0, 400.0, axis=axis, fdm=fdm, with_fcs=with_fcs)
        maps.append(_run_fd(fdm, lin, T))
    Phi = 2 * maps[1][0] - maps[0][0]
    Gam = 2 * maps[1][1] - maps[0][1]
    n, m = lin.A.shape[0], lin.B.shape[1]
    E = sl.expm(np.block([[lin.A, lin.B], [np.zeros((m, n + m))]]) * T)
    s = np.array([REF[x] for x in lin.states])
    scale_u = 0.1
    ours = np.hstack([(E[:n, :n] - np.eye(n)) * s, E[:n, n:] * scale_u]) / s[:, None]
    run = np.hstack([(Phi - np.eye(n)) * s, Gam * scale_u]) / s[:, None]
    rel = np.linalg.norm(run - ours, axis=0) / np.linalg.norm(ours, axis=0)
    assert rel.max() < 0.01, dict(zip(lin.states + lin.inputs, rel.round(4), strict=True))
    # and the model is not trivially small: the input moves q by > 1 rad/s^2 per unit
    assert np.abs(lin.B).max() > 1.0


def test_with_fcs_keeps_the_f16_pitch_loop():
    """With its FCS the f16's inputs are the pilot commands and its pitch loop (q and
    normal-load feedback, 6.2 / 0.02 per unit of stick) is in A: the short period of the bare
    airframe (-1.09 +- 0.40j) becomes two real, faster modes; the stick moves the elevator
    by its FCS gain (~0.55 rad per unit), so B is that fraction of the bare one at A's
    states."""
    bare = linearize("f16", 10000.0, 400.0)
    fcs = linearize("f16", 10000.0, 400.0, with_fcs=True)
    assert fcs.inputs == ("fcs/elevator-cmd-norm",)
    assert fcs.plant.input_names == ("fcs/elevator-cmd-norm",)
    eig_b, eig_f = np.linalg.eigvals(bare.A), np.linalg.eigvals(fcs.A)
    assert np.min(eig_b.real) > -1.2 and np.min(eig_f.real) < -5.0
    ratio = fcs.B[:3, 0] / bare.B[:3, 0]            # u, w, q (theta has no B)
    assert 0.3 < ratio[2] < 0.8 and np.allclose(ratio, ratio[2], rtol=1e-3)
    assert DESIGNS["rd1"](fcs.plant).kind == "rd1"


def test_linearize_cli_writes_plant_that_designs(tmp_path, capsys):
    out = tmp_path / "f16"
    rc = main(["jsbsim", "linearize", "--aircraft", "f16", "--altitude-ft", "10000",
               "--speed-kt", "400", "--out", str(out)])
    assert rc == 0
    doc = json.loads((out / "PLANT.json").read_text())
    P = load_plant_file(out / "PLANT.json")
    assert P.state_names == ("velocities/u-fps", "velocities/w-fps", "velocities/q-rad_sec",
                             "attitude/theta-rad", "w_attitude/theta-rad")
    assert P.input_names == ("fcs/elevator-pos-rad",)
    trim = doc["meta"]["jsbsim"]["trim"]
    assert set(STATE_PROPERTIES) <= set(trim["properties"])
    assert abs(trim["properties"]["velocities/vt-fps"] - 400 * 1.6878098571) < 0.5
    # the trim in the file restarts JSBSim at the equilibrium (a fresh model, no JSBSim trim)
    fdm = open_fdm("f16")
    restore_trim(fdm, Trim.from_json(trim))
    assert abs(fdm["accelerations/qdot-rad_sec2"]) < 1e-6
    assert abs(fdm["accelerations/udot-ft_sec2"]) < 1e-2
    assert abs(fdm["accelerations/wdot-ft_sec2"]) < 1e-2
    assert abs(fdm["fcs/elevator-pos-rad"] - trim["surfaces"]["elevator"]) < 1e-15
    rc = main(["design", "rd1", "--plant", str(out / "PLANT.json"), "--out",
               str(tmp_path / "D.json"), "--quiet"])
    assert rc == 0 and (tmp_path / "D.json").is_file()


def test_lateral_mimo_and_actuated_designs():
    lin = linearize("f16", 10000.0, 400.0, axis="lateral")
    assert lin.plant.m == 2 and lin.plant.input_names == ("fcs/aileron-pos-rad",
                                                          "fcs/rudder-pos-rad")
    assert DESIGNS["rd1"](lin.plant).kind == "rd1"
    lin1 = linearize("f16", 10000.0, 400.0, actuator_order=1, actuator_tau=0.05)
    assert lin1.plant.state_names[4] == "vfa/elevator-actuator"
    assert make_controller("rd2", DESIGNS["rd2"](lin1.plant)).u_names == lin1.inputs
    lin2 = linearize("f16", 10000.0, 400.0, actuator_order=2, actuator_omega_n=30.0)
    assert lin2.plant.state_names[4:6] == ("vfa/elevator-actuator", "vfa/elevator-actuator-rate")
    with pytest.raises(ValueError, match="relative degree"):
        DESIGNS["rd2"](lin2.plant)                 # relative degree 3: rd3's plant
    # rd3 with the default parameters: no eps whose certificate verifies, so the design
    # refuses, naming the eps it tried (it never returns an unverified eps)
    with pytest.raises(DesignError, match="no certificate could be built and verified"):
        DESIGNS["rd3"](lin2.plant)
    # ... a matter of the state units (fps next to rad; lambda_max of the Lyapunov matrix at
    # round-off), not of the theory: the same plant in reference units (a diagonal
    # similarity, the same input-output map) certifies with the default parameters
    ref = linearize("f16", 10000.0, 400.0, actuator_order=2, actuator_omega_n=30.0,
                    reference_units=True)
    P, Q = lin2.plant, ref.plant
    assert Q.state_names[0] == "velocities/u-fps/10"
    s = 2.0j
    def tf(M):
        return M.C @ np.linalg.solve(s * np.eye(M.n) - M.A, M.B)
    assert np.allclose(tf(P), tf(Q), rtol=1e-10, atol=0.0)
    d3 = DESIGNS["rd3"](Q)
    assert d3.r == 3 and d3.spr.certified and d3.eps == pytest.approx(0.1, rel=1e-3)


def test_rd3_designs_on_a_jsbsim_plant_file(tmp_path, capsys):
    out = tmp_path / "f16"
    rc = main(["jsbsim", "linearize", "--aircraft", "f16", "--altitude-ft", "10000",
               "--speed-kt", "400", "--actuator-order", "2", "--reference-units", "--out",
               str(out)])
    assert rc == 0
    rc = main(["design", "rd3", "--plant", str(out / "PLANT.json"), "--out",
               str(tmp_path / "D3.json"), "--quiet"])
    assert rc == 0, capsys.readouterr().err
    doc = json.loads((tmp_path / "D3.json").read_text())
    assert doc["kind"] == "rd3" and doc["r"] == 3 and doc["spr"]["certified"]
    assert doc["plant"]["input_names"] == ["fcs/elevator-pos-rad"]


@pytest.mark.parametrize("argv, words", [
    (["--aircraft", "f17", "--altitude-ft", "10000", "--speed-kt", "400"], "unknown JSBSim"),
    (["--aircraft", "f16", "--altitude-ft", "10000", "--speed-kt", "40"], "trimmable"),
    (["--aircraft", "f16", "--altitude-ft", "10000", "--speed-kt", "400", "--measure",
      "accelerations/Nz"], "depends directly"),
    (["--aircraft", "f16", "--altitude-ft", "10000", "--speed-kt", "400", "--axis",
      "lateral", "--with-fcs"], "derivative term"),
    (["--aircraft", "f16", "--altitude-ft", "10000", "--speed-kt", "400", "--with-fcs",
      "--actuator-order", "1"], "stated actuator"),
])
def test_linearize_bad_inputs_exit_2_write_nothing(tmp_path, capsys, argv, words):
    out = tmp_path / "o"
    rc = main(["jsbsim", "linearize", *argv, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and words in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_out_of_table_condition_refused():
    tr = Trim("f16", 10000.0, 400.0, {"aero/alpha-rad": 0.9, "velocities/mach": 0.6}, {})
    with pytest.raises(JSBSimError, match="outside the model's tables"):
        check_tables(tr)
    check_tables(Trim("f16", 10000.0, 400.0, {"aero/alpha-rad": 0.02, "velocities/mach": 0.6},
                      {}))


def _one_step(sc, t_final):
    """``sc`` with its first command step only (one complete segment in ``t_final``)."""
    (z, ch), = sc.commands.channels
    cmd = CommandSpec(((z, CommandChannel(ch.initial, ch.steps[:1])),), sc.commands.shaping_tau)
    return sc.replace(t_final=t_final, commands=cmd)


def test_closed_loop_30s_both_backends_equal_and_track(tmp_path):
    sc = _one_step(load_jsbsim_scenario("jsbsim-f16-pitch"), 30.0)
    runs = {b: run_jsbsim(sc, "rd1", backend=b, build_dir=tmp_path)
            for b in ("python", "compiled")}
    py, c = runs["python"], runs["compiled"]
    assert not py.diverged and not c.diverged
    # the same step Function in CasADi's VM and in C (-ffp-contract=off): equal to round-off
    assert np.max(np.abs(py.u - c.u)) <= 1e-12
    assert np.max(np.abs(py.z - c.z)) <= 1e-12
    m = jsbsim_metrics(c)
    assert m["success"], m["settled_error"]


def test_effectiveness_loss_changes_the_surface_use(tmp_path):
    sc = _one_step(load_jsbsim_scenario("jsbsim-f16-pitch"), 22.0)
    nominal = run_jsbsim(sc, "baseline")
    lossy = run_jsbsim(sc.replace(failures=(Failure("effectiveness", "elevator", 0.5, 0.0),)),
                       "baseline")
    assert not lossy.diverged
    trim = nominal.lin.trim.surfaces["elevator"]
    # the surface JSBSim sees is half the commanded deflection ...
    assert np.allclose(lossy.surface[:, 0], 0.5 * (trim + lossy.u[:, 0]), atol=1e-12)
    # ... and the integral action doubles the command to fly the same deflection
    k = np.searchsorted(lossy.t, 20.0)
    assert abs(lossy.z[k, 0] - lossy.z_cmd[k, 0]) < 0.05 * 0.0349
    assert abs(lossy.surface[k, 0] - nominal.surface[k, 0]) < 2e-3
    assert abs(lossy.u[k, 0] - nominal.u[k, 0]) > 0.5 * abs(trim)


def test_vfa_sim_on_jsbsim_scenario_writes_run(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)                 # the default --out: out/<scenario>-<kind>
    out = tmp_path / "out" / "jsbsim-f16-pitch-baseline"
    rc = main(["sim", "jsbsim-f16-pitch", "--controller", "baseline", "--t-final", "3"])
    assert rc == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["meta"]["config"]["scenario"]["aircraft"] == "f16"
    assert (out / "trajectory.npz").is_file()


def test_shipped_scenarios_parse_and_bad_keys_are_refused():
    from vfa.sim.jsbsim.scenario import jsbsim_scenario_names, parse_jsbsim_scenario
    from vfa.sim.scenarios.scenario import ScenarioError

    names = jsbsim_scenario_names()
    assert {"jsbsim-f16-pitch", "jsbsim-f16-pitch-high", "jsbsim-c172p-pitch",
            "jsbsim-f16-pitch-actuated",
            "jsbsim-f16-lateral"} <= set(names)
    for n in names:
        # rd3's controller has a 324 rad/s mode: 480 Hz keeps its RK4 step inside the region
        assert load_jsbsim_scenario(n).rate_hz == (480.0 if n == "jsbsim-f16-pitch-rd3"
                                                   else 120.0)
    base = {"name": "x", "t_final": 1.0, "commands": {},
            "plant": {"kind": "jsbsim", "aircraft": "f16", "altitude_ft": 1e4, "speed_kt": 400}}
    parse_jsbsim_scenario(base)
    for bad, words in (({"plant": {**base["plant"], "axis": "yaw"}}, "axis"),
                       ({"failures": {"effectiveness": [{"surface": "elevator",
                                                         "scale": 3.0}]}}, "scale"),
                       ({"turbulence": {"severity": 3, "gust": 1}}, "unknown"),
                       ({"actuators": {"order": 3}}, "0, 1 or 2"),
                       ({"actuators": {"order": 1, "omega_n": 30.0}}, "order 2"),
                       ({"actuators": {"order": 2, "zeta": 0.0}}, "> 0"),
                       ({"plant": {**base["plant"], "reference_units": 1}}, "true or false")):
        with pytest.raises(ScenarioError, match=words):
            parse_jsbsim_scenario({**base, **bad})


def test_clairvoyant_plant_is_the_failed_one(tmp_path):
    """The shared ``clairvoyant`` kind on a JSBSim scenario: the baseline's design procedure
    on the true plant (the elevator's column halved), flown from the nominal trim."""
    from vfa.sim.jsbsim.loop import true_linearization
    from vfa.sim.loop.clairvoyant import CLAIRVOYANT

    sc = load_jsbsim_scenario("jsbsim-f16-pitch").replace(
        failures=(Failure("effectiveness", "elevator", 0.5, 0.0),))
    nominal = linearize("f16", 10000.0, 400.0)
    true = true_linearization(sc)
    assert np.allclose(true.plant.B, 0.5 * nominal.plant.B, rtol=1e-6, atol=1e-9)
    assert np.allclose(true.plant.A, nominal.plant.A, rtol=1e-6, atol=1e-9)
    with pytest.raises(ValueError, match="t = 0"):
        true_linearization(sc.replace(failures=(Failure("stuck", "elevator", 1.0, 5.0),)))
    short = sc.replace(t_final=1.0)
    clair = run_jsbsim(short, CLAIRVOYANT)
    assert clair.controller == CLAIRVOYANT and not clair.diverged
    by_hand = run_jsbsim(short, "baseline", design=DESIGNS["rd1"](
        true.plant, **dict(dict(sc.design)["rd1"])))
    assert np.array_equal(clair.u, by_hand.u)           # the same law and design
    nominal_design = run_jsbsim(short, "baseline")
    assert np.max(np.abs(clair.u - nominal_design.u)) > 1e-6
    with pytest.raises(ValueError, match="no --design"):
        run_jsbsim(short, CLAIRVOYANT, design=DESIGNS["rd1"](true.plant))


def test_jsbsim_doctests():
    import doctest

    from vfa.sim.jsbsim import campaign, cli, evidence, linearize, loop, scenario

    for mod in (scenario, cli, linearize, campaign, loop, evidence):
        assert doctest.testmod(mod, optionflags=doctest.ELLIPSIS).failed == 0


def test_rd2_flies_the_stated_actuator_variant(tmp_path):
    sc = _one_step(load_jsbsim_scenario("jsbsim-f16-pitch-actuated"), 22.0)
    assert sc.actuator_order == 1
    run = run_jsbsim(sc, "rd2", backend="compiled", build_dir=tmp_path)
    m = jsbsim_metrics(run)
    assert m["success"], m["settled_error"]
    # the first-order lag sits between the command and the surface
    trim = run.lin.trim.surfaces["elevator"]
    k = np.searchsorted(run.t, 2.5)
    assert abs(run.surface[k, 0] - (trim + run.u[k, 0])) > 1e-6


def test_stuck_surface_sensor_bias_noise_and_turbulence():
    base = load_jsbsim_scenario("jsbsim-f16-pitch").replace(
        t_final=3.0, log_dt=1.0 / 120.0, failures=(Failure("stuck", "elevator", -2.0, 1.0),),
        sensor_bias=(("velocities/q-rad_sec", 0.01),),
        sensor_noise=(("attitude/theta-rad", 1e-3),))
    a = run_jsbsim(base, "baseline")
    assert not a.diverged
    after = a.t >= 1.0 - 1e-9
    assert np.all(a.surface[after, 0] == np.radians(-2.0))
    assert np.any(a.surface[~after, 0] != np.radians(-2.0))
    # at t = 0 JSBSim is at the trim: the measurements are the bias and the seeded noise
    noise0 = np.random.default_rng(base.seed).standard_normal(2)[1] * 1e-3
    assert a.y[0, 0] == pytest.approx(0.01, abs=1e-12)
    assert a.y[0, 1] == pytest.approx(noise0, abs=1e-12)
    again = run_jsbsim(base, "baseline")
    assert np.array_equal(a.y, again.y)               # reproducible from config + seed
    turb = run_jsbsim(base.replace(turbulence_severity=3, turbulence_w20_kt=30.0), "baseline")
    assert np.max(np.abs(turb.z - a.z)) > 1e-5         # JSBSim's turbulence moves the airframe


def test_vfa_sim_refuses_options_that_do_not_apply(tmp_path, capsys):
    rc = main(["sim", "jsbsim-f16-pitch", "--controller", "rd1", "--snapshot",
               "--out", str(tmp_path / "o")])
    assert rc == 2 and "--snapshot" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    rc = main(["sim", "jsbsim-f16-pitch", "--controller", "rd3", "--t-final", "1",
               "--out", str(tmp_path / "o")])
    assert rc == 2 and not (tmp_path / "o").exists()


def test_make_bench_has_the_jsbsim_rows():
    """``make bench`` (``vfa.sim.bench``) prints JSBSim alone as the reference, then the
    closed loop on both backends with its ratio to it (same run); speeds are not judged here
    (they depend on the machine's load)."""
    from vfa.sim.bench import BENCH_MODULES
    from vfa.sim.jsbsim.bench import run

    assert "vfa.sim.jsbsim.bench" in BENCH_MODULES
    rows = run(t_final=1.0)
    names = [r[0] for r in rows]
    assert names[0].startswith("jsbsim f16 alone") and all(r[1] > 0 for r in rows)
    for backend in ("compiled", "python"):
        x = next(r[1] for r in rows if r[0].startswith("jsbsim-f16-pitch rd1 closed loop, "
                                                          + backend))
        ratio = next(r[1] for r in rows if r[0] == f"  ratio to JSBSim alone ({backend})")
        assert ratio == pytest.approx(x / rows[0][1])


def test_cg_shift_moves_jsbsims_cg_by_the_stated_amount():
    """The CG-shift / added-mass failure goes through JSBSim's own mass and balance: the
    trim of the true plant has the weight plus the mass and the CG moved by the shift."""
    from vfa.sim.jsbsim.loop import true_linearization

    sc = load_jsbsim_scenario("jsbsim-f16-pitch")
    nom = linearize("f16", 10000.0, 400.0).trim
    true = true_linearization(sc.replace(mass_lb=1000.0, mass_shift_in=5.5, mass_start=0.0))
    nominal, shifted = nom.properties, true.trim.properties
    assert shifted["inertia/weight-lbs"] == pytest.approx(nominal["inertia/weight-lbs"] + 1000.0)
    assert shifted["inertia/cg-x-in"] - nominal["inertia/cg-x-in"] == pytest.approx(5.5,
                                                                                    rel=1e-9)
    assert shifted["inertia/cg-y-in"] == pytest.approx(nominal["inertia/cg-y-in"], abs=1e-9)
    # the heavier, aft-CG aircraft trims at another alpha and elevator
    assert abs(shifted["aero/alpha-rad"] - nominal["aero/alpha-rad"]) > 1e-5
    assert abs(true.trim.surfaces["elevator"] - nom.surfaces["elevator"]) > 1e-5


def test_second_order_actuator_step_is_exact():
    """The loop's second-order actuator (6.45) over one JSBSim step, command held: equal to
    an accurate ODE solution; the design plant has the same actuator (its poles)."""
    from scipy.integrate import solve_ivp
    from vfa.sim.jsbsim.loop import actuator_step

    sc = load_jsbsim_scenario("jsbsim-f16-pitch-rd3")
    assert (sc.actuator_order, sc.actuator_omega_n, sc.actuator_zeta) == (2, 30.0, 0.7)
    a11, a12, a21, a22 = actuator_step(sc)
    w, z, uc, d0, r0 = 30.0, 0.7, 0.1, -0.02, 0.5
    sol = solve_ivp(lambda t, x: [x[1], w * w * (uc - x[0]) - 2 * z * w * x[1]],
                    (0.0, sc.dt), [d0, r0], rtol=1e-12, atol=1e-14)
    d, r = uc + a11 * (d0 - uc) + a12 * r0, a21 * (d0 - uc) + a22 * r0
    assert np.allclose([d, r], sol.y[:, -1], rtol=1e-9, atol=1e-12)
    assert actuator_step(sc.replace(actuator_order=1, actuator_tau=0.05)) == \
        pytest.approx((1.0 - np.exp(-sc.dt / 0.05),))
    lin = linearize("f16", 10000.0, 400.0, actuator_order=2, reference_units=True)
    ev = np.linalg.eigvals(lin.plant.A)
    pole = complex(-z * w, w * np.sqrt(1 - z * z))
    assert np.min(np.abs(ev - pole)) < 1e-9 * w
    # reference units keep the integral errors in their units: C = [[C_p, 0], [0, I]] (4.4)
    assert lin.plant.C[-1, -1] == 1.0


def test_rd3_flies_jsbsim_both_backends_equal_and_tracks(tmp_path):
    """rd3 (held tuner states sampled once per step, ETDRK4 on its exponential groups) flies
    the f16 behind the stated second-order actuator: the Python and compiled backends run
    the same held-step Function (equal to round-off), it tracks the +2 deg step, and its
    adaptive parameters move (the held step updates them)."""
    sc = _one_step(load_jsbsim_scenario("jsbsim-f16-pitch-rd3"), 30.0)
    runs = {b: run_jsbsim(sc, "rd3", backend=b, build_dir=tmp_path)
            for b in ("python", "compiled")}
    py, c = runs["python"], runs["compiled"]
    assert not py.diverged and not c.diverged, (py.reason, c.reason)
    assert np.max(np.abs(py.u - c.u)) <= 1e-12
    assert np.max(np.abs(py.z - c.z)) <= 1e-12
    assert np.max(np.abs(py.xc_final - c.xc_final)) <= 1e-9 * max(1.0, np.abs(py.xc_final).max())
    m = jsbsim_metrics(c)
    assert m["success"], m["settled_error"]
    assert np.max(np.abs(c.params[-1] - c.params[0])) > 1e-9
    # the surface follows the command through the actuator, not at once
    trim = c.lin.trim.surfaces["elevator"]
    k = np.searchsorted(c.t, 2.05)
    assert abs(c.surface[k, 0] - (trim + c.u[k, 0])) > 1e-6


def test_law_options_reach_the_jsbsim_law():
    """A law's own option whose name starts with ``gamma_`` (rd3's ``gamma_omega``) reaches
    the law (it was dropped with the per-law gains ``gamma_<kind>``, silently); the per-law
    gains still select the law's ``gamma``; an unknown option is refused."""
    from vfa.sim.jsbsim.fdm import open_fdm
    from vfa.sim.jsbsim.loop import build_jsbsim_law, scenario_linearization

    sc = load_jsbsim_scenario("jsbsim-f16-pitch-rd3")
    lin = scenario_linearization(sc, open_fdm(sc.aircraft, sc.rate_hz))
    assert build_jsbsim_law(sc, "rd3", lin).options["gamma_omega"] == 0.01
    assert build_jsbsim_law(sc, "rd3", lin, gamma_omega=0.5).options["gamma_omega"] == 0.5
    picked = sc.replace(controller=(("gamma_rd3", 3.0), ("gamma_rd1", 7.0)))
    assert build_jsbsim_law(picked, "rd3", lin).config.gamma_phi == 3.0
    with pytest.raises(ValueError, match="gamma_omgea"):
        build_jsbsim_law(sc, "rd3", lin, gamma_omgea=0.5)
