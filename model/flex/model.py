"""The N-panel model as CasADi Functions and its numeric forward dynamics.

``build_flex_model(params)`` assembles the equations of :mod:`.equations` once and wraps
them:

* ``dyn(x, u, ud, udd, d, tau0, acc) -> (trans, G, sensors)``: translational rows
  ``(V', alpha', beta')``, the residual ``G`` (linear in ``acc``) and the candidate sensors;
* ``kin(x) -> (phi', theta', psi', h', x_N', y_E', eta')`` with its Jacobian ``kin_jac``;
* :meth:`FlexModel.jacobian` - all exact first derivatives of ``dyn`` at a point
  (:class:`~.jacobian.ReverseJacobian`);
* :meth:`FlexModel.xdot` - the state derivative, ``acc = -M^-1 G(x, u, 0)`` with the mass
  matrix ``M = dG/dacc`` from the same Jacobian.

Inputs: ``u`` the raw inputs (``layout.input_names``: engine thrusts in lbf, elevators and
ailerons in rad), ``ud``/``udd`` their rates and accelerations (they enter through the
elevator inertia and rate lift only), ``d`` the gust ``(u_g, v_g, w_g)`` (ft/s, body axes),
``tau0`` the hinge preloads (ft lbf).

Examples
--------
>>> from vfa.model.flex.parameters import three_wing_parameters
>>> m = build_flex_model(three_wing_parameters())
>>> m.n_x, m.n_u, m.n_acc
(16, 9, 5)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from vfa.model.lazy import lazy_property
from vfa.model.sxlock import sx_locked

from .equations import state_names, symbolic_equations
from .geometry import PanelLayout, panel_layout
from .jacobian import ReverseJacobian
from .parameters import FlexParameters

__all__ = ["FlexModel", "FlexJacobian", "build_flex_model", "ACC_ROWS", "TRANS_ROWS",
           "KIN_ROWS"]

#: State rows given by the translational, acceleration and kinematic parts.
TRANS_ROWS = ("V", "alpha", "beta")
ACC_ROWS = ("p", "q", "r")
KIN_ROWS = ("phi", "theta", "psi", "h", "x_N", "y_E")


@dataclass(frozen=True, eq=False)
class FlexJacobian:
    """Exact first derivatives of ``dyn`` at one point, split by output and input.

    ``d[out][inp]`` with ``out`` in ``trans, G, sensors`` and ``inp`` in
    ``x, u, ud, udd, d, tau0, acc``; ``values`` the outputs at the point.
    """

    d: dict
    values: dict

    @property
    def M(self) -> np.ndarray:
        """Mass matrix ``dG/dacc``."""
        return self.d["G"]["acc"]


@dataclass(frozen=True, eq=False)
class FlexModel:
    """The symbolic N-panel model and its numeric functions (module docstring)."""

    params: FlexParameters
    layout: PanelLayout
    dyn: ca.Function = field(repr=False)
    kin: ca.Function = field(repr=False)
    kin_jac: ca.Function = field(repr=False)
    state_names: tuple[str, ...] = ()
    sensor_names: tuple[str, ...] = ()

    @property
    def input_names(self) -> tuple[str, ...]:
        return self.layout.input_names

    @property
    def n_x(self) -> int:
        return len(self.state_names)

    @property
    def n_u(self) -> int:
        return len(self.layout.input_names)

    @property
    def n_h(self) -> int:
        """Number of hinges."""
        return len(self.layout.hinge_names)

    @property
    def n_acc(self) -> int:
        """Accelerations solved from ``G``: ``(p', q', r', eta'')``."""
        return 3 + self.n_h

    def index(self, name: str) -> int:
        """Position of state ``name``."""
        return self.state_names.index(name)

    @lazy_property
    def _rev(self) -> ReverseJacobian:
        return ReverseJacobian(self.dyn, batch=16)

    def args(self, x, u=None, ud=None, udd=None, d=None, tau0=None, acc=None) -> list:
        """Numeric argument list of ``dyn`` with zeros for the omitted ones."""
        def z(v, n):
            return np.zeros(n) if v is None else np.asarray(v, dtype=float).ravel()
        nu = self.n_u
        return [z(x, self.n_x), z(u, nu), z(ud, nu), z(udd, nu), z(d, 3), z(tau0, self.n_h),
                z(acc, self.n_acc)]

    def jacobian(self, *args) -> FlexJacobian:
        """:class:`FlexJacobian` at the ``dyn`` arguments ``args`` (see :meth:`args`)."""
        J = self._rev(*args)
        vals = [np.array(v).ravel() for v in self.dyn(*args)]
        outs = ("trans", "G", "sensors")
        ins = ("x", "u", "ud", "udd", "d", "tau0", "acc")
        r = np.cumsum([0] + [v.size for v in vals])
        c = np.cumsum([0] + [a.size for a in args])
        d = {o: {i: J[r[a]:r[a + 1], c[b]:c[b + 1]] for b, i in enumerate(ins)}
             for a, o in enumerate(outs)}
        return FlexJacobian(d=d, values=dict(zip(outs, vals, strict=True)))

    def accelerations(self, *args) -> tuple[np.ndarray, FlexJacobian]:
        """``acc = -M^-1 G(x, u, 0)`` and the Jacobian at that ``acc`` (``args`` with any
        ``acc``: ``G`` is linear in it)."""
        a0 = list(args)
        a0[6] = np.zeros(self.n_acc)
        J0 = self.jacobian(*a0)
        acc = -np.linalg.solve(J0.M, J0.values["G"])
        if not np.any(acc):
            return acc, J0
        a0[6] = acc
        return acc, self.jacobian(*a0)

    def assemble(self, trans, acc, kin) -> np.ndarray:
        """State derivative from its three parts (row order ``state_names``)."""
        nh = self.n_h
        return np.concatenate([trans, acc[:3], kin[:6], kin[6:6 + nh], acc[3:]])

    def xdot(self, x, u=None, ud=None, udd=None, d=None, tau0=None) -> np.ndarray:
        """State derivative ``f(x, u, ud, udd, d, tau0)``."""
        args = self.args(x, u, ud, udd, d, tau0)
        acc, J = self.accelerations(*args)
        return self.assemble(J.values["trans"], acc, np.array(self.kin(args[0])).ravel())


@sx_locked
def build_flex_model(params: FlexParameters) -> FlexModel:
    """Build the symbolic model of ``params`` and its Functions (module docstring)."""
    lay = panel_layout(params)
    eq = symbolic_equations(params, lay)
    args = [eq.x, eq.u, eq.ud, eq.udd, eq.d, eq.tau0, eq.acc]
    dyn = ca.Function("flex_dyn", args, [eq.trans, eq.G, eq.sensors],
                      ["x", "u", "ud", "udd", "d", "tau0", "acc"], ["trans", "G", "sensors"])
    kin = ca.Function("flex_kin", [eq.x], [eq.kin], ["x"], ["kin"])
    kin_jac = ca.Function("flex_kin_jac", [eq.x], [ca.jacobian(eq.kin, eq.x)], ["x"], ["J"])
    return FlexModel(params=params, layout=lay, dyn=dyn, kin=kin, kin_jac=kin_jac,
                     state_names=state_names(lay), sensor_names=eq.sensor_names)
