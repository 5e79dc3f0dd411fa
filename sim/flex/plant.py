"""The full-order evaluation model as a simulator plant (``vfa.sim.loop.plant.PlantModel``).

States: the modal coordinates ``xi`` of the core (:mod:`.modal`) followed by the ignorable
states (heading, north/east position), then the actuators (:mod:`.actuators`). With the
effective inputs ``s = Lambda* (delta + Theta*^T Phi(x_p))`` (2.10) and the actuators' own
rate and acceleration::

    xi'    = Lam xi + V^-1 (B0 s + B1 Lambda* delta' + B2 Lambda* delta'')     (2.14)
    y      = [C_y V xi; z],  z = C_z V xi + D_z s,   z = (phi, beta)

(the rate and acceleration terms of the evaluation model act on the actuators' motion; the
``Theta*`` part enters through ``B0`` only). ``Phi(x_p)`` is the wing shape: the tip heights
above the trim shape, ``dihedral_sym = (z_L + z_R)/2`` and ``dihedral_anti = (z_L - z_R)/2``
(ft; linearized in the hinge angles). ``modal_linear=False`` leaves out ``Lam xi`` (the
linear part the exponential step integrates exactly).

Examples
--------
>>> from vfa.sim.flex.plant import SHAPE_STATES
>>> SHAPE_STATES
('dihedral_sym', 'dihedral_anti')
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from vfa.controller.runtime.products import product
from vfa.model.flex import FlexModel
from vfa.model.lazy import lazy_property
from vfa.sim.loop.plant import PlantModel
from vfa.sim.scenarios.envelope import Envelope

from .actuators import ChannelActuators
from .design_model import DesignModels
from .modal import IGNORABLE, ModalForm, modal_form

__all__ = ["FullOrderPlant", "full_order_plant_model", "SHAPE_STATES", "CORE_MAPS",
           "tip_height_rows", "parabolic_dihedral"]

SHAPE_STATES = ("dihedral_sym", "dihedral_anti")
#: The maps of ``xi`` every stage evaluates, multiplied as one stacked matrix: a few rows
#: each over hundreds of modes, one row-by-row product of all of them reads ``xi`` once and
#: is tall enough for the column loop of :mod:`vfa.controller.runtime.products` (at 700
#: states about 3x faster than four separate products).
CORE_MAPS = ("Cy", "Cz", "theta_rows", "Aic")


def tip_height_rows(m: FlexModel) -> np.ndarray:
    """``(2, n_x)``: linearized left and right tip heights (ft, up) in the state."""
    s, M = m.params.panel_span, m.params.M
    rows = np.zeros((2, m.n_x))
    for side, r in (("L", 0), ("R", 1)):
        for j in range(1, M + 1):
            rows[r, m.index(f"eta_{side}{j}")] = (M - j + 1) * s
    return rows


def parabolic_dihedral(m: FlexModel, tip_ft: float) -> np.ndarray:
    """State deviation of a parabolic wing shape with both tips ``tip_ft`` up (constant
    hinge angle: constant curvature)."""
    x = np.zeros(m.n_x)
    s, M = m.params.panel_span, m.params.M
    x[12:12 + m.n_h] = tip_ft / (s * M * (M + 1) / 2.0)
    return x


def _tup(a) -> tuple:
    return tuple(tuple(float(v) for v in row) for row in np.atleast_2d(a))


@dataclass(frozen=True, eq=False)
class FullOrderPlant(PlantModel):
    """The model of the module docstring (build with :func:`full_order_plant_model`)."""

    modal: ModalForm = field(repr=False)
    mats: dict = field(repr=False)
    y_names: tuple[str, ...] = ()
    z_names: tuple[str, ...] = ("phi", "beta")
    u_names: tuple[str, ...] = ("T_diff", "de_diff")
    plant_states: tuple[str, ...] = ()
    theta_states: tuple[str, ...] = SHAPE_STATES
    actuator: ChannelActuators = None
    envelope: Envelope = None
    disturbance_names: tuple[str, ...] = ()
    output_is_angle: tuple[bool, ...] = ()
    input_is_angle: bool = False
    modal_linear: bool = True
    digest: str = ""

    @property
    def m(self) -> int:  # type: ignore[override]
        return len(self.u_names)

    def _structure(self) -> dict:
        return {"plant": "flex-full-order", "digest": self.digest,
                "modal_linear": self.modal_linear}

    def _plant_params(self) -> list:
        return []

    def _mv(self, key: str, v):
        return product(ca.DM(self.mats[key]), v)

    @lazy_property
    def _core_stack(self) -> tuple[ca.DM, dict]:
        rows = np.cumsum([0] + [self.mats[k].shape[0] for k in CORE_MAPS])
        return (ca.DM(np.vstack([self.mats[k] for k in CORE_MAPS])),
                {k: (int(a), int(b)) for k, a, b in zip(CORE_MAPS, rows[:-1], rows[1:],
                                                        strict=True)})

    def _core(self, key: str, xi):
        """``mats[key] @ xi`` for a map of :data:`CORE_MAPS` (its rows of the stacked
        product; the stage's several calls are one after common subexpressions)."""
        W, rows = self._core_stack
        a, b = rows[key]
        return product(W, xi)[a:b]

    def deviation(self, x, par, name: str):
        return self._core("theta_rows", x[: self.modal.V.shape[0]])[self.theta_states.index(name)]

    def outputs(self, X: dict, eff, exo: dict, par: dict):
        xi = X["x"][: self.modal.V.shape[0]]
        return ca.vertcat(self._core("Cy", xi), self._core("Cz", xi) + self._mv("Dz", eff))

    def _modal_part(self, xi):
        out = ca.SX.zeros(xi.numel())
        for b in self.modal.blocks:
            i = b.index
            if b.kind == "real":
                out[i] = b.lam.real * xi[i]
            else:
                s, w = b.lam.real, b.lam.imag
                out[i] = s * xi[i] + w * xi[i + 1]
                out[i + 1] = -w * xi[i] + s * xi[i + 1]
        return out

    def _derivative(self, x, eff, rate, acc):
        nc = self.modal.V.shape[0]
        xi, ign = x[:nc], x[nc:]
        dxi = self._mv("Bm", eff) + self._mv("B1m", rate) + self._mv("B2m", acc)
        if self.modal_linear:
            dxi = dxi + self._modal_part(xi)
        dign = self._core("Aic", xi) + self._mv("Aii", ign)
        return ca.vertcat(dxi, dign)

    def dynamics(self, x, eff, exo: dict, par: dict):
        z = ca.SX.zeros(self.m)
        return self._derivative(x, eff, z, z)

    def rhs(self, X: dict, u, exo: dict, noise: dict, par: dict):
        eff = self.effective(X, u, exo, noise, par)
        u_c = self.command(u, exo, noise)
        xa, trim = X["xa"], self.trim(par)
        xa_dot = self.actuator.rhs(xa, u_c, trim, par)
        rate = xa_dot[: self.m]
        acc = self.actuator.acceleration(xa, u_c, trim, par)
        lam = par["Lambda"]
        xdot = self._derivative(X["x"], eff, ca.mtimes(lam, rate), ca.mtimes(lam, acc))
        return ca.vertcat(xdot, xa_dot), rate

    def surfaces(self, eff, par: dict):
        return eff

    def schedule(self, y, par: dict):
        return ca.DM.zeros(1, 1)

    def envelope_values(self, X: dict, par: dict):
        return self._mv("env_rows", X["x"][: self.modal.V.shape[0]])

    def physical(self, x: np.ndarray) -> np.ndarray:
        """Full-order state (deviation) from the simulated ``[xi, ignorable]`` rows."""
        mf = self.modal
        n = mf.V.shape[0] + mf.ignorable.size
        out = np.zeros((np.atleast_2d(x).shape[0], n))
        xs = np.atleast_2d(x)
        out[:, mf.core] = xs[:, : mf.V.shape[0]] @ mf.V.T
        out[:, mf.ignorable] = xs[:, mf.V.shape[0]: n]
        return out


def _envelope(limits: dict) -> Envelope:
    names = tuple(limits)
    return Envelope(names, tuple(-v for v in limits.values()), tuple(limits.values()),
                    (180.0 / np.pi,) * len(names), ("deg",) * len(names))


def full_order_plant_model(m: FlexModel, dm: DesignModels, outputs, actuator: ChannelActuators,
                           envelope: dict | None = None) -> FullOrderPlant:
    """The evaluation model of ``dm`` with the measured ``outputs`` (strictly proper sensors:
    their direct, rate and acceleration terms must vanish) and the tracked ``phi, beta``."""
    sys = dm.design
    names = dm.output_names
    rows = [names.index(o) for o in outputs]
    for D in (sys.D, dm.D1, dm.D2):
        if np.abs(D[rows]).max() > 1e-9 * max(1.0, np.abs(D).max()):
            raise ValueError(f"outputs {list(outputs)} have direct input terms; the flex plant "
                             "model takes strictly proper measurements (rates)")
    ign = tuple(dm.state_names.index(s) for s in IGNORABLE)
    mf = modal_form(sys.A, ign)
    V, Vi, core = mf.V, mf.Vinv, mf.core
    zr = [names.index(z) for z in dm.tracked]
    env = envelope or {"phi": np.radians(80.0), "beta": np.radians(45.0)}
    env_rows = np.array([np.eye(len(dm.state_names))[dm.state_names.index(k)] for k in env])
    tips = tip_height_rows(m)
    shape = np.array([0.5 * (tips[0] + tips[1]), 0.5 * (tips[0] - tips[1])])
    mats = {"Bm": Vi @ sys.B[core], "B1m": Vi @ dm.B1[core], "B2m": Vi @ dm.B2[core],
            "Aic": sys.A[np.ix_(mf.ignorable, core)] @ V,
            "Aii": sys.A[np.ix_(mf.ignorable, mf.ignorable)],
            "Cy": sys.C[rows][:, core] @ V, "Cz": sys.C[zr][:, core] @ V, "Dz": sys.D[zr],
            "theta_rows": shape[:, core] @ V, "env_rows": env_rows[:, core] @ V}
    h = hashlib.sha256()
    for k in sorted(mats):
        h.update(k.encode())
        h.update(np.ascontiguousarray(mats[k]).tobytes())
    h.update(np.ascontiguousarray(mf.Lam).tobytes())
    states = tuple(f"xi{i}" for i in range(V.shape[0])) + IGNORABLE
    return FullOrderPlant(modal=mf, mats=mats, y_names=tuple(outputs) + dm.tracked,
                          plant_states=states, actuator=actuator, envelope=_envelope(env),
                          output_is_angle=(True,) * (len(outputs) + len(dm.tracked)),
                          digest=h.hexdigest())
