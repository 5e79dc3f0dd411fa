"""Panel kinematics of the 3-wing VFA (Gibson et al. 2011, eqs. 31-36; spec "Kinematics").

Panel 2 is the centre panel, panel 3 the right outer panel (rotated by the dihedral
``eta`` about the hinge), panel 1 the mirror image of panel 3. Velocities are expressed in
each panel's own axes (x forward, z down).

Gust inputs enter here only: the aerodynamics sees the air-relative velocity
``(u - u_g, w - w_g)``, where ``(u_g, w_g)`` is the air-mass velocity in centre-body
axes (ft/s, x forward, z down: an updraft is ``w_g < 0``).

Examples
--------
>>> import math
>>> k = panel_kinematics(30.0, 0.1, 0.0, 0.17, 0.0, s=80.0)
>>> round(float(k.V_air), 6)
30.0
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca


@dataclass(frozen=True)
class PanelKinematics:
    """Air-relative velocities of the vehicle and of each panel (symbolic or numeric).

    Attributes
    ----------
    u_air, w_air : SX
        Air-relative velocity of the centre body along body x / z (ft/s).
    V_air, alpha_air : SX
        Vehicle airspeed (ft/s) and angle of attack (rad) relative to the air.
    V, alpha, beta : tuple of SX
        Per-panel airspeed, angle of attack and sideslip, index 0, 1, 2 = panels 1, 2, 3.
    sin_alpha, cos_alpha, sin_beta, cos_beta : tuple of SX
        Their sines and cosines, from the velocity components (``sin a_i = v_iz / |v_i,xz|``,
        ``cos b_i = |v_i,xz| / V_i``, ...): the same values as ``sin(atan2(...))`` without
        the trigonometric calls, which dominate the cost of the compiled plant.
    """

    u_air: Any
    w_air: Any
    V_air: Any
    alpha_air: Any
    V: tuple[Any, Any, Any]
    alpha: tuple[Any, Any, Any]
    beta: tuple[Any, Any, Any]
    sin_alpha: tuple[Any, Any, Any]
    cos_alpha: tuple[Any, Any, Any]
    sin_beta: tuple[Any, Any, Any]
    cos_beta: tuple[Any, Any, Any]


def panel_kinematics(V, alpha, q, eta, etadot, *, s: float, u_g=0.0, w_g=0.0) -> PanelKinematics:
    """Local airspeed, angle of attack and sideslip of the three panels.

    ``u = V cos a - u_g``, ``w = V sin a - w_g``, ``W3 = w + (s/3) cos(eta) etadot``;
    centre ``v2 = (u + (s/3) sin(eta) q, 0, w + (s/3) cos(eta) etadot)``;
    outer ``v3 = (u - (s/6) sin(eta) q, W3 sin(eta), W3 cos(eta) - (s/2) etadot)``;
    ``a_i = atan2(v_iz, v_ix)``, ``b3 = asin(v3y / V3)``, ``b1 = -b3``, ``b2 = 0``; with
    ``W_i = |(v_ix, v_iz)|``: ``sin a_i = v_iz / W_i``, ``cos a_i = v_ix / W_i``,
    ``sin b3 = v3y / V3``, ``cos b3 = W_3 / V3``.

    Parameters
    ----------
    V, alpha, q, eta, etadot : float or casadi.SX
        States (ft/s, rad, rad/s, rad, rad/s).
    s : float
        Panel span (ft).
    u_g, w_g : float or casadi.SX
        Air-mass (gust) velocity in centre-body axes (ft/s).

    Returns
    -------
    PanelKinematics
    """
    se, ce = ca.sin(eta), ca.cos(eta)
    u = V * ca.cos(alpha) - u_g
    w = V * ca.sin(alpha) - w_g
    W3 = w + (s / 3.0) * ce * etadot
    v2 = (u + (s / 3.0) * se * q, 0.0, w + (s / 3.0) * ce * etadot)
    v3 = (u - (s / 6.0) * se * q, W3 * se, W3 * ce - (s / 2.0) * etadot)
    V2 = ca.sqrt(v2[0] ** 2 + v2[2] ** 2)
    V3 = ca.sqrt(v3[0] ** 2 + v3[1] ** 2 + v3[2] ** 2)
    a2 = ca.atan2(v2[2], v2[0])
    a3 = ca.atan2(v3[2], v3[0])
    b3 = ca.asin(v3[1] / V3)
    W3 = ca.sqrt(v3[0] ** 2 + v3[2] ** 2)
    sa3, ca3, sb3, cb3 = v3[2] / W3, v3[0] / W3, v3[1] / V3, W3 / V3
    sa2, ca2 = v2[2] / V2, v2[0] / V2
    return PanelKinematics(
        u_air=u,
        w_air=w,
        V_air=ca.sqrt(u**2 + w**2),
        alpha_air=ca.atan2(w, u),
        V=(V3, V2, V3),
        alpha=(a3, a2, a3),
        beta=(-b3, 0.0 * b3, b3),
        sin_alpha=(sa3, sa2, sa3),
        cos_alpha=(ca3, ca2, ca3),
        sin_beta=(-sb3, 0.0 * sb3, sb3),
        cos_beta=(cb3, 1.0 + 0.0 * cb3, cb3),
    )
