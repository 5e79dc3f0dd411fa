"""FMI 2.0 / 3.0 co-simulation FMUs of the controllers (``vfa.codegen.fmu``): valid per
fmpy's validator, fmpy's ``simulate_fmu`` on a recorded closed-loop input signal reproduces
the compiled controller, instances are independent (two side by side, instantiate / reset /
free twice), a NaN input is an FMI error with a logged message, and ``vfa codegen --fmu``
(rd3's FMU at its 2 ms step against a sampled rd3 run: ``test_cg_sampled_rule.py``).

The recorded signal is the measurements, commands and scheduling variable of a 60 s
compiled fig6-1b rd1 run (commands from 5 s on) at every step, and the issue's 600 s record
(fig4-5b rd1, 120,001 points, ~20 s)."""

from __future__ import annotations

import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402
from fmu_driver import run2 as _run2  # noqa: E402
from fmu_driver import slave2 as _slave2  # noqa: E402
from vfa.codegen.build import build_library  # noqa: E402
from vfa.codegen.fmu import export_fmu  # noqa: E402
from vfa.codegen.wrapper import CompiledController  # noqa: E402

T_RECORD = 60.0
PLANT_4_43 = Path(__file__).resolve().parents[2] / "controller" / "plant_data" / \
    "thesis_4_43.json"
UNITS = {"q": "rad/s", "eta": "rad", "Az": "ft/s2", "u_e": "rad", "u_a": "rad"}


@pytest.fixture(scope="module")
def recorded(fig6, controllers, build_dir):
    """(law rd1, h, input names, (n, n_in) recorded inputs, closed-loop u)."""
    from vfa.sim.loop.simulate import simulate

    sc, plant = fig6
    law = controllers["rd1"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = simulate(sc, law, backend="compiled", plant=plant, t_final=T_RECORD,
                       log_dt=sc.dt, build_dir=build_dir)
    assert not res.diverged and res.t.size == round(T_RECORD / sc.dt) + 1
    names = ([f"y.{n}" for n in law.y_names] + [f"zcmd.{n}" for n in law.z_names]
             + ["sched.eta"])
    U = np.column_stack([res.y, res.z_cmd, res.extra["sched"]])
    return law, sc.dt, names, U, res.u


def _signal(names, U, h):
    sig = np.zeros(U.shape[0], dtype=[("time", float)] + [(n, float) for n in names])
    sig["time"] = np.arange(U.shape[0]) * h
    for i, n in enumerate(names):
        sig[n] = U[:, i]
    return sig


@pytest.fixture(scope="module")
def fmus(recorded, tmp_path_factory):
    law, h, *_ = recorded
    d = tmp_path_factory.mktemp("fmu")
    return {v: export_fmu(law, d / f"rd1_fmi{v}.fmu", fmi=v, h=h, units=UNITS)
            for v in (2, 3)}


@pytest.mark.parametrize("fmi", [2, 3])
def test_cg_fmu_valid_and_reproduces_compiled_controller(recorded, fmus, build_dir, fmi):
    """validate_fmu reports nothing; simulate_fmu on the recorded signal gives, at every
    communication point, the output of the compiled embedding library (``vfa_rd1_ctrl_step``
    and ``_ctrl_rhs`` driven by the same inputs) to 1e-12 of its largest value; the model
    structure declares the outputs' direct dependencies; the tracking-error outputs
    are the recorded z - z_cmd; the FMU is a source FMU with a linux binary."""
    law, h, names, U, u_loop = recorded
    path = fmus[fmi]
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as zf:
        files = set(zf.namelist())
    plat = "linux64" if fmi == 2 else "x86_64-linux"
    assert {f"binaries/{plat}/vfa_rd1.so", "sources/vfa_rd1_cg.c", "sources/vfa_rd1_fmi.c",
            "modelDescription.xml"} <= files
    md = read_model_description(str(path))
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["y.q"] == "rad/s" and units["u.u_e"] == "rad" and units["y.Az"] == "ft/s2"
    causal = {v.name: v.causality for v in md.modelVariables}
    assert causal["Theta0[1,1]"] == "parameter" and causal["gamma_theta"] == "local"
    outs = [f"u.{n}" for n in law.u_names] + [f"e.{n}" for n in law.z_names]
    res, got, ref = _fmu_and_library(path, law, h, names, U, build_dir, outs)
    err = np.abs(got - ref).max() / np.abs(ref).max()
    assert err <= 1e-12, err
    deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    assert deps["u.u_e"] == {"sched.eta"}, deps  # rd1: no feedthrough of y, gains in eta
    # the FMU's sampled-data controller flies the recorded loop's commands: its u follows
    # the closed loop's (which sees the plant at the RK4 stages) to a few per cent
    assert np.abs(got - u_loop).max() < 0.05 * np.abs(u_loop).max()
    e = np.column_stack([res[o] for o in outs[len(law.u_names):]])
    z_idx = [law.y_names.index(z) for z in law.z_names]
    ny, nz = len(law.y_names), len(law.z_names)
    np.testing.assert_array_equal(e[1:], U[:-1, z_idx] - U[:-1, ny:ny + nz])


def _fmu_and_library(path, law, h, names, U, build_dir, outs):
    """simulate_fmu on the recorded inputs ``U`` and the compiled embedding library driven
    by the same inputs: (fmpy result, FMU u, library u) at every communication point."""
    n = U.shape[0]
    res = simulate_fmu(str(path), start_time=0.0, stop_time=(n - 1) * h, output_interval=h,
                       input=_signal(names, U, h), output=outs)
    assert res.shape[0] == n
    got = np.column_stack([res[o] for o in outs[: len(law.u_names)]])
    lib = build_library(law.kind, law, None, build_dir)
    ctrl = CompiledController(lib.shared, lib.controller_prefix, h=h)
    ny, nz = len(law.y_names), len(law.z_names)
    # fmpy records after doStep(t_k), before the inputs of t_{k+1} are set: the output at
    # the new state and the held inputs
    ref = [ctrl.rhs(ctrl.xc, U[0, :ny], U[0, ny:ny + nz], U[0, -1:])[1]]
    for r in U[:-1]:
        ctrl.step(r[:ny], r[ny:ny + nz], r[-1:])
        ref.append(ctrl.rhs(ctrl.xc, r[:ny], r[ny:ny + nz], r[-1:])[1])
    return res, got, np.array(ref)


def test_cg_fmu_600s_record_reproduces_compiled_controller(build_dir, tmp_path):
    """The issue's check on a 600 s closed-loop record: fig4-5b rd1 (shipped commands,
    compiled run to 600 s, every step), simulate_fmu of the FMI 2 FMU equals the compiled
    embedding library driven by the same inputs to 1e-12 of max |u| at all 120,001 points."""
    from vfa.sim.loop.controllers import build_controller, build_design
    from vfa.sim.loop.simulate import simulate
    from vfa.sim.scenarios.scenario import load_scenario

    sc = load_scenario("fig4-5b").replace(t_final=600.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        law = build_controller(sc, "rd1", design=build_design(sc, "rd1"))
        rec = simulate(sc, law, backend="compiled", log_dt=sc.dt, build_dir=build_dir)
    assert not rec.diverged and rec.t.size == round(600.0 / sc.dt) + 1
    assert np.abs(rec.z_cmd).max() > 0  # commanded within the record
    names = ([f"y.{n}" for n in law.y_names] + [f"zcmd.{n}" for n in law.z_names]
             + ["sched.eta"])
    U = np.column_stack([rec.y, rec.z_cmd, rec.extra["sched"]])
    path = export_fmu(law, tmp_path / "rd1.fmu", fmi=2, h=sc.dt)
    _, got, ref = _fmu_and_library(path, law, sc.dt, names, U, build_dir,
                                   [f"u.{n}" for n in law.u_names])
    assert np.abs(ref).max() > 1e-3
    err = np.abs(got - ref).max() / np.abs(ref).max()
    print(f"600 s record: max |u_fmu - u_lib| / max |u| = {err:.2e}")
    assert err <= 1e-12, err


class _Log:
    """An FMI 2 callback structure whose logger keeps the messages."""

    def __init__(self):
        from fmpy import calloc, free

        self.messages: list[tuple[int, str]] = []

        def logger(env, name, status, category, message):
            self.messages.append((status, message.decode()))

        self.cb = fmi2CallbackFunctions()
        self.cb.logger = fmi2CallbackLoggerTYPE(logger)
        self.cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)


def test_cg_fmu_reentrant_instances(recorded, fmus):
    """Two instances of one FMU in one process, stepped interleaved on different inputs,
    equal their solo runs bit for bit; instantiate / reset / free twice gives the same run;
    a fixed parameter (initial Theta) set before initialization changes the run and reset
    restores its start value."""
    law, h, _, U, _ = recorded
    n = 200
    U = U[round(6.0 / h):]  # from 6 s on: the first command step is at 5 s
    path = fmus[2]
    solo = {}
    for cycle in range(2):
        s, vr = _slave2(path, f"solo{cycle}")
        a = _run2(s, vr, law, U, h, n)
        s.reset()
        b = _run2(s, vr, law, U, h, n)
        s.terminate()
        s.freeInstance()
        np.testing.assert_array_equal(a, b)
        solo[cycle] = a
    np.testing.assert_array_equal(solo[0], solo[1])
    U2 = U[::-1].copy()
    s2, vr = _slave2(path, "alone")
    alone2 = _run2(s2, vr, law, U2, h, n)
    s2.freeInstance()
    A, vra = _slave2(path, "A")
    B, vrb = _slave2(path, "B")
    for s in (A, B):
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
    ins = [vra[f"y.{k}"] for k in law.y_names] + [vra[f"zcmd.{k}"] for k in law.z_names] + [
        vra["sched.eta"]]
    outs = [vra[f"u.{k}"] for k in law.u_names]
    ra, rb = [], []
    for k in range(n):
        A.setReal(ins, list(U[k]))
        B.setReal(ins, list(U2[k]))
        ra.append(A.getReal(outs))
        rb.append(B.getReal(outs))
        B.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        A.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
    np.testing.assert_array_equal(np.array(ra), solo[0])
    np.testing.assert_array_equal(np.array(rb), alone2)
    # the parameter: Theta0[1,1] set before initialization, restored by reset
    p = vra["Theta0[1,1]"]
    start = A.getReal([p])[0]
    A.reset()
    A.setReal([p], [start + 0.5])
    changed = _run2(A, vra, law, U, h, n)
    assert np.abs(changed - solo[0]).max() > 1e-3 * np.abs(solo[0]).max()
    A.reset()
    assert A.getReal([p])[0] == start
    np.testing.assert_array_equal(_run2(A, vra, law, U, h, n), solo[0])
    A.freeInstance()
    B.freeInstance()


def test_cg_fmu_nan_input_is_fmi_error_with_message(recorded, fmus):
    """A NaN measurement: fmi2SetReal returns fmi2Error (fmpy raises) and the logger gets a
    message naming the input; the instance then refuses doStep until reset, after which
    it runs normally. FMI 3: fmi3SetFloat64 returns fmi3Error with a logged message; a
    communication step that is not a multiple of the controller step is an error too."""
    law, h, _, U, _ = recorded
    log = _Log()
    s, vr = _slave2(fmus[2], "nan", log)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    with pytest.raises(FMICallException) as exc:
        s.setReal([vr["y.q"]], [float("nan")])
    assert exc.value.status == 3  # fmi2Error
    assert any(st == 3 and "input y.q" in m and "not finite" in m for st, m in log.messages)
    with pytest.raises(FMICallException):
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=h)
    s.reset()
    np.testing.assert_array_equal(_run2(s, vr, law, U, h, 5),
                                  _reference_first(fmus[2], law, U, h))
    s.freeInstance()

    md = read_model_description(str(fmus[3]))
    msgs: list[str] = []
    s3 = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmus[3])),
                   modelIdentifier=md.coSimulation.modelIdentifier, instanceName="nan3")
    s3.instantiate(logMessage=lambda env, st, cat, msg: msgs.append(msg.decode()))
    vr3 = {v.name: v.valueReference for v in md.modelVariables}
    s3.enterInitializationMode(startTime=0.0)
    s3.exitInitializationMode()
    with pytest.raises(FMICallException) as exc:
        s3.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.7 * h)
    assert exc.value.status == 3 and any("whole multiple" in m for m in msgs)
    s3.reset()
    s3.enterInitializationMode(startTime=0.0)
    s3.exitInitializationMode()
    with pytest.raises(FMICallException) as exc:
        s3.setFloat64([vr3["sched.eta"]], [float("inf")])
    assert exc.value.status == 3 and any("input sched.eta" in m for m in msgs)
    s3.freeInstance()


def _reference_first(path, law, U, h):
    s, vr = _slave2(path, "ref")
    rows = _run2(s, vr, law, U, h, 5)
    s.freeInstance()
    return rows


def test_cg_cli_fmu(tmp_path):
    """``vfa codegen --design D.json --fmu OUT.fmu --fmi 3`` writes a valid FMU of the
    record's law, ``vfa codegen --fmu OUT.fmu --controller rd1`` one of the scenario's
    gain-table law; a name without .fmu, or --precision without --fmu/--target, exit 2 and
    write nothing."""
    from vfa.sim.cli import main

    design = tmp_path / "D.json"
    assert main(["design", "rd1", "--plant", str(PLANT_4_43), "--out", str(design)]) == 0
    out = tmp_path / "c.fmu"
    assert main(["codegen", "--design", str(design), "--fmu", str(out), "--fmi", "3"]) == 0
    assert validate_fmu(str(out)) == []
    md = read_model_description(str(out))
    assert md.fmiVersion == "3.0" and md.coSimulation.modelIdentifier == "vfa_rd1"
    assert {v.name for v in md.modelVariables} >= {"y.q", "y.Az", "zcmd.Az", "u.delta_e",
                                                   "e.Az", "sched.eta", "h"}
    # the VFA gain-table law of the scenario (fig6-1b), step = the scenario's dt
    tab = tmp_path / "t.fmu"
    assert main(["codegen", "--fmu", str(tab), "--controller", "rd1"]) == 0
    assert validate_fmu(str(tab)) == []
    md = read_model_description(str(tab))
    assert md.defaultExperiment.stepSize == "0.005" and md.fmiVersion == "2.0"
    assert {"sched.eta", "u.u_e", "u.u_a", "e.eta", "e.Az", "Lambda0[2,2]"} <= {
        v.name for v in md.modelVariables}
    bad = tmp_path / "x.zip"
    assert main(["codegen", "--design", str(design), "--fmu", str(bad)]) == 2
    assert main(["codegen", "--precision", "single", "--out", str(tmp_path / "o")]) == 2
    assert not bad.exists() and not (tmp_path / "o").exists()


def test_cg_single_precision_refused_for_rd3(controllers, tmp_path):
    """rd3 in single precision is refused (no closed-loop run validates it:
    codegen/README.md) with a message naming the tuner groups, before anything is written;
    rd1 single exports and validates."""
    from vfa.codegen.cross import cross_build

    with pytest.raises(ValueError, match=r"single precision breaks rd3.*g_Omega"):
        export_fmu(controllers["rd3"], tmp_path / "r.fmu", precision="single")
    with pytest.raises(ValueError, match="single precision breaks"):
        cross_build(controllers["rd3"], "aarch64", tmp_path / "c", "single")
    assert not list(tmp_path.iterdir())
    p = export_fmu(controllers["rd1"], tmp_path / "s.fmu", precision="single")
    assert validate_fmu(str(p)) == []
    with zipfile.ZipFile(p) as zf:
        assert "binaries/linux64/vfa_rd1_single.so" in zf.namelist()
