"""Equations of motion of the N-panel aircraft: Newton-Euler of the panel chain (symbolic).

Generalized speeds: the CG velocity ``v = (u, v, w)`` and the angular velocity
``omega = (p, q, r)`` of the centre panel (body axes, the 3-wing model's reference), and the
hinge rates ``eta'``. With the CG as reference point (positions ``r_k = P_k - c`` of the
panel CGs from the system CG ``c(eta)``) the equations are, for accelerations
``(a_cg, omega', eta'')`` (``a_k = a_cg + omega' x r_k + omega x (omega x r_k) +
2 omega x r_k' + r_k''``, body-frame derivatives; ``f_k = m_k (a_k - g) - F_k``,
``n_k = J_k alpha_k + omega_k x J_k omega_k - M_k`` about the panel CG):

* translation (explicit):      ``m a_cg = sum_k F_k + m g``;
* rotation about the CG (3):   ``sum_k (r_k x f_k + n_k) = 0``;
* hinge ``j`` of side ``s`` (the x moment about the hinge line of all panels outboard of it,
  accumulated from the tip inwards; ``-s`` maps it onto ``eta_j``, since ``phi' = -s eta'``):
  ``-s e_x . sum_{k >= j} [(P_k - h_j) x f_k + n_k] + k_j eta_j + c_j eta_j' - tau0_j = 0``

(``tau0`` a hinge preload: the jig shape that makes a chosen shape the trim). The last two
are Kane's equations for the speeds ``(omega, eta')``, linear in ``acc = (omega', eta'')``: the
residual ``G(x, u, acc)`` and its Jacobian, the mass matrix ``M = dG/dacc`` (symmetric
positive definite), give
``acc = -M^-1 G(x, u, 0)`` and the exact Jacobians ``d acc / dx = -M^-1 dG/dx``
(:mod:`.model`). Every term is a sum over panels with prefix/suffix recursions: O(N).

The state derivatives ``(V', alpha', beta')`` follow from ``v' = a_cg - omega x v``; the
kinematic rows are the 3-2-1 Euler angle rates, ``h' = -z_D'`` and the north/east position
rates. With symmetric motion and N = 3 these are the 3-wing model's equations (Gibson 45-46,
``corrected``): a test checks it to 1e-9.

Examples
--------
>>> from vfa.model.flex.parameters import three_wing_parameters
>>> eq = symbolic_equations(three_wing_parameters())
>>> eq.G.numel(), len(eq.sensor_names)
(5, 24)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
from vfa.model.atmosphere import density

from .chain import PanelMotion, chain_motion
from .geometry import RIGID_STATES, PanelLayout, panel_label, panel_layout
from .loads import PanelInputs, panel_loads
from .parameters import FlexParameters

__all__ = ["SymbolicEquations", "symbolic_equations", "state_names", "SENSOR_KINDS"]

#: Measured quantities at a sensor point: angular rates and specific force, local axes.
SENSOR_KINDS = ("p", "q", "r", "ax", "ay", "az")


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(*vs):
    return tuple(sum(v[i] for v in vs) for i in range(3))


def _sub(a, b):
    return tuple(a[i] - b[i] for i in range(3))


def _scale(s, a):
    return tuple(s * a[i] for i in range(3))


def _cross2(a, b):
    """x component of ``a x b`` from the (y, z) components."""
    return a[1] * b[2] - a[2] * b[1]


def state_names(lay: PanelLayout) -> tuple[str, ...]:
    """12 rigid states, the hinge angles, the hinge rates (``etadot_<label>``)."""
    rates = tuple(n.replace("eta_", "etadot_") for n in lay.hinge_names)
    return RIGID_STATES + lay.hinge_names + rates


@dataclass(frozen=True, eq=False)
class SymbolicEquations:
    """The symbols and expressions of :func:`symbolic_equations`.

    Attributes
    ----------
    x, u, ud, udd, d, tau0, acc : SX
        State, inputs, input rates and accelerations, gust ``(u_g, v_g, w_g)`` (body axes,
        ft/s), hinge preloads, accelerations ``(p', q', r', eta'')``.
    trans : SX (3)
        ``(V', alpha', beta')``.
    kin : SX
        Kinematic rows ``(phi', theta', psi', h', x_N', y_E', eta')``.
    G : SX
        Rotational and hinge residuals (linear in ``acc``).
    sensors : SX
        Rates and specific forces at the root and at every tail (``sensor_names``).
    a_cg : SX (3)
        CG acceleration (body axes).
    """

    x: Any
    u: Any
    ud: Any
    udd: Any
    d: Any
    tau0: Any
    acc: Any
    trans: Any
    kin: Any
    G: Any
    sensors: Any
    sensor_names: tuple[str, ...]
    a_cg: Any


@dataclass(frozen=True)
class _Panel:
    k: int
    mo: PanelMotion
    m: float
    cg: tuple          # position, velocity, acceleration of the panel CG (body)
    J: Any


def _inputs_of(p: FlexParameters, lay: PanelLayout, u, ud, udd) -> dict[int, PanelInputs]:
    pos = {name: i for i, name in enumerate(lay.input_names)}
    out = {}
    for k in lay.index:
        lab = panel_label(k)
        t, e, a = pos.get(f"T_{lab}"), pos.get(f"de_{lab}"), pos.get(f"da_{lab}")
        out[k] = PanelInputs(thrust=None if t is None else u[t],
                             de=None if e is None else u[e], de_rate=None if e is None else ud[e],
                             de_acc=None if e is None else udd[e],
                             da=None if a is None else u[a])
    return out


def _inertia_times(pn: _Panel, v):
    """``J_k v`` in body axes (``J`` given in panel axes)."""
    vp = pn.mo.to_panel(v)
    Jv = tuple(sum(float(pn.J[i][j]) * vp[j] for j in range(3)) for i in range(3))
    return pn.mo.to_body(Jv)


class _Assembly:
    """Builds the expressions of one model (kept small: one method per equation group)."""

    def __init__(self, p: FlexParameters, lay: PanelLayout, x, acc, d, tau0):
        self.p, self.lay, self.tau0 = p, lay, tau0
        nh = len(lay.hinge_panel)
        V, al, be, pp, qq, rr, ph, th = (x[i] for i in range(8))
        self.h = x[9]
        eta, etad = x[12:12 + nh], x[12 + nh:12 + 2 * nh]
        self.eta, self.etad = eta, etad
        self.v = (V * ca.cos(al) * ca.cos(be), V * ca.sin(be), V * ca.sin(al) * ca.cos(be))
        self.w = (pp, qq, rr)
        self.wd = (acc[0], acc[1], acc[2])
        self.g = _scale(p.g, (-ca.sin(th), ca.sin(ph) * ca.cos(th), ca.cos(ph) * ca.cos(th)))
        self.gust = (d[0], d[1], d[2])
        self.angles = (ph, th, x[8])
        motions = chain_motion(p.panel_span, lay.index, eta, etad, acc[3:])
        self.panels = [_Panel(k, mo, float(lay.mass[i]),
                              mo.point(*(float(c) for c in lay.cg[i])), lay.inertia[i].tolist())
                       for i, (k, mo) in enumerate(zip(lay.index, motions, strict=True))]
        m = lay.total_mass
        self.m = m
        self.c = tuple(tuple(sum(pn.m * pn.cg[j][i] for pn in self.panels) / m for i in range(3))
                       for j in range(3))

    def relative(self, pos, vel, acc) -> tuple:
        """Position, velocity, acceleration of a point relative to the system CG."""
        c, cd, cdd = self.c
        return _sub(pos, c), _sub(vel, cd), _sub(acc, cdd)

    def absolute_acc(self, a_cg, rel) -> tuple:
        r, rd, rdd = rel
        w = self.w
        return _add(a_cg, _cross(self.wd, r), _cross(w, _cross(w, r)), _scale(2.0, _cross(w, rd)),
                    rdd)

    def air_velocity(self, pn: _Panel, offset) -> tuple:
        """Air-relative velocity of a panel point, panel axes."""
        pos, vel, _ = pn.mo.point(*offset)
        r, rd, _ = self.relative(pos, vel, (0.0, 0.0, 0.0))
        return pn.mo.to_panel(_sub(_add(self.v, _cross(self.w, r), rd), self.gust))

    def loads(self, inputs: dict[int, PanelInputs]) -> list[tuple]:
        """Per panel: (total body force, moment about the panel CG in body axes)."""
        rho = density(self.h, self.p.R_E)
        out = []
        for pn in self.panels:
            ld = panel_loads(self.p, lambda off, pn=pn: self.air_velocity(pn, off), rho,
                             inputs[pn.k])
            F, Mc = (0.0, 0.0, 0.0), _add(pn.mo.to_body(ld.moment_panel), ld.moment_body)
            for f_panel, off in ld.forces:
                fb = pn.mo.to_body(f_panel)
                F = _add(F, fb)
                Mc = _add(Mc, _cross(_sub(pn.mo.point(*off)[0], pn.cg[0]), fb))
            out.append((F, Mc))
        return out

    def residuals(self, a_cg, loads) -> tuple[list, list]:
        """Per panel ``f_k`` and ``n_k`` (module docstring)."""
        fs, ns = [], []
        for pn, (F, Mc) in zip(self.panels, loads, strict=True):
            a = self.absolute_acc(a_cg, self.relative(*pn.cg))
            fs.append(_sub(_scale(pn.m, _sub(a, self.g)), F))
            wk = (self.w[0] + pn.mo.dphi, self.w[1], self.w[2])
            ak = _add(self.wd, (pn.mo.ddphi, 0.0, 0.0), _cross(self.w, (pn.mo.dphi, 0.0, 0.0)))
            ns.append(_sub(_add(_inertia_times(pn, ak), _cross(wk, _inertia_times(pn, wk))), Mc))
        return fs, ns

    def moment_about_cg(self, fs, ns):
        tot = (0.0, 0.0, 0.0)
        for pn, f, n in zip(self.panels, fs, ns, strict=True):
            tot = _add(tot, _cross(self.relative(*pn.cg)[0], f), n)
        return list(tot)

    def hinge_residuals(self, fs, ns) -> list:
        p, lay = self.p, self.lay
        pos = {pn.k: i for i, pn in enumerate(self.panels)}
        kk, cc = p.stiffness, p.damping
        G = [None] * len(lay.hinge_panel)
        for s in (1, -1):
            Fout, Mx, h_out = (0.0, 0.0, 0.0), 0.0, None
            for j in range(p.M, 0, -1):
                i = pos[s * j]
                pn = self.panels[i]
                h = (0.0, *pn.mo.hinge[0])
                Mx = Mx + _cross2(_sub(pn.cg[0], h), fs[i]) + ns[i][0]
                if h_out is not None:
                    Mx = Mx + _cross2(_sub(h_out, h), Fout)
                Fout, h_out = _add(Fout, fs[i]), h
                hj = lay.hinge_position(s * j)
                G[hj] = -s * Mx + kk[hj] * self.eta[hj] + cc[hj] * self.etad[hj] - self.tau0[hj]
        return G

    def translation(self, a_cg):
        u, v, w = self.v
        pp, qq, rr = self.w
        ud = a_cg[0] - (qq * w - rr * v)
        vd = a_cg[1] - (rr * u - pp * w)
        wd = a_cg[2] - (pp * v - qq * u)
        uw2 = u * u + w * w
        V2 = uw2 + v * v
        dot = u * ud + w * wd
        return [(dot + v * vd) / ca.sqrt(V2), (u * wd - w * ud) / uw2,
                (vd * uw2 - v * dot) / (V2 * ca.sqrt(uw2))]

    def kinematics(self):
        ph, th, ps = self.angles
        pp, qq, rr = self.w
        u, v, w = self.v
        sf, cf, st, ct, sp, cp = (ca.sin(ph), ca.cos(ph), ca.sin(th), ca.cos(th), ca.sin(ps),
                                  ca.cos(ps))
        xN = u * ct * cp + v * (sf * st * cp - cf * sp) + w * (cf * st * cp + sf * sp)
        yE = u * ct * sp + v * (sf * st * sp + cf * cp) + w * (cf * st * sp - sf * cp)
        zD = -u * st + v * sf * ct + w * cf * ct
        rows = [pp + (qq * sf + rr * cf) * st / ct, qq * cf - rr * sf, (qq * sf + rr * cf) / ct,
                -zD, xN, yE]
        return ca.vertcat(*rows, self.etad)

    def sensors(self, a_cg) -> tuple[list, list[str]]:
        """Rates and specific force at the root (body axes) and at each tail (panel axes)."""
        zero = (0.0, 0.0, 0.0)
        a0 = self.absolute_acc(a_cg, self.relative(zero, zero, zero))
        vals = [*self.w, *_sub(a0, self.g)]
        names = [f"{q}_root" for q in SENSOR_KINDS]
        for pn in self.panels:
            if pn.k not in self.p.tails:
                continue
            tail = pn.mo.point(-self.p.boom_length, 0.0, 0.0)
            a = self.absolute_acc(a_cg, self.relative(*tail))
            rates = pn.mo.to_panel((self.w[0] + pn.mo.dphi, self.w[1], self.w[2]))
            vals += [*rates, *pn.mo.to_panel(_sub(a, self.g))]
            names += [f"{q}_t{panel_label(pn.k)}" for q in SENSOR_KINDS]
        return vals, names


def symbolic_equations(p: FlexParameters, lay: PanelLayout | None = None) -> SymbolicEquations:
    """The symbolic model of ``p`` (module docstring)."""
    lay = panel_layout(p) if lay is None else lay
    nh, nu = len(lay.hinge_panel), len(lay.input_names)
    x = ca.SX.sym("x", 12 + 2 * nh)
    u, ud, udd = (ca.SX.sym(n, nu) for n in ("u", "ud", "udd"))
    d, tau0, acc = ca.SX.sym("d", 3), ca.SX.sym("tau0", nh), ca.SX.sym("acc", 3 + nh)
    asm = _Assembly(p, lay, x, acc, d, tau0)
    loads = asm.loads(_inputs_of(p, lay, u, ud, udd))
    F = _add(*[F for F, _ in loads])
    a_cg = _add(_scale(1.0 / asm.m, F), asm.g)
    fs, ns = asm.residuals(a_cg, loads)
    G = asm.moment_about_cg(fs, ns) + asm.hinge_residuals(fs, ns)
    sens, names = asm.sensors(a_cg)
    return SymbolicEquations(x=x, u=u, ud=ud, udd=udd, d=d, tau0=tau0, acc=acc,
                             trans=ca.vertcat(*asm.translation(a_cg)), kin=asm.kinematics(),
                             G=ca.vertcat(*G), sensors=ca.vertcat(*sens),
                             sensor_names=tuple(names), a_cg=ca.vertcat(*a_cg))
