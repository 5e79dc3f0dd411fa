"""Kinematics of the hinged panel chain relative to the centre-panel frame (symbolic).

All hinge axes are parallel to the body x axis, so every panel stays parallel to the body
x axis and the relative motion is planar in the body (y, z) plane. Panel ``k`` is rotated
about x by ``phi_k`` (panel -> body rotation ``R_x(phi_k)``): its y axis is
``t = (cos phi, sin phi)`` and its z axis ``n = (-sin phi, cos phi)`` in body (y, z). With
the hinge angles ``eta`` (positive = tip up on both sides) the rotation accumulates from the
root: ``phi_k = phi_{k-s} - s eta_k`` (``s`` = +1 right, -1 left), so that a tip-up panel
has ``z < 0`` at its tip.

A point at panel-frame offset ``(dx, a, b)`` from the panel's inboard hinge ``h`` is at
``P = (dx, h + a t + b n)``; with ``t' = phi' n`` and ``n' = -phi' t`` (body-frame
derivatives)::

    P'  = h'  + a phi' n - b phi' t
    P'' = h'' + a (phi'' n - phi'^2 t) - b (phi'' t + phi'^2 n)

and the next hinge is the point ``a = s * span`` of the panel.

Examples
--------
>>> import casadi as ca
>>> eta = ca.SX.sym("eta", 2)
>>> mo = chain_motion(80.0, [-1, 0, 1], eta, 0 * eta, 0 * eta)
>>> pos, _, _ = mo[2].point(0.0, 0.0, 0.0)
>>> float(ca.Function("f", [eta], [pos[1]])([0.0, 0.0]))  # R1's quarter chord: y = s
80.0
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

__all__ = ["PanelMotion", "chain_motion"]


@dataclass(frozen=True)
class PanelMotion:
    """Relative kinematics of one panel in the centre-panel (body) frame.

    Attributes
    ----------
    phi, dphi, ddphi : SX
        Rotation about body x and its first two body-frame derivatives.
    t, n : (SX, SX)
        Panel y and z axes in body (y, z).
    hinge : tuple of three (SX, SX)
        Inboard hinge position, velocity and acceleration in body (y, z) (the centre
        panel: its quarter chord, the origin).
    a0 : float
        Panel-frame y of the quarter chord from the hinge (``s span / 2``; 0 for the centre).
    side : int
    """

    phi: Any
    dphi: Any
    ddphi: Any
    t: tuple
    n: tuple
    hinge: tuple
    a0: float
    side: int

    def point(self, dx: float, dy: float, dz: float) -> tuple[tuple, tuple, tuple]:
        """Body-frame position, velocity and acceleration (3-tuples) of the point at
        panel-frame offset ``(dx, dy, dz)`` from the quarter chord (module docstring)."""
        a, b = self.a0 + dy, dz
        (h, hd, hdd), t, n = self.hinge, self.t, self.n
        w, wd, w2 = self.dphi, self.ddphi, self.dphi * self.dphi
        pos = tuple(h[i] + a * t[i] + b * n[i] for i in range(2))
        vel = tuple(hd[i] + a * w * n[i] - b * w * t[i] for i in range(2))
        acc = tuple(hdd[i] + a * (wd * n[i] - w2 * t[i]) - b * (wd * t[i] + w2 * n[i])
                    for i in range(2))
        return (dx, *pos), (0.0, *vel), (0.0, *acc)

    def to_body(self, v: tuple) -> tuple:
        """Panel-axes 3-vector in body axes."""
        t, n = self.t, self.n
        return (v[0], v[1] * t[0] + v[2] * n[0], v[1] * t[1] + v[2] * n[1])

    def to_panel(self, v: tuple) -> tuple:
        """Body-axes 3-vector in panel axes."""
        t, n = self.t, self.n
        return (v[0], v[1] * t[0] + v[2] * t[1], v[1] * n[0] + v[2] * n[1])


def _rotated(phi) -> tuple[tuple, tuple]:
    c, s = ca.cos(phi), ca.sin(phi)
    return (c, s), (-s, c)


def chain_motion(span: float, index, eta, etad, etadd) -> list[PanelMotion]:
    """:class:`PanelMotion` of every panel, in the order of ``index`` (``-M .. M``).

    Parameters
    ----------
    span : float
        Span of one panel (ft).
    index : sequence of int
        Panel indices ``-M .. M``.
    eta, etad, etadd : SX
        Hinge angles, rates and accelerations, left tip -> right tip (``n_panels - 1``).
    """
    M = (len(index) - 1) // 2
    zero2 = (0.0, 0.0)
    centre = PanelMotion(0.0, 0.0, 0.0, (1.0, 0.0), (0.0, 1.0), (zero2, zero2, zero2), 0.0, 0)
    out = {0: centre}
    for s in (1, -1):
        prev = centre
        for j in range(1, M + 1):
            k = s * j
            h = M - j if s < 0 else M - 1 + j           # position in the hinge vector
            phi = prev.phi - s * eta[h]
            dphi = prev.dphi - s * etad[h]
            ddphi = prev.ddphi - s * etadd[h]
            a_edge = s * span / 2.0 if j == 1 else s * span
            pos, vel, acc = prev.point(0.0, a_edge - prev.a0, 0.0)
            t, n = _rotated(phi)
            out[k] = prev = PanelMotion(phi, dphi, ddphi, t, n, (pos[1:], vel[1:], acc[1:]),
                                        s * span / 2.0, s)
    return [out[k] for k in index]
