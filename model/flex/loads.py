"""Strip aerodynamics and thrust of one panel (Gibson et al. 2011 eqs. 37-44, per panel).

For a panel with local air-relative velocity ``v'`` (panel axes) at its quarter chord:
``alpha = atan2(v'_z, v'_x)``, ``sin beta = v'_y / |v'|``, ``qb = rho |v'|^2 / 2``;

* wing: ``CL_w = CLa alpha + CLd da``, ``L_w = qb S CL_w``, ``D_w = qb S (CD0 + kD CL_w^2)``,
  pitching moment ``qb S c (CM0 + CMd da + CMa alpha)`` (about the body y axis as in the
  3-wing model, or the panel's own y axis: ``wing_moment_axis``);
* tail (on boom panels): ``CL_t = CLa (alpha_t + de) + C_Lde' de' c_t / (2 V_t)``,
  ``L_t = qb_t S_t CL_t``, ``D_t = qb_t S_t (CD0 + kD CL_t^2)`` at ``(-l_b, 0, 0)``; with the
  panel's velocity (Gibson) or the tail point's (``tail_velocity``); a vertical fin adds the
  side force ``-qb_t S_v CLa beta_t``; the elevator's reaction moment ``-I_e de''`` acts on
  the boom about the panel y axis;
* engine: thrust ``(T, 0, 0)`` at ``engine_offset``.

Wind-axis loads ``(-D, Y, -L)`` are rotated into panel axes by ``H(alpha, beta)`` (Gibson
eq. 13, :func:`vfa.model.aerodynamics.wind_to_body`), with the sines and cosines taken from
the velocity components as in the 3-wing model.

Examples
--------
>>> from vfa.model.flex.parameters import three_wing_parameters
>>> w = wind_angles((30.0, 0.0, 3.0))
>>> round(float(w.alpha), 6), float(w.sb)
(0.099669, 0.0)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
from vfa.model.aerodynamics import matvec, wind_to_body

from .parameters import FlexParameters

__all__ = ["WindAngles", "wind_angles", "PanelInputs", "PanelLoads", "panel_loads"]


@dataclass(frozen=True)
class WindAngles:
    """Local airspeed and flow angles from a panel-axes air-relative velocity."""

    V: Any
    alpha: Any
    sa: Any
    caa: Any
    sb: Any
    cb: Any

    def H(self) -> list[list[Any]]:
        """Wind -> panel rotation ``H(alpha, beta)``."""
        return wind_to_body(self.sa, self.caa, self.sb, self.cb)

    @property
    def beta(self):
        """Sideslip ``atan2(v_y, |(v_x, v_z)|)`` (= ``asin(v_y / V)``)."""
        return ca.atan2(self.sb, self.cb)


def wind_angles(v: tuple) -> WindAngles:
    """:class:`WindAngles` of the panel-axes velocity ``v`` (module docstring)."""
    W = ca.sqrt(v[0] ** 2 + v[2] ** 2)
    V = ca.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    return WindAngles(V=V, alpha=ca.atan2(v[2], v[0]), sa=v[2] / W, caa=v[0] / W, sb=v[1] / V,
                      cb=W / V)


@dataclass(frozen=True)
class PanelInputs:
    """The inputs acting on one panel (``None`` where the panel has no such device)."""

    thrust: Any = None
    de: Any = None
    de_rate: Any = None
    de_acc: Any = None
    da: Any = None


@dataclass(frozen=True)
class PanelLoads:
    """External loads of one panel.

    Attributes
    ----------
    forces : list of (3-tuple, 3-tuple)
        ``(force in panel axes, panel-frame offset of its point from the quarter chord)``.
    moment_panel : 3-tuple
        Pure moment in panel axes.
    moment_body : 3-tuple
        Pure moment in body axes (the Gibson wing moment).
    alpha : SX
        The wing's local angle of attack (diagnostics).
    """

    forces: list = field(default_factory=list)
    moment_panel: tuple = (0.0, 0.0, 0.0)
    moment_body: tuple = (0.0, 0.0, 0.0)
    alpha: Any = 0.0


def _tail_loads(p: FlexParameters, w: WindAngles, rho, inp: PanelInputs) -> tuple:
    qb = 0.5 * rho * w.V**2
    c_t = p.tail_area / 20.0
    CLt = p.CL_alpha * (w.alpha + inp.de)
    if p.elevator_rate_lift:
        CLt = CLt + p.elevator_rate_lift * inp.de_rate * c_t / (2.0 * w.V)
    Lt = qb * p.tail_area * CLt
    Dt = qb * p.tail_area * (p.CD_0 + p.k_D * CLt**2)
    Y = -qb * p.fin_area * p.CL_alpha * w.beta if p.fin_area else 0.0
    return matvec(w.H(), (-Dt, Y, -Lt))


def panel_loads(p: FlexParameters, velocity: Callable[[tuple], tuple], rho,
                inp: PanelInputs) -> PanelLoads:
    """Loads of one panel (module docstring).

    Parameters
    ----------
    p : FlexParameters
    velocity : callable
        ``velocity(offset)``: air-relative velocity, panel axes, of the point at panel-frame
        ``offset`` from the quarter chord.
    rho : SX
        Air density (slug/ft^3).
    inp : PanelInputs
    """
    S = p.panel_span * p.chord
    w = wind_angles(velocity((0.0, 0.0, 0.0)))
    qb = 0.5 * rho * w.V**2
    da = 0.0 if inp.da is None else inp.da
    CLw = p.CL_alpha * w.alpha + p.CL_delta * da
    Lw, Dw = qb * S * CLw, qb * S * (p.CD_0 + p.k_D * CLw**2)
    forces = [(matvec(w.H(), (-Dw, 0.0, -Lw)), (0.0, 0.0, 0.0))]
    Mw = qb * S * p.chord * (p.CM_0 + p.CM_delta * da + p.CM_alpha * w.alpha)
    m_panel, m_body = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    (m_body if p.wing_moment_axis == "body" else m_panel)[1] = Mw
    if inp.de is not None:
        tail = (-p.boom_length, 0.0, 0.0)
        wt = w if p.tail_velocity == "panel" else wind_angles(velocity(tail))
        forces.append((_tail_loads(p, wt, rho, inp), tail))
        if p.elevator_inertia:
            m_panel[1] = m_panel[1] - p.elevator_inertia * inp.de_acc
    if inp.thrust is not None:
        forces.append(((inp.thrust, 0.0, 0.0), (p.engine_offset[0], 0.0, p.engine_offset[1])))
    return PanelLoads(forces=forces, moment_panel=tuple(m_panel), moment_body=tuple(m_body),
                      alpha=w.alpha)
