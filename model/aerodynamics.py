"""Aerodynamic loads of the 3-wing VFA (Gibson et al. 2011, eqs. 37-44; spec "Aerodynamics").

Per panel i (0, 1, 2 = panels 1, 2, 3): wing lift ``Lw_i = qb_i S_w (CLa a_i + CLd da_i)``,
tail lift ``Lt_i = qb_i S_t CLa (a_i + de_i)``, wing drag ``Dw_i = qbD S_w (CD0 + kD CLw_i^2)``
and tail drag (``corrected`` only). Wind-axis loads are rotated into panel axes by
``H(a_i, b_i)`` (Gibson eq. 13) and into the centre-body frame by ``R(+-eta)``; the vehicle
lift and drag are the centre-body resultant resolved in the vehicle wind axes,
``(-D, *, -L) = H(alpha, 0)^T (P_1 + P_2 + P_3)``.

Variant differences (see README "Variants"):

* ``thesis``: wing drag uses the *vehicle* dynamic pressure ``qb = rho V^2 / 2`` for every
  panel, no tail drag;
* ``corrected``: wing drag uses the local ``qb_i``, tail drag ``qb_i S_t (CD0 + kD CLt_i^2)``.

Examples
--------
>>> from vfa.model.parameters import VFAParameters
>>> from vfa.model.variants import Conventions
>>> from vfa.model.kinematics import panel_kinematics
>>> k = panel_kinematics(30.0, 0.147, 0.0, 0.1745, 0.0, s=80.0)
>>> p = VFAParameters()
>>> loads = aero_loads(k, 0.1745, 5.87e-4, (0.3, 0.3, 0.3), (0.0, 0.0, 0.0), p, Conventions())
>>> float(loads.L) > 0
True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

from .parameters import VFAParameters
from .variants import Conventions


def wind_to_body(sa, caa, sb, cb) -> list[list[Any]]:
    """Rotation ``H(a, b)`` from wind to body axes (Gibson eq. 13), from ``sin a``,
    ``cos a``, ``sin b``, ``cos b``."""
    return [[caa * cb, -caa * sb, -sa], [sb, cb, 0.0], [sa * cb, -sa * sb, caa]]


def roll(s, c) -> list[list[Any]]:
    """Rotation ``R(phi) = [[1,0,0],[0,c,s],[0,-s,c]]`` about the x axis, from
    ``s = sin phi``, ``c = cos phi``."""
    return [[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]]


def matvec(M, v) -> tuple[Any, Any, Any]:
    """3x3 (nested list) times 3-vector."""
    return tuple(M[r][0] * v[0] + M[r][1] * v[1] + M[r][2] * v[2] for r in range(3))


def matTvec(M, v) -> tuple[Any, Any, Any]:
    """Transpose of a 3x3 (nested list) times 3-vector."""
    return tuple(M[0][r] * v[0] + M[1][r] * v[1] + M[2][r] * v[2] for r in range(3))


@dataclass(frozen=True)
class AeroLoads:
    """Aerodynamic loads (lbf, ft lbf); tuples are indexed 0, 1, 2 = panels 1, 2, 3.

    Attributes
    ----------
    P : tuple of 3-tuples
        Total panel load (wing + tail) in the centre-body frame.
    Pt : tuple of 3-tuples
        Tail part of the panel load in the centre-body frame.
    Pl3 : 3-tuple
        Total load of panel 3 in panel 3's own axes (drives the hinge).
    M_wing : SX
        Sum of the wing pitching moments ``sum qb_i c S_w (CM0 + CMd da_i + CMa a_i)``.
    D, L : SX
        Vehicle drag and lift (wind axes of the state's ``alpha``).
    """

    P: tuple
    Pt: tuple
    Pl3: tuple
    M_wing: Any
    D: Any
    L: Any


def aero_loads(kin, eta, rho, d_a, d_e, p: VFAParameters, conv: Conventions,
               alpha=None) -> AeroLoads:
    """Panel and vehicle aerodynamic loads.

    Parameters
    ----------
    kin : PanelKinematics
        Output of :func:`vfa.model.kinematics.panel_kinematics`.
    eta : float or SX
        Dihedral (rad); panel 1 loads are rotated by ``R(eta)``, panel 3 by ``R(-eta)``.
    rho : float or SX
        Air density (slug/ft^3).
    d_a, d_e : 3-tuples
        Aileron and elevator deflection of panels 1, 2, 3 (rad).
    p : VFAParameters
    conv : Conventions
        ``local_qbar_drag`` and ``tail_drag`` select the drag model.
    alpha : SX, optional
        Angle of attack whose wind axes define D and L (default: the air-relative one;
        the dynamics pass the state alpha so that the equations of motion stay those of
        Gibson 45 when gusts are present).

    Returns
    -------
    AeroLoads
    """
    if alpha is None:
        alpha = kin.alpha_air
    qb_vehicle = 0.5 * rho * kin.V_air**2
    P, Pt = [], []
    Pl3 = None
    s_eta, c_eta = ca.sin(eta), ca.cos(eta)
    M_wing = 0.0
    for i, roll_sign in enumerate((1.0, 0.0, -1.0)):
        qb_i = 0.5 * rho * kin.V[i] ** 2
        a_i = kin.alpha[i]
        CLw = p.CL_alpha * a_i + p.CL_delta * d_a[i]
        CLt = p.CL_alpha * (a_i + d_e[i])
        Lw = qb_i * p.S_w * CLw
        Lt = qb_i * p.S_t * CLt
        qb_drag = qb_i if conv.local_qbar_drag else qb_vehicle
        Dw = qb_drag * p.S_w * (p.CD_0 + p.k_D * CLw**2)
        Dt = qb_i * p.S_t * (p.CD_0 + p.k_D * CLt**2) if conv.tail_drag else 0.0
        H = wind_to_body(kin.sin_alpha[i], kin.cos_alpha[i], kin.sin_beta[i], kin.cos_beta[i])
        pl = matvec(H, (-Dw - Dt, 0.0, -Lw - Lt))
        ptl = matvec(H, (-Dt, 0.0, -Lt))
        if roll_sign == 0.0:
            P.append(pl)
            Pt.append(ptl)
        else:
            R = roll(roll_sign * s_eta, c_eta)
            P.append(matvec(R, pl))
            Pt.append(matvec(R, ptl))
        if i == 2:
            Pl3 = pl
        M_wing = M_wing + qb_i * p.c * p.S_w * (p.CM_0 + p.CM_delta * d_a[i] + p.CM_alpha * a_i)
    total = tuple(P[0][k] + P[1][k] + P[2][k] for k in range(3))
    wind = matTvec(wind_to_body(ca.sin(alpha), ca.cos(alpha), 0.0, 1.0), total)
    return AeroLoads(
        P=tuple(P), Pt=tuple(Pt), Pl3=Pl3, M_wing=M_wing, D=-wind[0], L=-wind[2]
    )
