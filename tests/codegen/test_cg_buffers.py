"""The ctypes layer hands C only memory it checked: wrong lengths, dtypes, strides and complex
data are refused with named errors, and every buffer the C code writes is exactly as long as
the code writes (each one placed against a guard page: one write past its end would fault)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from vfa.codegen.wrapper import CompiledClosedLoop, CompiledController, CompiledError


@pytest.fixture(scope="module")
def rd3(libraries):
    lib = libraries["rd3"]
    return lib, CompiledController(lib.shared, lib.controller_prefix, h=1e-6)


def _io(ctrl):
    return (np.zeros(ctrl.sizes["y"]), np.zeros(ctrl.sizes["zcmd"]),
            np.array([np.radians(10.0)]))


def test_cg_reassigned_state_view_is_refused(rd3):
    """Issue: ``ctrl.xc = view of 3 elements`` got 173 doubles written past its end."""
    _, ctrl = rd3
    with pytest.raises(ValueError, match=r"xc must have \d+ entries, got 3"):
        ctrl.xc = np.zeros(3)
    before = ctrl.xc.copy()
    ctrl.xc = before + 0.0  # a full-length assignment copies into the instance's buffer
    assert ctrl.xc is not before and np.array_equal(ctrl.xc, before)


def test_cg_strided_complex_and_wrong_dtype_are_refused(rd3):
    _, ctrl = rd3
    y, z, s = _io(ctrl)
    n = ctrl.sizes["xc"]
    with pytest.raises(ValueError, match="C-contiguous"):
        ctrl.xc = np.zeros(2 * n)[::2]
    with pytest.raises(ValueError, match="C-contiguous"):
        ctrl.step(np.zeros(2 * y.size)[::2], z, s)
    with pytest.raises(TypeError, match="complex"):
        ctrl.step(y + 1j, z, s)
    with pytest.raises(TypeError, match="complex"):
        ctrl.step(list(y + 0j), z, s)
    with pytest.raises(TypeError, match="float64"):
        ctrl.xc = np.zeros(n, dtype=np.float32)
    with pytest.raises(ValueError, match=r"y must have \d+ entries"):
        ctrl.step(np.zeros(y.size + 1), z, s)
    with pytest.raises(TypeError, match="real numbers"):
        ctrl.step(["a"] * y.size, z, s)
    with pytest.raises(ValueError, match="step h"):
        CompiledController(rd3[0].shared, rd3[0].controller_prefix, h=float("nan"))


def test_cg_closed_loop_run_arguments_checked(libraries):
    lib = libraries["rd2"]
    loop = CompiledClosedLoop(lib.shared, lib.closed_loop_prefix)
    x0, p = np.zeros(loop.nx), np.zeros(loop.np)
    r, noise = np.zeros((5, loop.nr)), np.zeros((3, loop.nn))
    with pytest.raises(ValueError, match=r"x0 must have \d+ entries"):
        loop.run(x0[:-1], p, r, noise, 0.005, 2, 1)
    with pytest.raises(TypeError, match="complex"):
        loop.run(x0 + 0j, p, r, noise, 0.005, 2, 1)
    with pytest.raises(ValueError, match=r"r \(stage samples\) must have"):
        loop.run(x0, p, r[:-1], noise, 0.005, 2, 1)
    with pytest.raises(TypeError, match="n_steps must be an integer"):
        loop.run(x0, p, r, noise, 0.005, 2.5, 1)
    with pytest.raises(ValueError, match="decim must be in"):
        loop.run(x0, p, r, noise, 0.005, 2, 0)
    with pytest.raises(CompiledError, match="NONFINITE_INPUT"):  # refused by the C driver
        loop.run(x0, p, r, noise, 0.0, 2, 1)


GUARDED = textwrap.dedent("""
    import mmap, sys
    import numpy as np
    from vfa.codegen.wrapper import CompiledClosedLoop, CompiledController, CompiledError

    PAGE = mmap.PAGESIZE
    keep = []

    def guarded(n):
        # n doubles ending exactly at a PROT_NONE page: a write past the end faults
        nbytes = 8 * n
        pages = -(-nbytes // PAGE) + 1
        m = mmap.mmap(-1, pages * PAGE)
        import ctypes
        libc = ctypes.CDLL(None)
        base = ctypes.addressof(ctypes.c_char.from_buffer(m))
        assert libc.mprotect(ctypes.c_void_p(base + (pages - 1) * PAGE), PAGE, 0) == 0
        start = (pages - 1) * PAGE - nbytes
        a = np.frombuffer(m, dtype=np.float64, count=n, offset=start)
        keep.append(m)
        return a

    lib, cprefix, lprefix = sys.argv[1], sys.argv[2], sys.argv[3]
    c = CompiledController(lib, cprefix, h=1e-6)
    c._xc, c._u, c._xc_dot = (guarded(c.sizes["xc"]), guarded(c.sizes["u"]),
                              guarded(c.sizes["xc_law"]))
    c._work = guarded(c._nwork)
    c._y, c._z, c._s = (guarded(c.sizes["y"]), guarded(c.sizes["zcmd"]),
                        guarded(c.sizes["sched"]))
    c.reset()
    y, z, s = np.full(c.sizes["y"], 1e-3), np.full(c.sizes["zcmd"], 1e-3), [0.17]
    for _ in range(3):
        c.step(y, z, s)
    c.rhs(np.array(c.xc[:c.sizes["xc_law"]]), y, z, s)
    loop = CompiledClosedLoop(lib, lprefix)
    n_steps, decim = 7, 2
    cap = loop.log_capacity(n_steps, decim)
    loop._log = guarded(cap * loop.nlog).reshape(cap, loop.nlog)
    loop.x_final = guarded(loop.nx)
    loop._work = guarded(loop._nwork)
    run = np.load(sys.argv[5])  # a real fig6-1b start: trim state, parameters, signals
    x0, p, r, noise = run["x0"], run["p"], run["r"], run["noise"]
    if sys.argv[4] == "overrun":  # the C entry point itself, with a log one row short of
        import ctypes as C        # the 4 rows this run writes (capacity 5 = 4 + divergence)
        from vfa.codegen.wrapper import _ptr
        short = guarded((cap - 2) * loop.nlog)
        nl, ke, why = C.c_long(0), C.c_long(0), C.c_int(0)
        loop._run(_ptr(x0), _ptr(p), _ptr(r.ravel()), _ptr(noise.ravel()), 0.005, n_steps,
                  decim, _ptr(loop.x_final), _ptr(short), C.byref(nl), C.byref(ke),
                  C.byref(why), loop._work.ctypes.data)
    out = loop.run(x0, p, r, noise, 0.005, n_steps, decim)
    print("ok", out["n_logged"], out["why"])
""")


N_STEPS = 7


@pytest.fixture(scope="module")
def run_inputs(fig6, controllers, tmp_path_factory):
    """``x0, p, r, noise`` of the first 7 steps of fig6-1b (``vfa.sim.loop.run_inputs``: what both
    backends feed the closed loop), so the guarded run fills its whole log."""
    from vfa.sim.loop.run_inputs import run_inputs as prepare

    sc, plant = fig6
    out = {}
    for kind, law in controllers.items():
        ri = prepare(sc.replace(t_final=N_STEPS * sc.dt), plant, law)
        assert (ri.n_steps, ri.r.shape[0], ri.noise.shape[0]) == (N_STEPS, 2 * N_STEPS + 1,
                                                                  N_STEPS + 1)
        path = tmp_path_factory.mktemp("guard") / f"{kind}.npz"
        np.savez(path, x0=ri.x0, p=ri.p, r=ri.r, noise=ri.noise)
        out[kind] = path
    return out


def _run_guarded(lib, mode: str, inputs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", GUARDED, str(lib.shared),
                           lib.controller_prefix, lib.closed_loop_prefix, mode, str(inputs)],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("kind", ["baseline", "rd3"])
def test_cg_no_write_outside_caller_buffers(libraries, run_inputs, kind):
    """Every buffer the C entry points write (state, control, derivative, work struct, log,
    final state) ends at a guard page; the controller step/rhs/init and a closed-loop run
    complete without a fault, so no entry point writes past the sizes the wrapper checks."""
    proc = _run_guarded(libraries[kind], "check", run_inputs[kind])
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert proc.stdout.split() == ["ok", "4", "0"], proc.stdout  # full log, run completed


def test_cg_guard_page_catches_an_overrun(libraries, run_inputs):
    """The guard-page set-up detects a real overrun: the C run given a log buffer one row
    short of what it writes (what an unchecked wrapper could hand over) faults."""
    proc = _run_guarded(libraries["baseline"], "overrun", run_inputs["baseline"])
    assert proc.returncode != 0 and not proc.stdout.startswith("ok"), proc.stdout
