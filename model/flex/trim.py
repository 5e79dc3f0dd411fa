"""Trim of the N-panel aircraft: steady, level, wings-level flight.

The state is ``x = [V0, alpha, 0, 0, 0, 0, 0, theta = alpha, 0, h0, 0, 0, eta, 0]`` (gamma = 0,
no rotation, hinges at rest); the trim equations are ``(V', alpha', beta') = 0`` and
``G(x, u, acc = 0) = 0`` (rotation and every hinge: ``acc = -M^-1 G = 0``). The unknowns
are chosen by the caller:

* ``alpha`` unless held, and the free input groups (:mod:`.groups`);
* the shape: ``shape="jig"`` holds the hinge angles at ``eta`` (default 0: a flat wing, the
  Vulture's "zero dihedral" trim) and solves the hinge preloads ``tau0`` (the jig shape);
  ``"natural"`` holds ``tau0`` (default 0) and solves ``eta`` (the wing bends under load);
  ``"held"`` holds both (the 3-wing model's trim: the surfaces balance the hinges).

Gauss-Newton with a backtracking line search on all ``3 + 3 + n_hinges`` equations (the
lateral ones vanish by symmetry; ``lstsq`` handles the rank). A point is accepted when
``max |x' - x'_target| <= 1e-9`` (the full state derivative, accelerations solved from the
mass matrix; the target is ``x_N' = V0``, 0 elsewhere) and ``alpha`` lies in [-10, 25] deg,
surfaces within +-45 deg, engines at non-negative thrust; otherwise
:class:`vfa.model.trim.TrimInfeasibleError` names the condition.

Examples
--------
>>> import math
>>> from vfa.model.flex.parameters import three_wing_parameters
>>> from vfa.model.flex.model import build_flex_model
>>> from vfa.model.flex.groups import three_wing_groups
>>> m = build_flex_model(three_wing_parameters())
>>> tp = trim_flex(m, 30.0, 4e4, groups=three_wing_groups(m.layout),
...                free=("T", "d_ao", "d_ec", "d_eo"),
...                hold={"alpha": math.radians(8.4426), "d_ac": math.radians(16.923)},
...                eta=[math.radians(10)] * 2, shape="held")
>>> round(tp.values["T"], 3)
121.206
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from vfa.model.trim import TrimInfeasibleError

from .model import FlexModel

__all__ = ["FlexTrim", "trim_flex", "SHAPES", "FLEX_TRIM_TOL", "trim_state"]

SHAPES = ("jig", "natural", "held")
#: Acceptance threshold on ``max |x'|`` at the trim.
FLEX_TRIM_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class FlexTrim:
    """A trim point of the N-panel model.

    Attributes
    ----------
    V0, h0 : float
    x0, u0, tau0 : ndarray
        State, raw inputs, hinge preloads.
    values : dict
        ``alpha`` and every group value (held and solved).
    free : tuple of str
        Solved-for variables (``tau0``/``eta`` for the shape unknowns).
    shape : str
    residual : float
        ``max |x'|``.
    iterations : int
    groups : dict
        The group weights used.
    """

    V0: float
    h0: float
    x0: np.ndarray = field(repr=False)
    u0: np.ndarray = field(repr=False)
    tau0: np.ndarray = field(repr=False)
    values: dict = field(default_factory=dict)
    free: tuple[str, ...] = ()
    shape: str = "jig"
    residual: float = math.inf
    iterations: int = 0
    groups: dict = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict:
        """JSON-ready record."""
        return {"V0": self.V0, "h0": self.h0, "x0": self.x0.tolist(), "u0": self.u0.tolist(),
                "tau0": self.tau0.tolist(), "values": dict(self.values), "free": list(self.free),
                "shape": self.shape, "residual": self.residual, "iterations": self.iterations}


def trim_state(m: FlexModel, V0: float, h0: float, alpha: float, eta) -> np.ndarray:
    """The level-flight trim state of the module docstring."""
    x = np.zeros(m.n_x)
    x[[m.index(n) for n in ("V", "alpha", "theta", "h")]] = [V0, alpha, alpha, h0]
    x[12:12 + m.n_h] = eta
    return x


class _Problem:
    """The trim unknowns ``z`` and the residual of one trim request."""

    def __init__(self, m: FlexModel, V0, h0, groups, free, hold, eta, tau0, shape):
        self.m, self.V0, self.h0, self.groups, self.shape = m, V0, h0, groups, shape
        self.scalars = [n for n in free]
        self.hold = dict(hold)
        self.eta = np.asarray(eta, dtype=float)
        self.tau0 = np.asarray(tau0, dtype=float)
        self.n_shape = m.n_h if shape in ("jig", "natural") else 0

    def unpack(self, z):
        vals = {**self.hold, **dict(zip(self.scalars, z[:len(self.scalars)], strict=True))}
        eta, tau0 = self.eta.copy(), self.tau0.copy()
        if self.shape == "jig":
            tau0 = z[len(self.scalars):]
        elif self.shape == "natural":
            eta = z[len(self.scalars):]
        u = sum((vals.get(g, 0.0) * w for g, w in self.groups.items()),
                np.zeros(self.m.n_u))
        return vals, trim_state(self.m, self.V0, self.h0, vals["alpha"], eta), u, tau0

    def residual(self, z) -> np.ndarray:
        """The residual ``[(V', alpha', beta'); G(acc = 0)]`` at ``z``."""
        _, x, u, tau0 = self.unpack(z)
        trans, G, _ = self.m.dyn(*self.m.args(x, u, tau0=tau0))
        return np.concatenate([np.array(trans).ravel(), np.array(G).ravel()])

    def jacobian(self, z) -> np.ndarray:
        """Its exact Jacobian w.r.t. ``z``."""
        _, x, u, tau0 = self.unpack(z)
        J = self.m.jacobian(*self.m.args(x, u, tau0=tau0))
        ia, it = self.m.index("alpha"), self.m.index("theta")
        blocks = []
        for o in ("trans", "G"):
            cols = [J.d[o]["x"][:, ia] + J.d[o]["x"][:, it] if n == "alpha"
                    else J.d[o]["u"] @ self.groups[n] for n in self.scalars]
            b = np.column_stack(cols) if cols else np.zeros((len(J.values[o]), 0))
            if self.shape == "jig":
                b = np.hstack([b, J.d[o]["tau0"]])
            elif self.shape == "natural":
                b = np.hstack([b, J.d[o]["x"][:, 12:12 + self.m.n_h]])
            blocks.append(b)
        return np.vstack(blocks)


def _gauss_newton(prob: _Problem, z, max_iter: int):
    """Gauss-Newton with backtracking; stops at the round-off floor (no decrease)."""
    R = prob.residual(z)
    it = 0
    while it < max_iter:
        it += 1
        dz = np.linalg.lstsq(prob.jacobian(z), -R, rcond=None)[0]
        step, nR = 1.0, np.linalg.norm(R)
        while step >= 1e-4:
            Rt = prob.residual(z + step * dz)
            if np.all(np.isfinite(Rt)) and np.linalg.norm(Rt) < nR:
                break
            step *= 0.5
        if step < 1e-4:              # no decrease along the Newton direction: at the floor
            break
        z, R = z + step * dz, Rt
        if np.max(np.abs(step * dz) / (1.0 + np.abs(z))) < 1e-14:
            break
    return z, it


def _check(m: FlexModel, tp: FlexTrim) -> None:
    why = []
    if not tp.residual <= FLEX_TRIM_TOL:
        why.append(f"residual max|x'| = {tp.residual:.3g} > {FLEX_TRIM_TOL:g}")
    a = tp.values["alpha"]
    if not math.radians(-10) <= a <= math.radians(25):
        why.append(f"alpha = {math.degrees(a):.3f} deg outside [-10, 25]")
    for name, v in zip(m.input_names, tp.u0, strict=True):
        if name.startswith("T_") and v < 0:
            why.append(f"{name} = {v:.3g} lbf < 0")
        elif not name.startswith("T_") and abs(v) > math.radians(45):
            why.append(f"{name} = {math.degrees(v):.2f} deg outside +-45")
    if why:
        vals = ", ".join(f"{k}={v:.6g}" for k, v in tp.values.items())
        raise TrimInfeasibleError(f"no trim at V0={tp.V0:g} ft/s, h0={tp.h0:g} ft: "
                                  f"{'; '.join(why)} (values {vals})")


def trim_flex(m: FlexModel, V0: float, h0: float, *, groups: Mapping[str, np.ndarray],
              free: Sequence[str] = ("alpha", "T", "de"), hold: Mapping[str, float] | None = None,
              eta=None, tau0=None, shape: str = "jig", guess: Mapping[str, float] | None = None,
              max_iter: int = 40) -> FlexTrim:
    """Trim of ``m`` at ``V0`` (ft/s), ``h0`` (ft) (module docstring).

    Parameters
    ----------
    m : FlexModel
    V0, h0 : float
    groups : mapping
        Input groups (:func:`~.groups.standard_groups`); groups neither free nor held are 0.
    free : sequence of str
        ``alpha`` and/or group names to solve for.
    hold : mapping, optional
        Held values (``alpha`` must be free or held).
    eta, tau0 : array, optional
        Held hinge angles (``jig``, ``held``) / preloads (``natural``, ``held``); default 0.
    shape : {"jig", "natural", "held"}
    guess : mapping, optional
        Initial values of free scalars (default: alpha 5 deg, thrust 1 lbf/engine, 0).
    max_iter : int

    Returns
    -------
    FlexTrim
    """
    hold = dict(hold or {})
    if shape not in SHAPES:
        raise ValueError(f"shape must be one of {SHAPES}, got {shape!r}")
    unknown = [n for n in list(free) + list(hold) if n != "alpha" and n not in groups]
    if unknown:
        raise ValueError(f"unknown trim variable(s) {unknown}; known: alpha, {sorted(groups)}")
    if ("alpha" in free) == ("alpha" in hold):
        raise ValueError("alpha must be either free or held")
    both = set(free) & set(hold)
    if both:
        raise ValueError(f"trim variable(s) {sorted(both)} both free and held")
    eta = np.zeros(m.n_h) if eta is None else np.asarray(eta, dtype=float)
    tau0 = np.zeros(m.n_h) if tau0 is None else np.asarray(tau0, dtype=float)
    prob = _Problem(m, V0, h0, groups, tuple(free), hold, eta, tau0, shape)
    g0 = {"alpha": math.radians(5.0), "T": float(len(m.params.engines)), **(guess or {})}
    z0 = np.concatenate([[g0.get(n, 0.0) for n in free], np.zeros(prob.n_shape)])
    z, it = _gauss_newton(prob, z0, max_iter)
    vals, x0, u0, t0 = prob.unpack(z)
    xd = m.xdot(x0, u0, tau0=t0)
    xd[m.index("x_N")] -= V0                       # level flight: x_N' = V0, the rest 0
    tp = FlexTrim(V0=V0, h0=h0, x0=x0, u0=u0, tau0=np.asarray(t0, dtype=float),
                  values={k: float(v) for k, v in vals.items()},
                  free=tuple(free) + (("tau0",) if shape == "jig" else ("eta",)
                                      if shape == "natural" else ()),
                  shape=shape, residual=float(np.max(np.abs(xd))), iterations=it,
                  groups=dict(groups))
    _check(m, tp)
    return tp
