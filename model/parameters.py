"""Physical constants of the 3-wing VFA (the spec's default "thesis" parameter set).

Every constant of the model is a field of :class:`VFAParameters` (ft, slug, lbf, s, rad).
The defaults are the values that reproduce the thesis' linearization (2.12); Gibson's
printed Table 1 (m* = 100 slug, I* = 200/20/160 slug ft^2) cannot trim at 30 ft/s at
40,000 ft (it needs C_L ~ 18), see ``model/README.md``.

Examples
--------
>>> import dataclasses
>>> p = VFAParameters()
>>> round(p.m_star, 4), round(p.S_w, 1)
(9.3168, 640.0)
>>> stiffer = dataclasses.replace(p, k_k=2 * p.k_k)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class VFAParameters:
    """Geometry, aerodynamic, mass and joint constants of the 3-wing VFA.

    Attributes
    ----------
    s : float
        Span of one wing panel (ft). Panel 2 is the centre panel, 1 and 3 the outer ones.
    c : float
        Wing chord (ft); wing area per panel is ``S_w = s c``.
    S_t : float
        Tail area per panel (ft^2), 20 ft span x 2 ft chord.
    l_b : float
        Boom length, wing quarter chord to tail quarter chord (ft).
    CL_alpha : float
        Lift-curve slope of wing and tail (1/rad).
    CL_delta : float
        Aileron lift effectiveness (1/rad).
    CM_0, CM_delta, CM_alpha : float
        Wing pitching-moment coefficients (-, 1/rad, 1/rad).
    CD_0, k_D : float
        Parasitic drag coefficient and induced-drag factor, ``CD = CD_0 + k_D CL^2``.
    W_star : float
        Weight of one panel (lbf); ``m_star = W_star / g``, vehicle mass ``m = 3 m_star``.
    kxx2, kyy2, kzz2 : float
        Panel inertias about the panel's own CG divided by ``m_star`` (ft^2):
        ``I*xx = kxx2 m*`` etc. (30, 2, 18).
    k_k : float
        Hinge spring constant (ft lbf / rad), 70^2.
    k_c : float
        Hinge damper constant (ft lbf s / rad), 2 * 0.707 * 1e5.
    g : float
        Gravitational acceleration (ft/s^2).
    R_E : float
        Earth radius used to convert geometric to geopotential altitude (ft).
    """

    s: float = 80.0
    c: float = 8.0
    S_t: float = 40.0
    l_b: float = 36.0
    CL_alpha: float = 2.0 * math.pi
    CL_delta: float = 2.0
    CM_0: float = 0.025
    CM_delta: float = -0.25
    CM_alpha: float = 0.0
    CD_0: float = 0.007
    k_D: float = 0.07
    W_star: float = 300.0
    kxx2: float = 30.0
    kyy2: float = 2.0
    kzz2: float = 18.0
    k_k: float = 70.0**2
    k_c: float = 2.0 * 0.707 * 1.0e5
    g: float = 32.2
    R_E: float = 20_926_476.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not math.isfinite(v):
                raise ValueError(f"VFAParameters.{f.name} must be finite, got {v!r}")
        for name in ("s", "c", "S_t", "W_star", "kxx2", "kyy2", "kzz2", "g", "R_E"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"VFAParameters.{name} must be positive")

    @property
    def S_w(self) -> float:
        """Wing area of one panel, ``s c`` (ft^2)."""
        return self.s * self.c

    @property
    def m_star(self) -> float:
        """Mass of one panel, ``W* / g`` (slug)."""
        return self.W_star / self.g

    @property
    def m(self) -> float:
        """Vehicle mass, ``3 m*`` (slug)."""
        return 3.0 * self.m_star

    @property
    def I_xx(self) -> float:
        """Panel roll inertia about its own CG (slug ft^2)."""
        return self.kxx2 * self.m_star

    @property
    def I_yy(self) -> float:
        """Panel pitch inertia about its own CG (slug ft^2)."""
        return self.kyy2 * self.m_star

    @property
    def I_zz(self) -> float:
        """Panel yaw inertia about its own CG (slug ft^2)."""
        return self.kzz2 * self.m_star

    def as_dict(self) -> dict[str, float]:
        """Return the fields as a plain ``{name: value}`` dict (for ``meta``)."""
        return {f.name: float(getattr(self, f.name)) for f in dataclasses.fields(self)}
