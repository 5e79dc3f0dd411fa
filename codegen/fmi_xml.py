"""``modelDescription.xml`` of a co-simulation FMU (FMI 2.0 and FMI 3.0) from a variable list.

One idea: the interface of a generated controller FMU - its variables (name, value
reference, causality, variability, start value, unit, description), its units (with SI
base-unit exponents), the fixed communication step and the output dependencies - written
in the schema of FMI 2.0 (``ScalarVariable``/``Real``) or FMI 3.0 (``Float64``). Every
variable of the controller FMUs is a 64-bit float (a single-precision build computes in
float inside, the interface stays ``double``).

Examples
--------
>>> v = [Variable("y.q", 1, "input", start=0.0, unit="rad/s"),
...      Variable("u.u_e", 2, "output", unit="rad", depends_on=(1,))]
>>> xml = model_description(2, "vfa_rd1", v, guid="{0}", step=0.005)
>>> '<ScalarVariable name="y.q" valueReference="1"' in xml
True
>>> '<Float64 name="y.q" valueReference="1"' in model_description(3, "vfa_rd1", v, "{0}", 0.005)
True
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from vfa.model.lazy_import import lazy_module

_sax = lazy_module("xml.sax.saxutils")  # imported on first use (vfa.model.lazy_import)

__all__ = ["Variable", "UNIT_BASES", "model_description", "build_description",
           "FMI_VERSIONS"]

#: FMI versions written.
FMI_VERSIONS: tuple[int, ...] = (2, 3)

#: SI base-unit exponents (and factor to SI) of the units the controller signals use.
UNIT_BASES: Mapping[str, dict[str, float]] = {
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "ft": {"m": 1, "factor": 0.3048},
    "ft/s": {"m": 1, "s": -1, "factor": 0.3048},
    "ft/s2": {"m": 1, "s": -2, "factor": 0.3048},
    "1": {},
}

_CAUSALITIES = ("input", "output", "parameter", "local")
_VARIABILITIES = ("continuous", "discrete", "fixed", "tunable", "constant")


@dataclass(frozen=True)
class Variable:
    """One Float64 variable of the FMU.

    Parameters
    ----------
    name : str
        Structured name (``y.q``, ``Theta0[1,2]``).
    vr : int
        Value reference (unique, > 0).
    causality : {"input", "output", "parameter", "local"}
    variability : str, optional
        Default: ``continuous`` for inputs/outputs, ``fixed`` for parameters, ``constant``
        for locals.
    start : float or None
        Start value (required for inputs, parameters and constants).
    unit : str
        A key of :data:`UNIT_BASES` or ``""`` (no unit).
    description : str
    depends_on : tuple of int
        Value references of the inputs an output depends on directly (outputs only).
    """

    name: str
    vr: int
    causality: str
    start: float | None = None
    unit: str = ""
    description: str = ""
    variability: str = ""
    depends_on: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if self.causality not in _CAUSALITIES:
            raise ValueError(f"FMI variable {self.name}: causality {self.causality!r} not in "
                             f"{_CAUSALITIES}")
        if not self.variability:
            default = {"input": "continuous", "output": "continuous", "parameter": "fixed",
                       "local": "constant"}[self.causality]
            object.__setattr__(self, "variability", default)
        if self.variability not in _VARIABILITIES:
            raise ValueError(f"FMI variable {self.name}: variability {self.variability!r}")
        if self.unit and self.unit not in UNIT_BASES:
            raise ValueError(f"FMI variable {self.name}: unit {self.unit!r} has no base-unit "
                             f"definition (known: {sorted(UNIT_BASES)})")
        if self.causality != "output" and self.start is None:
            raise ValueError(f"FMI variable {self.name} ({self.causality}) needs a start value")


def _unit_definitions(variables: Sequence[Variable]) -> list[str]:
    units = sorted({v.unit for v in variables if v.unit})
    if not units:
        return []
    out = ["  <UnitDefinitions>"]
    for u in units:
        base = dict(UNIT_BASES[u])
        attrs = " ".join(f'{k}="{v}"' for k, v in base.items() if k != "factor")
        if "factor" in base:
            attrs += f' factor="{base["factor"]!r}"'
        out.append(f"    <Unit name={_sax.quoteattr(u)}><BaseUnit {attrs.strip()}/></Unit>")
    out.append("  </UnitDefinitions>")
    return out


def _num(x: float) -> str:
    return repr(float(x))


def _head(version: int, model: str, guid: str, description: str, tool: str) -> str:
    common = (f'modelName={_sax.quoteattr(model)} description={_sax.quoteattr(description)} '
              f'generationTool={_sax.quoteattr(tool)} variableNamingConvention="structured"')
    if version == 2:
        return (f'<fmiModelDescription fmiVersion="2.0" {common} guid={_sax.quoteattr(guid)} '
                'numberOfEventIndicators="0">')
    return (f'<fmiModelDescription fmiVersion="3.0" {common} '
            f'instantiationToken={_sax.quoteattr(guid)}>')


def _variable(version: int, v: Variable) -> str:
    """One model variable: FMI 2 ``<ScalarVariable ...><Real start unit/></ScalarVariable>``,
    FMI 3 ``<Float64 ... start unit/>`` (same attributes otherwise)."""
    init = ' initial="exact"' if v.causality in ("parameter", "local") else ""
    attrs = ""
    if v.start is not None:
        attrs += f' start="{_num(v.start)}"'
    if v.unit:
        attrs += f" unit={_sax.quoteattr(v.unit)}"
    common = (f'name={_sax.quoteattr(v.name)} valueReference="{v.vr}" '
              f'description={_sax.quoteattr(v.description)} causality="{v.causality}" '
              f'variability="{v.variability}"{init}')
    if version == 2:
        return f"    <ScalarVariable {common}><Real{attrs}/></ScalarVariable>"
    return f"    <Float64 {common}{attrs}/>"


def model_description(version: int, model: str, variables: Sequence[Variable], guid: str,
                      step: float, description: str = "", tool: str = "vfa codegen",
                      stop_time: float | None = None, sources: Sequence[str] = ()) -> str:
    """The ``modelDescription.xml`` text of a co-simulation FMU.

    Parameters
    ----------
    version : {2, 3}
    model : str
        Model name and model identifier (the binary is ``binaries/<platform>/<model>.so``).
    variables : sequence of Variable
    guid : str
        FMI 2 ``guid`` / FMI 3 ``instantiationToken`` (checked by the binary).
    step : float
        The fixed communication step (s): ``DefaultExperiment stepSize`` and
        ``fixedInternalStepSize`` (FMI 3); the FMU accepts whole multiples of it.
    sources : sequence of str
        C files in ``sources/`` (FMI 2 ``SourceFiles``; FMI 3 lists them in
        ``sources/buildDescription.xml``: :func:`build_description`).
    """
    if version not in FMI_VERSIONS:
        raise ValueError(f"FMI version {version!r} is not written; choose from {FMI_VERSIONS}")
    vrs = [v.vr for v in variables]
    if len(set(vrs)) != len(vrs) or min(vrs, default=1) < 1:
        raise ValueError("FMI value references must be unique and positive")
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             _head(version, model, guid, description, tool)]
    if version == 2:
        lines.append(f'  <CoSimulation modelIdentifier={_sax.quoteattr(model)} '
                     'canHandleVariableCommunicationStepSize="false" '
                     'canBeInstantiatedOnlyOncePerProcess="false" '
                     'canNotUseMemoryManagementFunctions="false" '
                     'canGetAndSetFMUstate="false" canSerializeFMUstate="false" '
                     'providesDirectionalDerivative="false">')
        if sources:
            lines.append("    <SourceFiles>")
            lines += [f"      <File name={_sax.quoteattr(f)}/>" for f in sources]
            lines.append("    </SourceFiles>")
        lines.append("  </CoSimulation>")
    else:
        lines.append(f'  <CoSimulation modelIdentifier={_sax.quoteattr(model)} '
                     'canHandleVariableCommunicationStepSize="false" '
                     f'fixedInternalStepSize="{_num(step)}" '
                     'canBeInstantiatedOnlyOncePerProcess="false" '
                     'canGetAndSetFMUState="false" canSerializeFMUState="false" '
                     'providesDirectionalDerivatives="false" '
                     'providesAdjointDerivatives="false" '
                     'hasEventMode="false" providesIntermediateUpdate="false"/>')
    lines += _unit_definitions(variables)
    lines += ["  <LogCategories>", '    <Category name="logStatusError"/>',
              '    <Category name="logAll"/>', "  </LogCategories>"]
    stop = f' stopTime="{_num(stop_time)}"' if stop_time is not None else ""
    lines.append(f'  <DefaultExperiment startTime="0.0"{stop} stepSize="{_num(step)}"/>')
    lines.append("  <ModelVariables>")
    if version == 3:  # FMI 3 needs the independent variable (value reference 0)
        lines.append('    <Float64 name="time" valueReference="0" causality="independent" '
                     'variability="continuous" unit="s" description="simulation time"/>')
    lines += [_variable(version, v) for v in variables]
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    index = {v.vr: i + 1 for i, v in enumerate(variables)}  # FMI 2: 1-based position
    outputs = [v for v in variables if v.causality == "output"]
    if version == 2:
        lines.append("    <Outputs>")
        for v in outputs:
            dep = " ".join(str(index[d]) for d in v.depends_on)
            lines.append(f'      <Unknown index="{index[v.vr]}" dependencies="{dep}"/>')
        lines.append("    </Outputs>")
        lines.append("    <InitialUnknowns>")
        for v in outputs:
            dep = " ".join(str(index[d]) for d in v.depends_on)
            lines.append(f'      <Unknown index="{index[v.vr]}" dependencies="{dep}"/>')
        lines.append("    </InitialUnknowns>")
    else:
        for v in outputs:
            dep = " ".join(str(d) for d in v.depends_on)
            lines.append(f'    <Output valueReference="{v.vr}" dependencies="{dep}"/>')
        for v in outputs:
            dep = " ".join(str(d) for d in v.depends_on)
            lines.append(f'    <InitialUnknown valueReference="{v.vr}" dependencies="{dep}"/>')
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    return "\n".join(lines) + "\n"


def build_description(model: str, sources: Sequence[str], libraries: Sequence[str] = ("m",)
                      ) -> str:
    """``sources/buildDescription.xml`` of an FMI 3 source FMU (C99 files, linked libraries).

    Examples
    --------
    >>> '<SourceFile name="a.c"/>' in build_description("vfa_rd1", ["a.c"])
    True
    """
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<fmiBuildDescription fmiVersion="3.0">',
             f"  <BuildConfiguration modelIdentifier={_sax.quoteattr(model)}>",
             '    <SourceFileSet language="C99">']
    lines += [f"      <SourceFile name={_sax.quoteattr(f)}/>" for f in sources]
    lines.append("    </SourceFileSet>")
    lines += [f"    <Library name={_sax.quoteattr(lib)}/>" for lib in libraries]
    lines += ["  </BuildConfiguration>", "</fmiBuildDescription>"]
    return "\n".join(lines) + "\n"
