"""Flight-processor builds (``vfa.codegen.cross``, zig cc) and their emulated runs
(``vfa.codegen.emulate``, unicorn): sizes, stack, no heap, no mutable statics; 1,000
recorded steps of the cross-compiled rd1 step equal the x86-64 build to round-off (double)
and stay within the single-precision bound (float); instructions per step counted."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

pytest.importorskip("ziglang")
pytest.importorskip("unicorn")

from vfa.codegen.cross import TARGETS, compile_for, cross_build, object_report  # noqa: E402
from vfa.codegen.emulate import build_harness, run_emulated, run_native  # noqa: E402

N_STEPS = 1000


@pytest.fixture(scope="module")
def recorded(fig6, controllers, build_dir):
    """rd1 and 1,000 recorded rows [y, zcmd, sched] of a compiled fig6-1b run from 5 s."""
    from vfa.sim.loop.simulate import simulate

    sc, plant = fig6
    law = controllers["rd1"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = simulate(sc, law, backend="compiled", plant=plant, t_final=11.0, log_dt=sc.dt,
                       build_dir=build_dir)
    k0 = round(5.0 / sc.dt)
    U = np.column_stack([res.y, res.z_cmd, res.extra["sched"]])[k0:k0 + N_STEPS]
    assert U.shape[0] == N_STEPS and np.abs(U[:, 0]).max() > 1e-4  # the loop is moving
    return law, sc.dt, U


#: Emulated in CI, every target: the harness links freestanding (no C library: rd1's objects
#: reference only memcpy and, on the Cortex-M4's single-precision FPU, fmaxf/fminf, compiled
#: from ``FREESTANDING_C``), so a cold zig cache builds no musl (link ~2 s per target).
EMULATED = ("aarch64", "cortex-m7", "cortex-m4")


@pytest.fixture(scope="module")
def objects(recorded, tmp_path_factory):
    """The cross build (objects and report, no link) of rd1 for a target and precision."""
    law = recorded[0]
    d = tmp_path_factory.mktemp("cross")
    cache = {}

    def get(target, precision):
        if (target, precision) not in cache:
            cache[target, precision] = cross_build(law, target, d, precision)
        return cache[target, precision]
    return get


@pytest.fixture(scope="module")
def builds(objects, recorded, tmp_path_factory):
    """The cross build linked into the static harness that replays the recorded inputs."""
    _, h, U = recorded
    d = tmp_path_factory.mktemp("harness")
    cache = {}

    def get(target, precision):
        if (target, precision) not in cache:
            cache[target, precision] = build_harness(objects(target, precision), U, d, h)
        return cache[target, precision]
    return get


@pytest.mark.parametrize("target", sorted(TARGETS))
def test_cg_cross_report(objects, target):
    """Every target: code in .text, nothing in .data/.bss or any writable section, no
    allocator reference, a stack bound along ctrl_step's call chain; Cortex-M4 (single-
    precision FPU) does double arithmetic in soft-float, Cortex-M7 (FPv5-D16) does not."""
    rep = objects(target, "double")
    assert rep["bytes"][".text"] > 1000 and rep["bytes"][".data"] == rep["bytes"][".bss"] == 0
    assert rep["clean"] and rep["heap_calls"] == [] and rep["mutable_statics"] == []
    assert rep["stack_chain"][0] == "vfa_rd1_ctrl_step" and rep["stack_bytes"] > 0
    soft = {"__aeabi_dmul", "__aeabi_dadd"} <= set(rep["external_calls"])
    assert soft == (target == "cortex-m4"), rep["external_calls"]
    assert rep["machine"] == {"cortex-m7": "arm", "cortex-m4": "arm", "aarch64": "aarch64",
                              "x86-64": "x86-64"}[target]


def test_cg_cross_checks_can_fail(tmp_path):
    """The hygiene check of a cross build flags a heap call and a mutable static (a file
    with ``malloc`` and a ``static int``) and a deeper call chain adds its frame."""
    src = tmp_path / "bad.c"
    src.write_text("#include <stdlib.h>\nstatic int calls;\n"
                   "__attribute__((noinline)) double *leaf(int n) {\n"
                   "  volatile double big[64]; int i; for (i = 0; i < 64; ++i) big[i] = n;\n"
                   "  ++calls;\n"
                   "  return (double *)malloc(sizeof(double) * (size_t)n + (size_t)big[0]); }\n"
                   "double *entry(int n) { double *p = leaf(n + 1); return p + 1; }\n")
    (obj,) = compile_for(TARGETS["aarch64"], [src], tmp_path / "o", tmp_path)
    rep = object_report([obj], "entry")
    assert rep["heap_calls"] == ["malloc"] and not rep["clean"]
    assert any(m.startswith("calls") for m in rep["mutable_statics"])
    assert rep["stack_bytes"] >= 64 * 8 and rep["stack_chain"][:2] == ["entry", "leaf"]


@pytest.fixture(scope="module")
def reference(builds, recorded):
    """The x86-64 builds (double, single) run natively."""
    law = recorded[0]
    return {p: run_native(builds("x86-64", p), len(law.u_names)) for p in ("double", "single")}


@pytest.mark.parametrize("target", EMULATED)
def test_cg_emulated_step_equals_x86_64(builds, reference, recorded, target):
    """1,000 recorded steps on the emulated CPU: status OK; double (aarch64, Cortex-M7)
    equal to the x86-64 build to 1e-12 of the largest |u| (round-off: another libm may
    differ in the last bit), single (all three, Cortex-M4 only in single: its soft-float
    double costs ~150k instructions per step, too slow to emulate here) equal to the
    x86-64 float build to 1e-5 and to the x86-64 double build to 1e-4 of the largest |u|;
    instructions per step and the measured stack are reported."""
    law = recorded[0]
    nu = len(law.u_names)
    u_ref, st_ref = reference["double"]
    assert (st_ref == 0).all() and np.abs(u_ref).max() > 1e-4
    for precision in (("single",) if target == "cortex-m4" else ("double", "single")):
        harness = builds(target, precision)
        assert harness["libc"] == "none", harness["undefined"]  # freestanding: no musl build
        run = run_emulated(harness, nu)
        assert run.u.shape == (N_STEPS, nu) and (run.status == 0).all()
        scale = np.abs(u_ref).max()
        if precision == "double":
            assert np.abs(run.u - u_ref).max() <= 1e-12 * scale
        else:
            assert np.abs(run.u - reference["single"][0]).max() <= 1e-5 * scale
            assert 0 < np.abs(run.u - u_ref).max() <= 1e-4 * scale  # float, not double
        ips = run.instructions_per_step
        assert ips is not None and ips.size == N_STEPS - 1 and ips.min() > 100
        assert run.stack_bytes is not None and 0 < run.stack_bytes < 64 * 1024
        print(f"{target} {precision}: {ips.mean():.0f} instructions/step (max {ips.max()}),"
              f" stack {run.stack_bytes} B")


def test_cg_emulator_matches_native_x86_64(builds, reference, recorded):
    """The emulator itself: the x86-64 harness under unicorn prints what it prints natively
    (bit for bit), so differences on other targets are the target's, not the emulator's."""
    law = recorded[0]
    run = run_emulated(builds("x86-64", "double"), len(law.u_names))
    np.testing.assert_array_equal(run.u, reference["double"][0])


def test_cg_single_precision_source_is_float(objects):
    """The single-precision C: casadi_real is float, no double libm call, no unsuffixed
    floating literal outside comments and preprocessor lines."""
    import re
    from pathlib import Path

    from vfa.codegen.precision import LIBM

    rep = objects("aarch64", "single")
    src = (Path(rep["include"]) / "vfa_rd1_single_cg.c").read_text()
    assert "#define casadi_real float" in src
    code = "\n".join(ln for ln in re.sub(r"/\*.*?\*/", "", src, flags=re.S).splitlines()
                     if not ln.lstrip().startswith("#"))
    assert not re.search(r"(?<![\w.])(" + "|".join(LIBM) + r")\(", code)
    assert re.search(r"(?<![\w.])(sinf|cosf|expf|sqrtf|fmaxf|fminf)\(", code)
    assert not re.search(r"(?<![\w.])\d+\.\d*(?:e[-+]?\d+)?(?![\w.])", code)


def test_cg_cli_target_writes_a_report_with_provenance(tmp_path, capsys):
    """``vfa codegen --design D.json --target x86-64 --out DIR`` (rd1 of the chapter-4
    plant): exit 0, ``DIR/x86-64-double/report.json`` with config (law, target, precision,
    step), code version, content hash, and a clean report (no heap, no mutable statics); an
    unknown target exits 2."""
    import json
    from pathlib import Path

    from vfa.model.provenance import content_hash
    from vfa.sim.cli import main

    plant = Path(__file__).resolve().parents[2] / "controller" / "plant_data" / \
        "thesis_4_43.json"
    design = tmp_path / "D.json"
    assert main(["design", "rd1", "--plant", str(plant), "--out", str(design)]) == 0
    out = tmp_path / "x"
    assert main(["codegen", "--design", str(design), "--target", "x86-64", "--out",
                 str(out)]) == 0
    doc = json.loads((out / "x86-64-double" / "report.json").read_text())
    assert doc["config"]["target"] == "x86-64" and doc["config"]["step"] == 0.005
    assert doc["config"]["law"].startswith("rd1") and doc["code_version"]
    assert doc["content_hash"] == content_hash(doc["report"])
    rep = doc["report"]
    assert rep["clean"] and not rep["heap_calls"] and not rep["mutable_statics"]
    assert rep["bytes"][".data"] == 0 and rep["bytes"][".bss"] == 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["codegen", "--design", str(design), "--target", "z80", "--out", str(out)])
    assert exc.value.code == 2
