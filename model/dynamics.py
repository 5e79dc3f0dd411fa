"""Equations of motion of the 3-wing VFA and the symbolic model (Gibson 45-46, typos fixed).

``build_model`` assembles the full nonlinear model as CasADi SX expressions, with all
constants of :class:`~vfa.model.parameters.VFAParameters` folded in as numbers, and wraps it
into ``casadi.Function`` objects that are cheap to call in integration loops.

States ``x = [V, alpha, h, theta, q, eta, etadot]`` (ft/s, rad, ft, rad, rad/s, rad, rad/s),
inputs ``u = [T, d_ac, d_ao, d_ec, d_eo]`` (lbf, rad): total thrust along body x through the
CG, centre aileron, outer ailerons (one input for both), centre elevator, outer elevators.
Disturbances ``d = [u_g, w_g]`` (ft/s): air-mass (gust) velocity in centre-body axes, x
forward and z down (an updraft is ``w_g < 0``); ``d = 0`` is still air. The states ``V``,
``alpha`` are the velocity relative to the still atmosphere; the loads use the
air-relative velocity.

Equations (``gamma = theta - alpha``, ``c1 = 3 I*yy``, ``c2 = 2 I*zz - 2 I*yy + m* s^2/6``)::

    Vdot     = (T cos a - D) / m - g sin gamma
    adot     = -(T sin a + L) / (m V) + q + g cos(gamma) / V
    hdot     = V sin gamma,  thetadot = q
    qdot     = (M - 2 c2 se ce etadot q) / (c1 + c2 se^2)
    etaddot  = (H_j - kk eta - kc etadot + d1 - d2) / d3,  wdot = Vdot sin a + V cos a adot

with the variant-dependent ``d1, d2, d3`` and outer-panel lever ``l_o`` of the spec (see
``model/README.md``). Outputs: the nonlinear normal acceleration ``a_z_nonlinear`` (ft/s^2),
the specific force (total non-gravitational force / mass) along the centre-body z axis,
positive down (same sign convention as the thesis' linear ``A_z``; at level trim it is
about ``-g``).

Examples
--------
>>> import numpy as np
>>> m = build_model("thesis")
>>> x = [30.0, 0.147, 4e4, 0.147, 0.0, 0.1745, 0.0]
>>> xdot = m.f(x, [118.0, 0.3, 0.5, 0.07, -0.33], [0.0, 0.0])
>>> xdot.shape
(7, 1)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from . import integrate
from .aerodynamics import aero_loads
from .atmosphere import density
from .kinematics import panel_kinematics
from .parameters import VFAParameters
from .sxlock import sx_locked
from .variants import Conventions, check_variant

STATE_NAMES: tuple[str, ...] = ("V", "alpha", "h", "theta", "q", "eta", "etadot")
STATE_UNITS: tuple[str, ...] = ("ft/s", "rad", "ft", "rad", "rad/s", "rad", "rad/s")
INPUT_NAMES: tuple[str, ...] = ("T", "d_ac", "d_ao", "d_ec", "d_eo")
INPUT_UNITS: tuple[str, ...] = ("lbf", "rad", "rad", "rad", "rad")
DISTURBANCE_NAMES: tuple[str, ...] = ("u_g", "w_g")
DISTURBANCE_UNITS: tuple[str, ...] = ("ft/s", "ft/s")
#: Index of every state / input / disturbance by name (use these, never bare integers).
X = {name: i for i, name in enumerate(STATE_NAMES)}
U = {name: i for i, name in enumerate(INPUT_NAMES)}
D = {name: i for i, name in enumerate(DISTURBANCE_NAMES)}


@dataclass(frozen=True, eq=False)
class VFAModel:
    """The symbolic nonlinear model and its numeric CasADi functions.

    Attributes
    ----------
    variant : {"thesis", "corrected", "custom"}
    params : VFAParameters
    conventions : Conventions
        The convention switches behind ``variant``.
    f : casadi.Function
        ``xdot = f(x[7], u[5], d[2])``.
    accel : casadi.Function
        ``a_z_nonlinear = accel(x, u, d)`` (ft/s^2, body z, positive down).
    jac : casadi.Function
        ``(A, B, Bd) = jac(x, u, d)``: exact Jacobians of ``f`` w.r.t. x, u, d.
    accel_jac : casadi.Function
        ``(Ca, Da) = accel_jac(x, u, d)``: Jacobians of ``a_z_nonlinear``.
    loads : casadi.Function
        Diagnostic outputs ``(L, D, M, H_j)`` (lbf, lbf, ft lbf, ft lbf) of (x, u, d).
    rk4 : casadi.Function
        One classical Runge-Kutta step ``x_next = rk4(x, u, d, dt)`` with u, d held over
        the step (one call instead of four; the numeric call overhead dominates ``f``).
    """

    variant: str
    params: VFAParameters
    conventions: Conventions
    f: ca.Function = field(repr=False)
    accel: ca.Function = field(repr=False)
    jac: ca.Function = field(repr=False)
    accel_jac: ca.Function = field(repr=False)
    loads: ca.Function = field(repr=False)
    rk4: ca.Function = field(repr=False)
    state_names: tuple[str, ...] = STATE_NAMES
    input_names: tuple[str, ...] = INPUT_NAMES
    disturbance_names: tuple[str, ...] = DISTURBANCE_NAMES
    state_units: tuple[str, ...] = STATE_UNITS
    input_units: tuple[str, ...] = INPUT_UNITS
    disturbance_units: tuple[str, ...] = DISTURBANCE_UNITS

    @property
    def n_x(self) -> int:
        """Number of states (7)."""
        return len(self.state_names)

    @property
    def n_u(self) -> int:
        """Number of inputs (5)."""
        return len(self.input_names)

    @property
    def n_d(self) -> int:
        """Number of disturbance (gust) inputs (2)."""
        return len(self.disturbance_names)


def equations_of_motion(x, u, d, p: VFAParameters, conv: Conventions):
    """Symbolic state derivative, normal acceleration and loads.

    Parameters
    ----------
    x, u, d : casadi.SX
        State (7), input (5) and disturbance (2) column vectors.
    p : VFAParameters
    conv : Conventions
        Variant switches (``Conventions.of("thesis")`` etc.).

    Returns
    -------
    xdot : casadi.SX (7)
    a_z : casadi.SX
        Nonlinear normal acceleration (ft/s^2, body z, positive down).
    loads : tuple of casadi.SX
        ``(L, D, M, H_j)``.
    """
    V, a, h, theta, q, eta, etadot = (x[X[n]] for n in STATE_NAMES)
    T, d_ac, d_ao, d_ec, d_eo = (u[U[n]] for n in INPUT_NAMES)
    s, g, ms = p.s, p.g, p.m_star
    se, ce = ca.sin(eta), ca.cos(eta)

    kin = panel_kinematics(V, a, q, eta, etadot, s=s, u_g=d[D["u_g"]], w_g=d[D["w_g"]])
    rho = density(h, p.R_E)
    loads = aero_loads(kin, eta, rho, (d_ao, d_ac, d_ao), (d_eo, d_ec, d_eo), p, conv,
                       alpha=a)
    P1, P2, P3 = loads.P
    Pt = loads.Pt

    # pitching moment about the CG (spec "Moments")
    l_o = (s / 6.0) * se if conv.outer_lever else s / 2.0 - (s / 3.0) * se
    M = (loads.M_wing + p.l_b * (Pt[0][2] + Pt[1][2] + Pt[2][2])
         - l_o * (P1[0] + P3[0]) + (s / 3.0) * se * P2[0])
    # hinge moment on panel 3 about the joint, in panel 3's own axes
    H_j = -(s / 2.0) * (loads.Pl3[2] + ms * g * ce * ca.cos(theta))

    m = p.m
    gamma = theta - a
    c1 = 3.0 * p.I_yy
    c2 = 2.0 * p.I_zz - 2.0 * p.I_yy + ms * s**2 / 6.0
    Vdot = (T * ca.cos(a) - loads.D) / m - g * ca.sin(gamma)
    adot = -(T * ca.sin(a) + loads.L) / (m * V) + q + g * ca.cos(gamma) / V
    hdot = V * ca.sin(gamma)
    thetadot = q
    qdot = (M - 2.0 * c2 * se * ce * etadot * q) / (c1 + c2 * se**2)

    uu, ww = V * ca.cos(a), V * ca.sin(a)
    wdot = Vdot * ca.sin(a) + V * ca.cos(a) * adot
    inertia_q2 = (p.I_yy - p.I_zz - ms * s**2 / 12.0) * se * ce * q**2
    if conv.hinge_d1:
        d1 = (s / 2.0) * ms * (wdot * ce - (s / 3.0) * se * ce * etadot**2)
    else:
        d1 = (s / 2.0) * ms * (wdot * ce - ww * se * etadot - (2.0 * s / 3.0) * ce * se * etadot**2)
    d2 = inertia_q2 + (1.0 if conv.hinge_d2 else -1.0) * (s / 2.0) * ms * ce * uu * q
    if conv.hinge_d3:
        d3 = p.I_xx + ms * (s**2 / 4.0 - (s**2 / 6.0) * ce**2)
    else:
        d3 = p.I_xx + ms * (s**2 / 4.0 + (s**2 / 6.0) * ca.cos(eta**2))  # [sic] cos(eta^2)
    etaddot = (H_j - p.k_k * eta - p.k_c * etadot + d1 - d2) / d3

    xdot = ca.vertcat(Vdot, adot, hdot, thetadot, qdot, etadot, etaddot)
    total_z = P1[2] + P2[2] + P3[2]
    a_z = total_z / m
    return xdot, a_z, (loads.L, loads.D, M, H_j)


@sx_locked
def build_model(variant: str = "thesis", params: VFAParameters | None = None, *,
                conventions: Conventions | None = None) -> VFAModel:
    """Build the symbolic model and its CasADi functions.

    Parameters
    ----------
    variant : {"thesis", "corrected"}
        ``thesis`` reproduces the thesis' published numbers (including its physically
        inconsistent conventions); ``corrected`` is the physically consistent model.
    params : VFAParameters, optional
        Constants (default: the spec's set).
    conventions : Conventions, optional
        Explicit convention switches for studies of one difference at a time; overrides
        ``variant``, and the model's ``variant`` becomes ``"thesis"``/``"corrected"`` if it
        equals a preset, else ``"custom"``.

    Returns
    -------
    VFAModel

    Examples
    --------
    >>> m = build_model("corrected")
    >>> m.n_x, m.n_u, m.n_d
    (7, 5, 2)
    """
    if conventions is None:
        conv = Conventions.of(check_variant(variant))
    else:
        conv = conventions
        variant = conv.name()
    p = VFAParameters() if params is None else params
    x = ca.SX.sym("x", len(STATE_NAMES))
    u = ca.SX.sym("u", len(INPUT_NAMES))
    d = ca.SX.sym("d", len(DISTURBANCE_NAMES))
    xdot, a_z, (L, Dr, M, H_j) = equations_of_motion(x, u, d, p, conv)
    io = dict(input_names=["x", "u", "d"])
    f = ca.Function("vfa_f", [x, u, d], [xdot], ["x", "u", "d"], ["xdot"])
    accel = ca.Function("a_z_nonlinear", [x, u, d], [a_z], ["x", "u", "d"], ["a_z_nonlinear"])
    jac = ca.Function("vfa_jac", [x, u, d],
                      [ca.jacobian(xdot, x), ca.jacobian(xdot, u), ca.jacobian(xdot, d)],
                      io["input_names"], ["A", "B", "Bd"])
    accel_jac = ca.Function("a_z_nonlinear_jac", [x, u, d],
                            [ca.jacobian(a_z, x), ca.jacobian(a_z, u)],
                            io["input_names"], ["C", "D"])
    loads = ca.Function("vfa_loads", [x, u, d], [L, Dr, M, H_j], io["input_names"],
                        ["L", "D", "M", "H_j"])
    dt = ca.SX.sym("dt")
    rk4 = ca.Function("vfa_rk4", [x, u, d, dt], [integrate.rk4(lambda s: f(s, u, d), x, dt)],
                      ["x", "u", "d", "dt"], ["x_next"])
    return VFAModel(variant=variant, params=p, conventions=conv, f=f, accel=accel, jac=jac,
                    accel_jac=accel_jac, loads=loads, rk4=rk4)
