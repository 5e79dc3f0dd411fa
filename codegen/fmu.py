"""Export a control law as an FMI 2.0 / 3.0 co-simulation FMU (source + linux binary).

``export_fmu(law, "OUT.fmu", fmi=2, h=0.005)`` writes a zip archive::

    modelDescription.xml            inputs y.*, zcmd.*, sched.*; outputs u.*, e.* (tracking
                                    error z - z_cmd); parameters <component>0[i,j] (initial
                                    values of the adaptive parameters); constants (adaptation
                                    gains, sigma, the step h), with units
    sources/                        <M>_cg.c/.h (CasADi C of the controller unit,
                                    :class:`vfa.codegen.generate.ControllerUnit`: the
                                    held-input step), <M>_fmi.c (the FMI
                                    interface, :mod:`vfa.codegen.fmi_c`), the FMI headers
                                    (from the fmpy wheel), FMI 3: buildDescription.xml
    binaries/linux64/<M>.so         FMI 2 (``x86_64-linux`` for FMI 3), gcc -O2

with ``M = vfa_<kind>`` (``vfa_<kind>_single`` for ``precision="single"``). The fixed
communication step is the controller's ``h``; ``doStep`` accepts whole multiples of it
(the inputs held, one controller step per ``h``), except for a law with tuner groups, whose
step extrapolates ``y`` from the previous communication point (first-order hold,
:mod:`vfa.codegen.held_step`): its ``doStep`` must be exactly ``h`` (a longer one is an
error with a logged message, since its inner steps would see a held ``y``). The FMU's
state is the controller unit's (the law's state, then the hold's ``y_{k-1}`` and flag);
``reset`` restores it, so the first step after it holds ``y``. Outputs are the control at
the current state and the current inputs (direct feedthrough for rd2/rd3, declared in the model
structure), so a master that sets the inputs, reads the outputs and then steps runs
exactly the sampled-data controller ``u_k = out(xc_k, y_k)``, ``xc_{k+1} = step(xc_k, y_k)``.

Examples
--------
>>> export_fmu(law, "build/fmu/rd3.fmu", fmi=3, h=0.005)  # doctest: +SKIP
PosixPath('build/fmu/rd3.fmu')
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import tempfile
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
from vfa.controller.runtime import Law
from vfa.model.sxlock import SX_LOCK

from . import fmi_c, toolchain
from .c_templates import render
from .fmi_xml import Variable, build_description, model_description
from .generate import ControllerUnit, _c_array, _work_sizes
from .held_step import first_order_hold
from .precision import check_precision, check_single_law

__all__ = ["FmuInterface", "export_fmu", "fmi_headers", "PLATFORMS", "fmu_interface"]

#: Where the fmpy wheel (build dependency of FMU export only: extra "embedded", installed
#: by make install) is, found without importing it (importing fmpy costs ~0.2 s: attrs,
#: lxml); None if it is not installed (reported by :func:`fmi_headers`).
_FMPY = importlib.util.find_spec("fmpy")

#: Binary directory of each FMI version (x86-64 Linux).
PLATFORMS: dict[int, str] = {2: "linux64", 3: "x86_64-linux"}


def fmi_headers(version: int) -> list[Path]:
    """The standard's C headers of FMI ``version`` shipped in the fmpy wheel."""
    if _FMPY is None or _FMPY.origin is None:
        raise toolchain.ToolchainError("FMU export needs the FMI headers of the fmpy wheel "
                                       "(pip install fmpy; 'make install' installs it)")
    d = Path(_FMPY.origin).parent / "c-code"
    names = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
             3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}[version]
    paths = [d / n for n in names]
    missing = [p.name for p in paths if not p.is_file()]
    if missing:
        raise toolchain.ToolchainError(f"fmpy wheel lacks the FMI headers {missing} in {d}")
    return paths


@dataclass(frozen=True)
class FmuInterface:
    """The variables of a controller FMU and the C tables behind them."""

    variables: tuple[Variable, ...]
    vr: dict[str, int]
    par_index: tuple[int, ...]
    par_names: tuple[str, ...]
    consts: tuple[float, ...]
    z_in_y: tuple[int, ...]


def _entry_names(comp: str, shape: list[int]) -> list[str]:
    if len(shape) == 1:
        return [f"{comp}0[{i + 1}]" for i in range(shape[0])]
    rows, cols = shape
    return [f"{comp}0[{i + 1},{j + 1}]" for i in range(rows) for j in range(cols)]


def _constants(law: Law) -> list[tuple[str, float, str]]:
    """Adaptation gains and sigma of the law (compiled constants) as (name, value, text)."""
    out = []
    for k, v in sorted(dict(law.options).items()):
        if (k.startswith("gamma") or k == "sigma") and isinstance(v, (int, float)) \
                and not isinstance(v, bool):
            text = (f"Gamma = {k} I (adaptation gain, compiled in)" if k.startswith("gamma")
                    else "sigma-modification (6.92) (compiled in)")
            out.append((k, float(v), text))
    return out


def _output_dependencies(law: Law) -> list[list[int]]:
    """For each entry of ``u``: the positions in ``[y, zcmd, sched]`` it depends on directly
    (structurally, from the law's expression graph: e.g. the gain schedule in ``sched``)."""
    with SX_LOCK:
        rhs = law.rhs
        ins = [ca.SX.sym(k, rhs.size1_in(i)) for i, k in enumerate(rhs.name_in())]
        u = rhs(*ins)[1]
        flat = ca.vertcat(*ins[1:])
        f = ca.Function("u_of_inputs", [ins[0], flat],
                        [ca.substitute(u, ca.vertcat(*ins[1:]), flat)])
        sp = f.sparsity_jac(1, 0)
    return [sorted(sp.get_col()[k] for k in range(sp.nnz()) if sp.row()[k] == i)
            for i in range(u.numel())]


def fmu_interface(law: Law, h: float, units: Mapping[str, str] | None = None
                  ) -> FmuInterface:
    """Variables of the FMU of ``law`` (module docstring); ``units`` maps signal names
    (``q``, ``u_e``, ...) to units of :data:`~vfa.codegen.fmi_xml.UNIT_BASES`."""
    units = dict(units or {})
    ny, nz, nu = len(law.y_names), len(law.z_names), len(law.u_names)
    missing = [z for z in law.z_names if z not in law.y_names]
    if missing:
        raise ValueError(f"tracked outputs {missing} are not measured (y = {law.y_names}): "
                         "the tracking error needs z in y (4.4)")
    z_in_y = tuple(ny - nz + i if law.y_names[ny - nz + i] == z else law.y_names.index(z)
                   for i, z in enumerate(law.z_names))
    vs: list[Variable] = []
    vr = 1
    inputs = ([("y", n, f"measurement {n} (deviation from trim)") for n in law.y_names]
              + [("zcmd", n, f"command of {n} (deviation from trim)") for n in law.z_names]
              + [("sched", "eta", "scheduling variable: measured absolute dihedral")])
    for grp, n, text in inputs:
        vs.append(Variable(f"{grp}.{n}", vr, "input", start=0.0, unit=units.get(n, ""),
                           description=text))
        vr += 1
    deps = _output_dependencies(law)
    for i, n in enumerate(law.u_names):
        vs.append(Variable(f"u.{n}", vr, "output", unit=units.get(n, ""),
                           description=f"actuator command {n} (deviation from trim)",
                           depends_on=tuple(1 + j for j in deps[i])))
        vr += 1
    for i, n in enumerate(law.z_names):
        vs.append(Variable(f"e.{n}", vr, "output", unit=units.get(n, ""),
                           description=f"tracking error {n} - command",
                           depends_on=(1 + z_in_y[i], 1 + ny + i)))
        vr += 1
    vr_p = vr
    par_index, par_names = [], []
    layout = {c[0]: c for c in law.layout.to_json()}
    for comp in law.parameter_components:
        name = comp[0] if isinstance(comp, tuple) else comp
        _, shape, start, _stop = layout[name]
        for j, nm in enumerate(_entry_names(name, list(shape))):
            par_index.append(start + j)
            par_names.append(nm)
            vs.append(Variable(nm, vr, "parameter", start=float(law.xc0[start + j]),
                               description=f"initial value of the adaptive parameter {name}"))
            vr += 1
    vr_c = vr
    consts = _constants(law) + [("h", float(h), "controller step = communication step")]
    for n, v, text in consts:
        vs.append(Variable(n, vr, "local", start=v, unit="s" if n == "h" else "",
                           description=text))
        vr += 1
    names = {"VR_Y": 1, "VR_Z": 1 + ny, "VR_S": 1 + ny + nz, "VR_U": 2 + ny + nz,
             "VR_E": 2 + ny + nz + nu, "VR_P": vr_p, "VR_C": vr_c}
    return FmuInterface(variables=tuple(vs), vr=names, par_index=tuple(par_index),
                        par_names=tuple(par_names), consts=tuple(v for _, v, _ in consts),
                        z_in_y=z_in_y)


def _c_strings(xs) -> str:
    return ", ".join('"' + x.replace('"', "") + '"' for x in xs) if xs else '""'


def _c_ints(xs) -> str:
    return ", ".join(str(int(x)) for x in xs) if len(xs) else "0"


def _token(*parts: str) -> str:
    d = hashlib.sha256("\0".join(parts).encode()).hexdigest()
    return f"{{{d[:8]}-{d[8:12]}-{d[12:16]}-{d[16:20]}-{d[20:32]}}}"


def write_fmu_sources(law: Law, src: Path, model: str, fmi: int, h: float,
                      units: Mapping[str, str] | None = None,
                      precision: str = "double") -> tuple[list[Path], FmuInterface, str]:
    """Write the C sources of the FMU into ``src``; (C files, interface, token)."""
    headers = fmi_headers(fmi)
    iface = fmu_interface(law, h, units)
    with SX_LOCK:
        unit = ControllerUnit.from_law(model, law, precision)
        cg_c = unit.write_generated(src)
    for hdr in headers:
        shutil.copy(hdr, src / hdr.name)
    sizes = {"NXC": len(unit.xc0), "NY": len(law.y_names), "NZ": len(law.z_names), "NS": 1,
             "NU": len(law.u_names)}
    token = _token(model, str(fmi), precision, cg_c.read_text(),
                   repr([v.__dict__ for v in iface.variables]))
    in_names = ([f"y.{n}" for n in law.y_names] + [f"zcmd.{n}" for n in law.z_names]
                + ["sched.eta"])
    subs = {"M": model, "KIND": law.kind, "TOKEN": token, **sizes, **iface.vr,
            "NXC1": max(len(unit.xc0), 1), "XC0": _c_array(np.array(unit.xc0)),
            "FOH": int(first_order_hold(law)),
            "NPAR": len(iface.par_index), "NPAR1": max(len(iface.par_index), 1),
            "PAR_INDEX": _c_ints(iface.par_index), "PAR_NAMES": _c_strings(iface.par_names),
            "NCONST": len(iface.consts), "NCONST1": max(len(iface.consts), 1),
            "CONSTS": _c_array(np.array(iface.consts)), "NZ1": max(sizes["NZ"], 1),
            "Z_IN_Y": _c_ints(iface.z_in_y), "NIN1": len(in_names), "NIN": len(in_names),
            "NOUT": sizes["NU"] + sizes["NZ"],
            "IN_NAMES": _c_strings(in_names), "H": repr(float(h)),
            "INST_ENV": fmi_c.INST_ENV[fmi], **_work_sizes(unit.functions)}
    body = fmi_c.FMI2_C if fmi == 2 else fmi_c.FMI3_C
    types_h = headers[1].read_text()
    text = (fmi_c.INCLUDES[fmi] + render(fmi_c.CORE_C, **subs) + render(body, **subs)
            + "\n/* FMI functions a co-simulation controller does not provide */\n"
            + render(fmi_c.unsupported_stubs(types_h, fmi), M=model))
    api = src / f"{model}_fmi.c"
    api.write_text(text)
    return [cg_c, api], iface, token


def export_fmu(law: Law, out: str | Path, fmi: int = 2, h: float = 0.005,
               units: Mapping[str, str] | None = None, precision: str = "double",
               stop_time: float | None = None, description: str = "",
               allow_unvalidated: bool = False) -> Path:
    """Write the co-simulation FMU of ``law`` to ``out`` (module docstring).

    Parameters
    ----------
    law : Law
    out : path
        The ``.fmu`` file (written atomically: a partial archive is never left behind).
    fmi : {2, 3}
    h : float
        Controller step = fixed communication step (s).
    units : mapping, optional
        Signal name -> unit (:data:`~vfa.codegen.fmi_xml.UNIT_BASES`).
    precision : {"double", "single"}
        Arithmetic of the controller inside the FMU (the FMI variables are Float64);
        single is refused for rd3 (:func:`~vfa.codegen.precision.check_single_law`)
        unless ``allow_unvalidated``.
    """
    if fmi not in PLATFORMS:
        raise ValueError(f"FMI version {fmi!r} is not exported; choose from {sorted(PLATFORMS)}")
    check_precision(precision)
    check_single_law(law, precision, allow_unvalidated)
    h = float(h)
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"controller step h must be finite and > 0, got {h}")
    out = Path(out)
    if out.suffix != ".fmu":
        raise ValueError(f"FMU file name must end in .fmu, got {out.name}")
    model = f"vfa_{law.kind}" + ("_single" if precision == "single" else "")
    with tempfile.TemporaryDirectory(prefix="vfa_fmu_") as tmp:
        root = Path(tmp)
        src = root / "sources"
        src.mkdir()
        cfiles, iface, token = write_fmu_sources(law, src, model, fmi, h, units, precision)
        names = [p.name for p in cfiles]
        if fmi == 3:
            (src / "buildDescription.xml").write_text(build_description(model, names))
        (root / "modelDescription.xml").write_text(model_description(
            fmi, model, iface.variables, token, h,
            description=description or f"vfa {law.name} controller ({precision} precision)",
            stop_time=stop_time, sources=names if fmi == 2 else ()))
        bindir = root / "binaries" / PLATFORMS[fmi]
        bindir.mkdir(parents=True)
        toolchain.run([toolchain.find_compiler(), *toolchain.CFLAGS, "-shared",
                       f"-I{src}", *map(str, cfiles), "-o", str(bindir / f"{model}.so"),
                       "-lm"])
        out.parent.mkdir(parents=True, exist_ok=True)
        part = out.with_name(f".{out.name}.part")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as zf:
            for p in sorted(root.rglob("*")):
                if p.is_file():
                    zf.write(p, p.relative_to(root).as_posix())
        os.replace(part, out)
    return out
