"""Embedded rules of the generated libraries: no allocator, no mutable static data, strict
C99, non-finite inputs rejected with an error code."""

from __future__ import annotations

import re
import subprocess

import numpy as np
import pytest
from vfa.codegen import toolchain
from vfa.codegen.wrapper import CompiledClosedLoop, CompiledController, CompiledError

KINDS = ("baseline", "rd1", "rd2", "rd3")


@pytest.mark.parametrize("kind", KINDS)
def test_cg_nm_no_allocator_no_mutable_static(libraries, kind):
    lib = libraries[kind]
    objects = sorted((lib.directory / "obj").glob("*.o"))
    assert objects
    for path in [lib.static, lib.shared, *objects]:
        syms = toolchain.symbols(path)
        names = {s.name for s in syms}
        assert not names & toolchain.ALLOCATORS, (path.name, names & toolchain.ALLOCATORS)
        mutable = [s for s in syms if s.kind in "DdBbCGgSs"]
        if path.suffix == ".so":
            # only the two symbols the linker synthesises for any shared object
            assert {s.name for s in mutable} <= toolchain.LINKER_SYMBOLS, mutable
        else:
            assert mutable == [], (path.name, mutable)
    # the linker symbols are bookkeeping only: the shared object has no .data/.bss at all
    sections = toolchain.section_sizes(lib.shared)
    assert not [k for k in toolchain.MUTABLE_SECTIONS if sections.get(k, 0)], sections
    assert toolchain.hygiene_violations(lib.shared) == []
    assert toolchain.hygiene_violations(lib.static) == []
    dyn = toolchain.symbols(lib.shared, dynamic=True)
    assert not [s for s in dyn if s.kind in "DdBbCGgSs"], "exported mutable data"
    assert not {s.name for s in dyn} & toolchain.ALLOCATORS


@pytest.mark.parametrize("kind", KINDS)
def test_cg_sources_strict_c99(libraries, kind):
    """The generated C compiles with gcc -std=c99 -pedantic -Wall (warnings = errors) and
    contains no allocator call nor a non-const file-scope/static variable."""
    src = libraries[kind].include
    for c in sorted(src.glob("*.c")):
        subprocess.run(["gcc", "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror",
                        "-Wno-unused-parameter", f"-I{src}", "-fsyntax-only", str(c)],
                       check=True, capture_output=True)
        text = c.read_text()
        assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", text), c.name
        for line in text.splitlines():
            if re.match(r"\s*static\s", line) and "(" not in line.split("=")[0]:
                assert "const" in line, f"{c.name}: non-const static: {line.strip()}"


def test_cg_controller_rejects_nonfinite(libraries, controllers):
    lib = libraries["rd3"]
    ctrl = CompiledController(lib.shared, lib.controller_prefix, h=0.005)
    c = controllers["rd3"]
    y, z = np.zeros(len(c.y_names)), np.zeros(len(c.z_names))
    x_before = ctrl.xc.copy()
    for bad_y, bad_z, bad_s in ((np.nan, 0.0, 0.17), (0.0, np.inf, 0.17), (0.0, 0.0, np.nan)):
        with pytest.raises(CompiledError, match="NONFINITE_INPUT"):
            ctrl.step(y + bad_y, z + bad_z, [bad_s])
    assert np.array_equal(ctrl.xc, x_before), "state changed by a rejected call"
    ctrl.xc[3] = np.nan
    with pytest.raises(CompiledError, match="NONFINITE_INPUT"):
        ctrl.step(y, z, [0.17])


def test_cg_closed_loop_rejects_nonfinite(libraries):
    lib = libraries["baseline"]
    loop = CompiledClosedLoop(lib.shared, lib.closed_loop_prefix)
    n = 10
    x0 = np.ones(loop.nx)
    p = np.ones(loop.np)
    r = np.zeros((2 * n + 1, loop.nr))
    noise = np.zeros((n + 1, loop.nn))
    for arr in (x0, p, r, noise):
        arr.flat[0] = np.nan
        with pytest.raises(CompiledError, match="NONFINITE_INPUT"):
            loop.run(x0, p, r, noise, 0.005, n, 1)
        arr.flat[0] = 0.0 if arr is not x0 and arr is not p else 1.0
    with pytest.raises(CompiledError, match="NONFINITE_INPUT"):
        loop.run(x0, p, r, noise, float("nan"), n, 1)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_cg_closed_loop_finite_scan_every_position(libraries, bad):
    """The driver's branch-free (vectorized) finiteness scan finds a non-finite value at any
    position of x0 (vector body, remainder, first, last) and lets every finite double through
    (largest, smallest subnormal, negative zero)."""
    lib = libraries["rd3"]
    loop = CompiledClosedLoop(lib.shared, lib.closed_loop_prefix)
    r, noise = np.zeros((1, loop.nr)), np.zeros((1, loop.nn))
    p = np.zeros(loop.np)
    for i in sorted({0, 1, 3, 4, loop.nx // 2, loop.nx - 2, loop.nx - 1}):
        x0 = np.zeros(loop.nx)
        x0[i] = bad
        with pytest.raises(CompiledError, match="NONFINITE_INPUT"):
            loop.run(x0, p, r, noise, 0.005, 0, 1)
    for v in (np.finfo(float).max, -np.finfo(float).max, 5e-324, -0.0):
        out = loop.run(np.full(loop.nx, v), p, r, noise, 0.005, 0, 1)
        assert out["n_logged"] == 1


def test_cg_hygiene_check_detects_violations(tmp_path):
    """The nm/size checks do flag a static counter and an allocator call."""
    src = tmp_path / "bad.c"
    src.write_text("#include <stdlib.h>\nstatic int counter;\nint bump(void) { return ++counter; }"
                   "\ndouble *grab(void) { return malloc(8); }\n")
    objs = toolchain.compile_objects([src], tmp_path)
    so = toolchain.link_shared(objs, tmp_path / "libbad.so")
    for path in (objs[0], so):
        bad = toolchain.hygiene_violations(path)
        assert any("malloc" in b for b in bad), bad
        assert any("counter" in b or ".bss" in b for b in bad), bad
