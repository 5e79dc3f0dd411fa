"""Constants of the N-panel flexible aircraft (a Vulture-class stand-in, thesis 2.2.2).

Every constant is a field of :class:`FlexParameters` (ft, slug, lbf, s, rad). The aircraft is
a chain of ``n_panels`` (odd) rigid wing panels joined by hinges about the body x axis, each
hinge with a linear spring and damper, strip aerodynamics on every panel as in Gibson et al.
2011 (the 3-wing model of :mod:`vfa.model`), engines on chosen panels and booms with a
horizontal tail (and optionally a vertical fin) on chosen panels. Panels are indexed
``-M .. M`` (``n_panels = 2 M + 1``): 0 is the centre panel, positive indices are on the
right (``y > 0``), negative on the left.

Two presets:

* :func:`three_wing_parameters` - the 3-wing VFA of ``/work/shared/spec/vfa-model.md``
  (``corrected`` conventions): with symmetric motion the model *is* ``build_model("corrected")``
  (tested to 1e-9);
* :func:`vulture_parameters` - the large stand-in of thesis section 2.2.2 / 4.3.2: 400 ft
  span, 34.6 ft/s at 66,000 ft, 15 engines evenly spread, 6 booms with tails (4 in the middle
  of the span, 2 at the tips), beam-like hinge stiffness (choices in ``model/README.md``).

Examples
--------
>>> p = three_wing_parameters()
>>> p.n_panels, p.panel_span, round(p.panel_mass, 4)
(3, 80.0, 9.3168)
>>> v = vulture_parameters(11)
>>> len(v.engines), len(v.tails)   # M = 5: the inner booms of +-M/2 and +-M/2.5 coincide
(11, 4)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from vfa.model.parameters import VFAParameters

#: The 3-wing model's strip-aerodynamics constants: the panel defaults below are these.
_AERO = VFAParameters()

__all__ = ["FlexParameters", "three_wing_parameters", "vulture_parameters",
           "WING_MOMENT_AXES", "TAIL_VELOCITIES", "spread_panels"]

#: Axis of the wing pitching moment: ``"body"`` (Gibson / the 3-wing model: added to the
#: body pitch moment unrotated) or ``"panel"`` (about the panel's own y axis).
WING_MOMENT_AXES = ("body", "panel")
#: Velocity the tail sees: ``"panel"`` (Gibson: the panel's wing velocity) or ``"tail"``
#: (the velocity of the tail point, which adds the pitch-rate damping of the boom).
TAIL_VELOCITIES = ("panel", "tail")


def _as_tuple(v, n: int, name: str) -> tuple[float, ...]:
    vals = (float(v),) * n if isinstance(v, int | float) else tuple(float(a) for a in v)
    if len(vals) != n:
        raise ValueError(f"FlexParameters.{name} needs {n} values (one per hinge), got "
                         f"{len(vals)}")
    return vals


@dataclass(frozen=True)
class FlexParameters:
    """Geometry, aerodynamic, mass and hinge constants of the N-panel aircraft.

    Attributes
    ----------
    n_panels : int
        Number of panels, odd (a centre panel and ``M`` on each side); ``n_panels - 1`` hinges.
    span : float
        Total span (ft); every panel spans ``span / n_panels``.
    chord : float
        Wing chord (ft).
    CL_alpha, CL_delta, CM_0, CM_delta, CM_alpha, CD_0, k_D : float
        Strip coefficients of Gibson et al. (wing and tail lift slope, aileron effectiveness,
        wing pitching moment, drag polar ``CD_0 + k_D CL^2``).
    wing_weight : float
        Weight of the wing structure (lbf), spread evenly over the panels.
    kxx2, kyy2, kzz2 : float or None
        Panel inertias about the panel's own CG divided by the panel mass (ft^2); ``None`` =
        a uniform strip: ``s^2/12``, ``c^2/12``, ``(s^2 + c^2)/12`` (``s`` the panel span).
    hinge_stiffness, hinge_damping : float or tuple
        Spring (ft lbf/rad) and damper (ft lbf s/rad) of each hinge (one value for all, or
        ``n_panels - 1`` values ordered left tip -> centre -> right tip).
    engines : tuple of int
        Panels carrying an engine (thrust along the panel x axis through ``engine_offset``).
    engine_weight : float
        Weight of one engine (lbf), a point mass at ``engine_offset``.
    engine_offset : (float, float)
        Engine position (x forward, z down) in panel axes from the panel's quarter chord (ft).
    tails : tuple of int
        Panels carrying a boom with a horizontal tail (elevator input) at ``-boom_length``.
    tail_area : float
        Horizontal tail area of one boom (ft^2).
    boom_length : float
        Wing quarter chord to tail quarter chord (ft).
    boom_weight : float
        Weight of one boom with its tail and pod (lbf), a point mass at
        ``-boom_cg * boom_length``.
    boom_cg : float
        Position of that mass along the boom (0 = wing, 1 = tail).
    fin_area : float
        Vertical fin area of one boom (ft^2); side force ``-qb S_v CL_alpha beta_t``.
    ailerons : tuple of int
        Panels with an aileron input (``CL_delta``, ``CM_delta`` act on it).
    elevator_inertia : float
        Inertia of one elevator about its hinge (slug ft^2): its reaction moment
        ``-I_e delta_e''`` on the boom is the control-acceleration term of (2.14).
    elevator_rate_lift : float
        Tail lift per unit ``delta_e' c_t / (2 V_t)`` (1/rad), the control-rate term of
        (2.14) (quasi-steady unsteady aerodynamics; tail chord ``c_t = tail_area / 20``).
    g : float
        Gravitational acceleration (ft/s^2).
    R_E : float
        Earth radius of the geometric -> geopotential conversion (ft).
    wing_moment_axis : {"body", "panel"}
        See :data:`WING_MOMENT_AXES`.
    tail_velocity : {"panel", "tail"}
        See :data:`TAIL_VELOCITIES`.
    name : str
        Label written to files.
    """

    n_panels: int = 345
    span: float = 400.0
    chord: float = 8.0
    CL_alpha: float = _AERO.CL_alpha
    CL_delta: float = _AERO.CL_delta
    CM_0: float = _AERO.CM_0
    CM_delta: float = _AERO.CM_delta
    CM_alpha: float = _AERO.CM_alpha
    CD_0: float = _AERO.CD_0
    k_D: float = _AERO.k_D
    wing_weight: float = 200.0
    kxx2: float | None = None
    kyy2: float | None = None
    kzz2: float | None = None
    hinge_stiffness: float | tuple[float, ...] = 1.0e4
    hinge_damping: float | tuple[float, ...] = 10.0
    engines: tuple[int, ...] = ()
    engine_weight: float = 3.0
    engine_offset: tuple[float, float] = (1.0, 0.0)
    tails: tuple[int, ...] = ()
    tail_area: float = 40.0
    boom_length: float = 30.0
    boom_weight: float = 10.0
    boom_cg: float = 0.1
    fin_area: float = 0.0
    ailerons: tuple[int, ...] = ()
    elevator_inertia: float = 0.0
    elevator_rate_lift: float = 0.0
    g: float = 32.2
    R_E: float = 20_926_476.0
    wing_moment_axis: str = "panel"
    tail_velocity: str = "tail"
    name: str = field(default="flex")

    def __post_init__(self) -> None:
        if self.n_panels < 1 or self.n_panels % 2 != 1:
            raise ValueError(f"FlexParameters.n_panels must be odd and >= 1, got {self.n_panels}")
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"FlexParameters.{f.name} must be finite, got {v!r}")
        for name in ("span", "chord", "wing_weight", "g", "R_E"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"FlexParameters.{name} must be positive")
        if self.wing_moment_axis not in WING_MOMENT_AXES:
            raise ValueError(f"wing_moment_axis must be one of {WING_MOMENT_AXES}, got "
                             f"{self.wing_moment_axis!r}")
        if self.tail_velocity not in TAIL_VELOCITIES:
            raise ValueError(f"tail_velocity must be one of {TAIL_VELOCITIES}, got "
                             f"{self.tail_velocity!r}")
        for what in ("engines", "tails", "ailerons"):
            idx = getattr(self, what)
            bad = [k for k in idx if abs(k) > self.M]
            if bad or len(set(idx)) != len(idx):
                raise ValueError(f"FlexParameters.{what} must be distinct panel indices in "
                                 f"[-{self.M}, {self.M}], got {idx}")
        _as_tuple(self.hinge_stiffness, self.n_hinges, "hinge_stiffness")
        _as_tuple(self.hinge_damping, self.n_hinges, "hinge_damping")

    @property
    def M(self) -> int:
        """Panels on each side of the centre panel."""
        return (self.n_panels - 1) // 2

    @property
    def n_hinges(self) -> int:
        """Number of hinges, ``n_panels - 1``."""
        return self.n_panels - 1

    @property
    def panel_span(self) -> float:
        """Span of one panel (ft)."""
        return self.span / self.n_panels

    @property
    def panel_mass(self) -> float:
        """Wing-structure mass of one panel (slug)."""
        return self.wing_weight / (self.g * self.n_panels)

    @property
    def stiffness(self) -> tuple[float, ...]:
        """Spring constant of every hinge, left tip -> right tip (ft lbf/rad)."""
        return _as_tuple(self.hinge_stiffness, self.n_hinges, "hinge_stiffness")

    @property
    def damping(self) -> tuple[float, ...]:
        """Damper constant of every hinge, left tip -> right tip (ft lbf s/rad)."""
        return _as_tuple(self.hinge_damping, self.n_hinges, "hinge_damping")

    def radii2(self) -> tuple[float, float, float]:
        """``(kxx2, kyy2, kzz2)`` with the uniform-strip defaults filled in (ft^2)."""
        s, c = self.panel_span, self.chord
        return (s * s / 12.0 if self.kxx2 is None else self.kxx2,
                c * c / 12.0 if self.kyy2 is None else self.kyy2,
                (s * s + c * c) / 12.0 if self.kzz2 is None else self.kzz2)

    def as_dict(self) -> dict:
        """JSON-ready dict of the fields (for ``meta``)."""
        out = dataclasses.asdict(self)
        for k, v in out.items():
            if isinstance(v, tuple):
                out[k] = list(v)
        return out


def three_wing_parameters() -> FlexParameters:
    """The 3-wing VFA of the spec in N-panel form (panels -1, 0, 1 = the spec's 3, 2, 1).

    Engines on all three panels at the quarter chord (equal thrust: the resultant passes
    through the CG as the spec's ``T``), massless booms, a tail and an aileron on every panel,
    Gibson's conventions (``wing_moment_axis="body"``, ``tail_velocity="panel"``), no control
    rate/acceleration terms.

    Examples
    --------
    >>> three_wing_parameters().stiffness
    (4900.0, 4900.0)
    """
    return FlexParameters(
        n_panels=3, span=240.0, chord=8.0, wing_weight=900.0, kxx2=30.0, kyy2=2.0, kzz2=18.0,
        hinge_stiffness=70.0**2, hinge_damping=2.0 * 0.707 * 1.0e5, engines=(-1, 0, 1),
        engine_weight=0.0, engine_offset=(0.0, 0.0), tails=(-1, 0, 1), tail_area=40.0,
        boom_length=36.0, boom_weight=0.0, fin_area=0.0, ailerons=(-1, 0, 1),
        elevator_inertia=0.0, elevator_rate_lift=0.0, wing_moment_axis="body",
        tail_velocity="panel", name="3-wing (corrected)")


def spread_panels(count: int, M: int) -> tuple[int, ...]:
    """``count`` panel indices spread evenly over ``-M .. M`` (symmetric about 0).

    Examples
    --------
    >>> spread_panels(5, 10)
    (-10, -5, 0, 5, 10)
    """
    if count > 2 * M + 1:
        raise ValueError(f"cannot place {count} items on {2 * M + 1} panels")
    if count == 1:
        return (0,)
    pos = sorted({round(-M + 2.0 * M * i / (count - 1)) for i in range(count)})
    return tuple(int(p) for p in pos)


def vulture_parameters(n_panels: int = 345, **changes) -> FlexParameters:
    """The Vulture-class stand-in (module docstring) with ``n_panels`` panels.

    Beam-like hinges: a spring ``EI / s`` and a damper ``c_EI / s`` per hinge (``s`` the panel
    span), so that the continuum limit is a beam of bending stiffness ``EI`` whatever N;
    ``changes`` override any field (e.g. ``hinge_stiffness``).

    Examples
    --------
    >>> p = vulture_parameters(21)
    >>> p.tails, p.engines[:3]
    ((-10, -5, -4, 4, 5, 10), (-10, -9, -7))
    """
    M = (n_panels - 1) // 2
    if n_panels < 3 or n_panels % 2 != 1:
        raise ValueError(f"the Vulture stand-in needs an odd n_panels >= 3, got {n_panels}")
    s = 400.0 / n_panels
    EI, c_EI = 4.0e6, 100.0
    quarter = max(1, round(M / 2.5))
    tails = tuple(sorted({-M, -round(M / 2), -quarter, quarter, round(M / 2), M}))
    base = dict(n_panels=n_panels, span=400.0, chord=8.0, wing_weight=200.0,
                hinge_stiffness=EI / s, hinge_damping=c_EI / s,
                engines=spread_panels(min(15, n_panels), M), tails=tails, tail_area=150.0,
                fin_area=4.0,
                elevator_inertia=0.05, elevator_rate_lift=1.0, name=f"vulture-{n_panels}")
    base.update(changes)
    return FlexParameters(**base)
