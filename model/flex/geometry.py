"""Numeric layout of the N-panel aircraft: panels, hinges, mass properties, names.

Panel ``k`` (``-M .. M``) has the label ``C`` (k = 0), ``R<k>`` (right) or ``L<-k>`` (left);
the hinge at a panel's inboard edge carries the panel's label (``eta_R1`` joins ``C`` and
``R1``). Hinges, and every per-hinge vector, are ordered spatially: left tip -> centre ->
right tip (``L_M .. L_1, R_1 .. R_M``).

Each panel is one rigid body: its wing strip (mass ``panel_mass`` at the quarter chord,
inertia ``diag(kxx2, kyy2, kzz2) * panel_mass``) plus the point masses of an engine and a
boom it carries, combined into a mass ``m``, a CG offset ``(gx, 0, gz)`` in panel axes from
the quarter chord and an inertia tensor about that CG (parallel-axis theorem).

Examples
--------
>>> from vfa.model.flex.parameters import three_wing_parameters
>>> g = panel_layout(three_wing_parameters())
>>> g.labels, g.hinge_names
(('L1', 'C', 'R1'), ('eta_L1', 'eta_R1'))
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parameters import FlexParameters

__all__ = ["PanelLayout", "panel_layout", "panel_label", "RIGID_STATES", "RIGID_UNITS"]

#: The 12 rigid-body states (6 degrees of freedom), in state-vector order.
RIGID_STATES: tuple[str, ...] = ("V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi",
                                 "h", "x_N", "y_E")
RIGID_UNITS: tuple[str, ...] = ("ft/s", "rad", "rad", "rad/s", "rad/s", "rad/s", "rad", "rad",
                                "rad", "ft", "ft", "ft")


def panel_label(k: int) -> str:
    """``C``, ``R<k>`` or ``L<-k>``."""
    return "C" if k == 0 else (f"R{k}" if k > 0 else f"L{-k}")


def _point_inertia(m: float, r: np.ndarray) -> np.ndarray:
    return m * (float(r @ r) * np.eye(3) - np.outer(r, r))


@dataclass(frozen=True, eq=False)
class PanelLayout:
    """Per-panel numbers (arrays indexed by position ``k + M``) and the names.

    Attributes
    ----------
    index : tuple of int
        Panel indices ``-M .. M``.
    labels : tuple of str
    side : ndarray
        -1 (left), 0 (centre), +1 (right).
    mass : ndarray
        Panel mass incl. engine and boom (slug).
    cg : ndarray (N, 3)
        CG offset from the quarter chord, panel axes (ft).
    inertia : ndarray (N, 3, 3)
        Inertia about the panel CG, panel axes (slug ft^2).
    hinge_names : tuple of str
        ``eta_<label>``, left tip -> right tip.
    hinge_panel : tuple of int
        Panel index outboard of each hinge.
    input_names : tuple of str
        Raw inputs: engine thrusts ``T_<label>`` (lbf), elevators ``de_<label>`` (rad),
        ailerons ``da_<label>`` (rad).
    """

    index: tuple[int, ...]
    labels: tuple[str, ...]
    side: np.ndarray
    mass: np.ndarray
    cg: np.ndarray
    inertia: np.ndarray
    hinge_names: tuple[str, ...]
    hinge_panel: tuple[int, ...]
    input_names: tuple[str, ...]

    @property
    def total_mass(self) -> float:
        """Aircraft mass (slug)."""
        return float(self.mass.sum())

    def hinge_position(self, k: int) -> int:
        """Position of the hinge at the inboard edge of panel ``k`` in the hinge vector."""
        return self.hinge_panel.index(k)


def panel_layout(p: FlexParameters) -> PanelLayout:
    """The numeric layout of ``p`` (module docstring)."""
    M = p.M
    index = tuple(range(-M, M + 1))
    kx, ky, kz = p.radii2()
    mass, cg, inertia = [], [], []
    for k in index:
        pts = [(p.panel_mass, np.zeros(3))]
        if k in p.engines and p.engine_weight > 0:
            pts.append((p.engine_weight / p.g, np.array([p.engine_offset[0], 0.0,
                                                         p.engine_offset[1]])))
        if k in p.tails and p.boom_weight > 0:
            pts.append((p.boom_weight / p.g, np.array([-p.boom_cg * p.boom_length, 0.0, 0.0])))
        m = sum(mi for mi, _ in pts)
        g = sum(mi * ri for mi, ri in pts) / m
        J = np.diag([kx, ky, kz]) * p.panel_mass
        for mi, ri in pts[1:]:
            J = J + _point_inertia(mi, ri - g)
        J = J + _point_inertia(p.panel_mass, -g)
        mass.append(m)
        cg.append(g)
        inertia.append(J)
    hinge_panel = tuple(k for k in index if k != 0)
    labels = tuple(panel_label(k) for k in index)
    inputs = (tuple(f"T_{panel_label(k)}" for k in sorted(p.engines))
              + tuple(f"de_{panel_label(k)}" for k in sorted(p.tails))
              + tuple(f"da_{panel_label(k)}" for k in sorted(p.ailerons)))
    return PanelLayout(index=index, labels=labels, side=np.sign(np.array(index, dtype=float)),
                       mass=np.array(mass), cg=np.array(cg), inertia=np.array(inertia),
                       hinge_names=tuple(f"eta_{panel_label(k)}" for k in hinge_panel),
                       hinge_panel=hinge_panel, input_names=inputs)
