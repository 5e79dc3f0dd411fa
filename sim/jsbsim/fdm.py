"""One JSBSim flight dynamics model: quiet, with the bare airframe switchable, trimmed.

:func:`open_fdm` loads a shipped JSBSim aircraft (the ``jsbsim`` wheel's ``aircraft/``) into an
``FGFDMExec`` whose log records go to a capturing logger instead of stdout (an FGFDMExec is not
thread-safe: one per process or thread, never shared). The aircraft file is loaded from a
temporary copy in which every flight-control component that writes a surface position
(``fcs/elevator-pos-rad``, ``fcs/aileron-pos-rad`` or the left/right aileron pair,
``fcs/rudder-pos-rad``) writes ``vfa/fcs/<...>`` instead, followed in place by a JSBSim
``<switch>``: with ``vfa/bare == 0`` the surface is the aircraft's own FCS output, with
``vfa/bare == 1`` it is ``vfa/<surface>-pos-rad`` (the right aileron of a pair: its negative).
So JSBSim's own trim (``do_trim(1)``) runs with the aircraft's FCS, and the trimmed airframe is
then flown - or linearized - with the surface deflections as inputs (the *bare airframe*: our
controller replaces the aircraft's FCS). Components downstream of a surface in the FCS read the
switched value in the same frame. An added point mass ``vfa-added`` (0 lb at the CG) lets the
failure tables shift the CG or add mass through JSBSim's own mass/balance properties.

Examples
--------
>>> fdm = open_fdm("f16")                                    # doctest: +SKIP
>>> trim = trim_fdm(fdm, altitude_ft=10000.0, speed_kt=400.0)  # doctest: +SKIP
>>> round(trim.properties["aero/alpha-deg"], 2)              # doctest: +SKIP
1.06
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import jsbsim

__all__ = ["JSBSimError", "Surface", "Trim", "open_fdm", "trim_fdm", "aircraft_names",
           "restore_trim", "set_surfaces", "STATE_PROPERTIES", "IC_OF_STATE", "TRIM_PROPERTIES",
           "DEFAULT_RATE_HZ", "added_mass_index"]

#: JSBSim's integration rate of a closed-loop run (Hz).
DEFAULT_RATE_HZ = 120.0
#: Flight states (JSBSim properties) and the initial-condition property that sets each one.
IC_OF_STATE = {
    "velocities/u-fps": "ic/u-fps", "velocities/v-fps": "ic/v-fps",
    "velocities/w-fps": "ic/w-fps", "velocities/p-rad_sec": "ic/p-rad_sec",
    "velocities/q-rad_sec": "ic/q-rad_sec", "velocities/r-rad_sec": "ic/r-rad_sec",
    "attitude/phi-rad": "ic/phi-rad", "attitude/theta-rad": "ic/theta-rad",
    "attitude/psi-rad": "ic/psi-true-rad", "position/h-sl-ft": "ic/h-sl-ft",
}
STATE_PROPERTIES = tuple(IC_OF_STATE)
#: Properties recorded with a trim (enough to restart from it, plus what a reader wants).
TRIM_PROPERTIES = STATE_PROPERTIES + (
    "position/lat-geod-rad", "position/long-gc-rad", "velocities/vt-fps", "aero/alpha-rad",
    "aero/beta-rad", "aero/alpha-deg", "velocities/mach", "aero/qbar-psf",
    "accelerations/Nz", "fcs/throttle-cmd-norm", "fcs/elevator-cmd-norm",
    "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm", "fcs/pitch-trim-cmd-norm",
    "inertia/weight-lbs", "inertia/cg-x-in", "inertia/cg-y-in", "inertia/cg-z-in",
)
JSBSIM_ROOT = Path(jsbsim.get_default_root_dir())
_ADDED = "vfa-added"


class JSBSimError(ValueError):
    """A JSBSim aircraft, trim or flight condition the product cannot use (one-line message)."""


class _CaptureLogger(jsbsim.FGLogger):
    """Keeps JSBSim's log records (its console output) for error messages."""

    def __init__(self) -> None:
        super().__init__()
        self.records: list[tuple[str, str]] = []
        self._cur: list | None = None

    def set_level(self, level) -> None:  # noqa: D102 - JSBSim callback
        self._cur = [str(level), ""]

    def message(self, message: str) -> None:  # noqa: D102
        if self._cur is not None:
            self._cur[1] += message

    def format(self, format) -> None:  # noqa: A002, D102
        pass

    def file_location(self, filename: str, line: int) -> None:  # noqa: D102
        pass

    def flush(self) -> None:  # noqa: D102
        if self._cur is not None:
            self.records.append((self._cur[0], self._cur[1].strip()))
            self.records = self.records[-200:]
            self._cur = None


LOGGER = _CaptureLogger()
jsbsim.set_logger(LOGGER)


@dataclass(frozen=True)
class Surface:
    """A control surface of the bare airframe.

    Attributes
    ----------
    name : str
        ``elevator``, ``aileron`` or ``rudder``.
    prop : str
        The JSBSim property the aerodynamics reads (the plant input name).
    mirror : str
        The antisymmetric partner (right aileron of a pair), or ``""``.
    """

    name: str
    prop: str
    mirror: str = ""

    @property
    def command(self) -> str:
        """The property that drives the surface in bare-airframe mode."""
        return f"vfa/{self.name}-pos-rad"


@dataclass(frozen=True)
class Trim:
    """A JSBSim trim: the flight condition, the trimmed properties and the surfaces."""

    aircraft: str
    altitude_ft: float
    speed_kt: float
    properties: dict
    surfaces: dict

    @classmethod
    def from_json(cls, d: dict) -> Trim:
        """Inverse of :meth:`to_json` (restart from a PLANT.json's ``meta.jsbsim.trim``)."""
        try:
            return cls(str(d["aircraft"]), float(d["altitude_ft"]), float(d["speed_kt"]),
                       {k: float(v) for k, v in d["properties"].items()},
                       {k: float(v) for k, v in d["surfaces"].items()})
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise JSBSimError(f"not a JSBSim trim record ({exc})") from None

    def to_json(self) -> dict:
        """JSON-ready form (PLANT.json ``meta.jsbsim.trim``)."""
        return {"aircraft": self.aircraft, "altitude_ft": self.altitude_ft,
                "speed_kt": self.speed_kt, "properties": dict(self.properties),
                "surfaces": dict(self.surfaces)}


def aircraft_names() -> tuple[str, ...]:
    """The aircraft shipped with the ``jsbsim`` wheel (directories with ``<name>.xml``)."""
    base = JSBSIM_ROOT / "aircraft"
    return tuple(sorted(p.name for p in base.iterdir() if (p / f"{p.name}.xml").is_file()))


def _surface_outputs(root: ET.Element) -> dict[str, list[tuple[ET.Element, ET.Element]]]:
    """Surface property -> [(parent, component)] of the FCS components writing it."""
    wanted = {"fcs/elevator-pos-rad", "fcs/aileron-pos-rad", "fcs/left-aileron-pos-rad",
              "fcs/right-aileron-pos-rad", "fcs/rudder-pos-rad"}
    found: dict[str, list] = {}
    for parent in root.iter():
        for comp in list(parent):
            out = comp.find("output")
            if out is not None and out.text and out.text.strip() in wanted:
                found.setdefault(out.text.strip(), []).append((parent, comp))
    return found


def _surfaces(found: dict) -> tuple[Surface, ...]:
    out = []
    if "fcs/elevator-pos-rad" in found:
        out.append(Surface("elevator", "fcs/elevator-pos-rad"))
    if "fcs/aileron-pos-rad" in found:
        out.append(Surface("aileron", "fcs/aileron-pos-rad"))
    elif "fcs/left-aileron-pos-rad" in found and "fcs/right-aileron-pos-rad" in found:
        out.append(Surface("aileron", "fcs/left-aileron-pos-rad", "fcs/right-aileron-pos-rad"))
    if "fcs/rudder-pos-rad" in found:
        out.append(Surface("rudder", "fcs/rudder-pos-rad"))
    return tuple(out)


def _declare(fc: ET.Element, name: str) -> None:
    p = ET.Element("property", value="0")
    p.text = name
    fc.insert(0, p)


def _patch(tree: ET.ElementTree) -> tuple[Surface, ...]:
    """Rewire the surface outputs through the bare-airframe switches (module docstring)."""
    root = tree.getroot()
    found = _surface_outputs(root)
    surfaces = _surfaces(found)
    fc = root.find("flight_control")
    if fc is None:
        fc = root.find("system")
    if fc is None or not surfaces:
        return ()
    _declare(fc, "vfa/bare")
    for s in surfaces:
        _declare(fc, s.command)
        for prop, value in ((s.prop, s.command), (s.mirror, f"-{s.command}")):
            for parent, comp in found.get(prop, []) if prop else []:
                comp.find("output").text = f"vfa/{prop}"
                sw = ET.Element("switch", name=f"vfa/{prop.replace('/', '-')}-switch")
                ET.SubElement(sw, "default", value=f"vfa/{prop}")
                test = ET.SubElement(sw, "test", value=value)
                test.text = "vfa/bare == 1"
                ET.SubElement(sw, "output").text = prop
                parent.insert(list(parent).index(comp) + 1, sw)
    mb = root.find("mass_balance")
    if mb is not None:
        pm = ET.SubElement(mb, "pointmass", name=_ADDED)
        ET.SubElement(pm, "weight", unit="LBS").text = "0"
        loc = ET.SubElement(pm, "location", name="POINTMASS", unit="IN")
        ref = mb.find("location")
        for axis in ("x", "y", "z"):
            ET.SubElement(loc, axis).text = (ref.findtext(axis) or "0") if ref is not None else "0"
    return surfaces


def added_mass_index(fdm) -> int:
    """Index of the ``vfa-added`` point mass (the last one of the aircraft)."""
    pm = fdm.get_property_manager()
    i = 0
    while pm.hasNode(f"inertia/pointmass-weight-lbs[{i + 1}]"):
        i += 1
    return i


def _patched_root(aircraft: str) -> tuple[Path, tuple[Surface, ...]]:
    src = JSBSIM_ROOT / "aircraft" / aircraft
    xml = src / f"{aircraft}.xml"
    if not xml.is_file():
        known = ", ".join(aircraft_names())
        raise JSBSimError(f"unknown JSBSim aircraft {aircraft!r} (shipped: {known})")
    tmp = Path(tempfile.mkdtemp(prefix="vfa-jsbsim-"))
    for d in ("engine", "systems"):
        os.symlink(JSBSIM_ROOT / d, tmp / d)
    dst = tmp / "aircraft" / aircraft
    dst.mkdir(parents=True)
    for f in src.iterdir():
        if f.name != xml.name:
            os.symlink(f, dst / f.name)
    tree = ET.parse(xml)
    surfaces = _patch(tree)
    tree.write(dst / xml.name)
    return tmp, surfaces


class FDM:
    """An ``FGFDMExec`` with the aircraft loaded (module docstring); ``fdm[prop]`` reads,
    ``fdm[prop] = v`` writes a property."""

    def __init__(self, aircraft: str, rate_hz: float = DEFAULT_RATE_HZ):
        if not (rate_hz > 0 and math.isfinite(rate_hz)):
            raise JSBSimError(f"JSBSim rate must be a positive number of Hz, got {rate_hz}")
        self.aircraft = aircraft
        root, self.surfaces = _patched_root(aircraft)
        jsbsim.set_logger(LOGGER)      # (again: a process may have installed another one)
        try:
            self.exec = jsbsim.FGFDMExec(str(root), None)
            self.exec.set_debug_level(0)
            if not self.exec.load_model(aircraft):
                raise JSBSimError(f"JSBSim could not load aircraft {aircraft!r}: "
                                  f"{_last_error()}")
        except jsbsim.BaseError as exc:
            raise JSBSimError(f"JSBSim could not load aircraft {aircraft!r}: {exc}") from None
        finally:
            shutil.rmtree(root, ignore_errors=True)
        if not self.surfaces:
            raise JSBSimError(f"aircraft {aircraft!r}: no FCS component writes "
                              "fcs/elevator-pos-rad, fcs/aileron-pos-rad or fcs/rudder-pos-rad "
                              "(no surfaces to control)")
        self.dt = 1.0 / float(rate_hz)
        self.exec.set_dt(self.dt)
        self.added_mass = added_mass_index(self.exec)

    def __getitem__(self, prop: str) -> float:
        return self.exec.get_property_value(prop)

    def __setitem__(self, prop: str, value: float) -> None:
        self.exec.set_property_value(prop, float(value))

    def surface(self, name: str) -> Surface:
        """The surface called ``name`` (``elevator``, ``aileron``, ``rudder``)."""
        for s in self.surfaces:
            if s.name == name:
                return s
        raise JSBSimError(f"aircraft {self.aircraft!r} has no {name} "
                          f"(surfaces: {[s.name for s in self.surfaces]})")

    def has_property(self, prop: str) -> bool:
        """Whether ``prop`` exists in the aircraft's property tree."""
        return bool(self.exec.get_property_manager().hasNode(prop))


def _last_error() -> str:
    for level, msg in reversed(LOGGER.records):
        if msg and ("ERROR" in level or "FATAL" in level):
            return msg.splitlines()[0]
    return "see VFA_DEBUG"


def open_fdm(aircraft: str, rate_hz: float = DEFAULT_RATE_HZ) -> FDM:
    """Load ``aircraft`` (module docstring); raises :class:`JSBSimError` for an unknown one."""
    return FDM(aircraft, rate_hz)


def set_surfaces(fdm: FDM, values: dict) -> None:
    """Bare-airframe surface deflections (rad) by surface name; switches to bare mode."""
    for name, v in values.items():
        fdm[fdm.surface(name).command] = v
    fdm["vfa/bare"] = 1.0


def trim_fdm(fdm: FDM, altitude_ft: float, speed_kt: float) -> Trim:
    """JSBSim's own trim (``do_trim(1)``, full longitudinal, wings level) at ``altitude_ft``
    and true airspeed ``speed_kt``, with the aircraft's FCS; then the bare airframe holds the
    trimmed surface deflections (``vfa/bare = 1``)."""
    for what, v in (("altitude_ft", altitude_ft), ("speed_kt", speed_kt)):
        if not math.isfinite(v):
            raise JSBSimError(f"{what} must be finite, got {v}")
    if speed_kt <= 0:
        raise JSBSimError(f"speed_kt must be > 0, got {speed_kt}")
    ex = fdm.exec
    fdm["vfa/bare"] = 0.0
    for prop, v in (("ic/h-sl-ft", altitude_ft), ("ic/vt-kts", speed_kt), ("ic/gamma-deg", 0.0),
                    ("ic/psi-true-deg", 0.0), ("ic/phi-deg", 0.0), ("ic/beta-deg", 0.0)):
        fdm[prop] = v
    fdm["propulsion/set-running"] = -1          # every engine running
    try:
        ex.run_ic()
        ex.do_trim(1)
    except jsbsim.TrimFailureError as exc:
        raise JSBSimError(f"{fdm.aircraft} does not trim at {altitude_ft:g} ft, "
                          f"{speed_kt:g} kt: {_trim_reason(exc)}") from None
    except jsbsim.BaseError as exc:
        raise JSBSimError(f"{fdm.aircraft} at {altitude_ft:g} ft, {speed_kt:g} kt: "
                          f"JSBSim failed: {str(exc).splitlines()[0]}") from None
    props = {p: fdm[p] for p in TRIM_PROPERTIES if fdm.has_property(p)}
    surf = {s.name: fdm[s.prop] for s in fdm.surfaces}
    set_surfaces(fdm, surf)
    return Trim(fdm.aircraft, float(altitude_ft), float(speed_kt), props, surf)


def _trim_reason(exc: Exception) -> str:
    for _, msg in reversed(LOGGER.records[-30:]):
        for line in msg.splitlines():
            if "trimmable" in line or "limit" in line.lower():
                return line.strip()
    return str(exc).splitlines()[0] if str(exc) else "trim failed"


def restore_trim(fdm: FDM, trim: Trim) -> None:
    """Put ``fdm`` back at ``trim`` (state from the trimmed properties, bare airframe at the
    trimmed surfaces, throttle at trim) and run JSBSim's initialization (no time step)."""
    p = trim.properties
    for prop in ("fcs/throttle-cmd-norm", "fcs/pitch-trim-cmd-norm", "fcs/elevator-cmd-norm",
                 "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm"):
        if prop in p:
            fdm[prop] = p[prop]
    set_state(fdm, {s: p[s] for s in STATE_PROPERTIES}, lat_lon=(p["position/lat-geod-rad"],
                                                                 p["position/long-gc-rad"]))
    set_surfaces(fdm, trim.surfaces)
    fdm["propulsion/set-running"] = -1
    fdm.exec.run_ic()


def set_state(fdm: FDM, state: dict, lat_lon: tuple[float, float] | None = None) -> None:
    """Write a flight state into the initial conditions (orientation before the body
    velocities: JSBSim keeps the local-frame velocity when the attitude changes)."""
    if lat_lon is not None:
        fdm["ic/lat-geod-rad"], fdm["ic/long-gc-rad"] = lat_lon
    order = ("position/h-sl-ft", "attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad",
             "velocities/u-fps", "velocities/v-fps", "velocities/w-fps",
             "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec")
    for s in order:
        fdm[IC_OF_STATE[s]] = state[s]
