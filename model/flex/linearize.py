"""Exact linearization of the N-panel model: the evaluation model (2.14) of the thesis.

At a point ``(x0, u0, tau0)`` with accelerations ``acc0 = -M^-1 G`` (0 at a trim), the
accelerations' derivatives are ``d acc / dv = -M^-1 dG/dv`` (``G`` linear in ``acc``, ``M``
its mass matrix; exact, not a finite difference), and::

    x' = A x + B0 u + B1 u' + B2 u'' + Bd d
    y  = C x + D0 u + D1 u' + D2 u''

with ``y`` the candidate sensors (rates and specific forces at the root and at every tail).
``B1, B2, D1, D2`` are the control-rate and control-acceleration terms (elevator rate lift
and elevator inertia): the *design model* drops them, the *evaluation model* keeps them
(thesis 2.2.2). :meth:`FlexLinearization.outputs` adds rigid states (e.g. ``phi``,
``beta``) to the sensor rows.

Examples
--------
>>> import math
>>> from vfa.model.flex.parameters import three_wing_parameters
>>> from vfa.model.flex.model import build_flex_model
>>> from vfa.model.flex.groups import three_wing_groups
>>> from vfa.model.flex.trim import trim_flex
>>> m = build_flex_model(three_wing_parameters())
>>> tp = trim_flex(m, 30.0, 4e4, groups=three_wing_groups(m.layout),
...                free=("T", "d_ao", "d_ec", "d_eo"),
...                hold={"alpha": math.radians(8.4426), "d_ac": math.radians(16.923)},
...                eta=[math.radians(10)] * 2, shape="held")
>>> lin = linearize_flex(m, tp)
>>> lin.A.shape, lin.C.shape
((16, 16), (24, 16))
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .model import FlexModel
from .trim import FlexTrim

__all__ = ["FlexLinearization", "linearize_flex", "linearize_point"]


@dataclass(frozen=True, eq=False)
class FlexLinearization:
    """Linear evaluation model at a trim (module docstring).

    Attributes
    ----------
    A, B0, B1, B2, Bd : ndarray
        ``(n, n)``, ``(n, n_u)`` x 3 (inputs, rates, accelerations), ``(n, 3)`` gust.
    C, D0, D1, D2 : ndarray
        Sensor rows ``(n_s, n)`` and their input, rate and acceleration terms.
    M : ndarray
        Mass matrix of ``(p', q', r', eta'')`` at the point.
    state_names, input_names, sensor_names : tuple of str
    """

    A: np.ndarray
    B0: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    D0: np.ndarray
    D1: np.ndarray
    D2: np.ndarray
    M: np.ndarray = field(repr=False)
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    sensor_names: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of ``A``, largest real part first."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.argsort(-ev.real, kind="stable")]

    def outputs(self, names) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(C, D0, D1, D2)`` of the named outputs: sensors or states."""
        n, nu = self.n, self.B0.shape[1]
        rows = []
        for name in names:
            if name in self.sensor_names:
                i = self.sensor_names.index(name)
                rows.append((self.C[i], self.D0[i], self.D1[i], self.D2[i]))
            elif name in self.state_names:
                e = np.zeros(n)
                e[self.state_names.index(name)] = 1.0
                rows.append((e, np.zeros(nu), np.zeros(nu), np.zeros(nu)))
            else:
                raise ValueError(f"unknown output {name!r}: not a sensor "
                                 f"({', '.join(self.sensor_names[:6])}, ...) or a state")
        if not rows:
            return np.zeros((0, n)), np.zeros((0, nu)), np.zeros((0, nu)), np.zeros((0, nu))
        return tuple(np.array([r[j] for r in rows]) for j in range(4))


def _total(J, out: str, dacc: dict, inp: str) -> np.ndarray:
    return J.d[out][inp] + J.d[out]["acc"] @ dacc[inp]


def linearize_flex(m: FlexModel, tp: FlexTrim) -> FlexLinearization:
    """Exact Jacobians of ``m`` at the trim ``tp`` (module docstring)."""
    return linearize_point(m, tp.x0, tp.u0, tau0=tp.tau0)


def linearize_point(m: FlexModel, x, u, ud=None, udd=None, d=None,
                    tau0=None) -> FlexLinearization:
    """Exact Jacobians of ``m`` at any point (off trim: ``acc != 0`` is solved first)."""
    args = m.args(x, u, ud, udd, d, tau0)
    _, J = m.accelerations(*args)
    Minv_neg = -np.linalg.inv(J.M)
    dacc = {v: Minv_neg @ J.d["G"][v] for v in ("x", "u", "ud", "udd", "d")}
    K = np.array(m.kin_jac(args[0]))
    nh = m.n_h

    def rows(v: str, kin: np.ndarray) -> np.ndarray:
        tr = _total(J, "trans", dacc, v)
        a = dacc[v]
        return np.vstack([tr, a[:3], kin[:6], kin[6:6 + nh], a[3:]])

    zu = np.zeros((K.shape[0], m.n_u))
    A = rows("x", K)
    B0, B1, B2 = (rows(v, zu) for v in ("u", "ud", "udd"))
    Bd = rows("d", np.zeros((K.shape[0], 3)))
    C, D0, D1, D2 = (_total(J, "sensors", dacc, v) for v in ("x", "u", "ud", "udd"))
    return FlexLinearization(A=A, B0=B0, B1=B1, B2=B2, Bd=Bd, C=C, D0=D0, D1=D1, D2=D2, M=J.M,
                             state_names=m.state_names, input_names=m.input_names,
                             sensor_names=m.sensor_names)
