"""Trim (and quasi-trim) of the 3-wing VFA at given V0, h0, eta0, etadot0 (spec "Trim rules").

The trim variables are ``z = (alpha, T, d_ac, d_ao, d_ec, d_eo)`` (rad, lbf, rad...). The
state is fixed by the flight condition and by level, non-rotating flight:
``x = [V0, alpha, h0, theta = alpha (gamma = 0), q = 0, eta0, etadot0]``; the trim equations
are ``Vdot = adot = qdot = etaddot = 0`` (``hdot = thetadot = 0`` hold identically and
``eta`` drifts at ``etadot0``). A user chooses which of ``z`` are held (at given values),
the rest are free:

* 4 free variables: a square problem, solved by Newton's method;
* more than 4 free: the solution of the trim equations closest (weighted norm
  ``sum w_j (z_j - zref_j)^2``, ``w = 1`` for angles in rad, ``1e-4`` for thrust in lbf) to a
  reference ``zref``, default the ``etadot0 = 0`` trim (default holds) at the same eta0;
* fewer than 4 free: rejected (over-determined).

Defaults (the thesis grid, spec): for ``etadot0 = 0`` hold ``alpha = 8.4426 deg`` and
``d_ac = 16.923 deg``; for ``etadot0 != 0`` (not an equilibrium) the *quasi-trim rule*:
all six free, closest to the ``etadot0 = 0`` trim at the same eta0.

A point is accepted only if its residual ``max_k |xdot_k - xdot_target_k|`` (all seven state
derivatives, target ``etadot0`` for ``eta`` and 0 for the rest) is at most ``1e-9`` and all
variables lie within :class:`TrimBounds`; otherwise :class:`TrimInfeasibleError` is raised.

Examples
--------
>>> import numpy as np
>>> from vfa.model.dynamics import build_model
>>> tp = trim(build_model("thesis"), V0=30.0, h0=40_000.0, eta0=np.deg2rad(10.0))
>>> round(float(tp.u0[0]), 3)  # thrust, lbf
118.352
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .atmosphere import H_MAX_FT, H_MIN_FT
from .dynamics import STATE_NAMES, VFAModel, X

#: The trim variables, in the order used by every vector ``z`` in this module.
TRIM_VARIABLES: tuple[str, ...] = ("alpha", "T", "d_ac", "d_ao", "d_ec", "d_eo")
TRIM_UNITS: tuple[str, ...] = ("rad", "lbf", "rad", "rad", "rad", "rad")
Z = {name: i for i, name in enumerate(TRIM_VARIABLES)}
#: Names of the trim equations (state derivatives that are driven to zero).
TRIM_EQUATIONS: tuple[str, ...] = ("V", "alpha", "q", "etadot")
#: Default held values (spec: alpha0 = 8.4426 deg, d_ac0 = 16.923 deg).
DEFAULT_HOLD: Mapping[str, float] = {"alpha": math.radians(8.4426), "d_ac": math.radians(16.923)}
#: Acceptance threshold on the trim residual.
TRIM_TOL = 1e-9
#: Least-norm weights: 1 for angles in rad, 1e-4 for thrust in lbf (spec).
DEFAULT_WEIGHTS: Mapping[str, float] = {
    "alpha": 1.0, "T": 1e-4, "d_ac": 1.0, "d_ao": 1.0, "d_ec": 1.0, "d_eo": 1.0,
}


class TrimInfeasibleError(RuntimeError):
    """No trim within bounds with residual <= 1e-9 (the message says which and why)."""


@dataclass(frozen=True)
class TrimBounds:
    """Admissible ranges of the trim variables (rad, lbf).

    Attributes
    ----------
    alpha : (float, float)
        Angle of attack range, default (-10, 25) deg: the linear-lift model's domain.
    T : (float, float)
        Thrust range, default (0, 1000) lbf (no reverse thrust).
    surface : (float, float)
        Range of every control surface, default (-45, 45) deg.
    """

    alpha: tuple[float, float] = (math.radians(-10.0), math.radians(25.0))
    T: tuple[float, float] = (0.0, 1000.0)
    surface: tuple[float, float] = (math.radians(-45.0), math.radians(45.0))

    def of(self, name: str) -> tuple[float, float]:
        """Bounds of trim variable ``name``."""
        if name == "alpha":
            return self.alpha
        if name == "T":
            return self.T
        return self.surface


@dataclass(frozen=True, eq=False)
class TrimPoint:
    """A trim (``etadot0 = 0``) or quasi-trim (``etadot0 != 0``) of the model.

    Attributes
    ----------
    variant : str
    V0, h0, eta0, etadot0 : float
        Flight condition (ft/s, ft, rad, rad/s).
    x0 : numpy.ndarray (7,)
        Trim state, order ``STATE_NAMES``.
    u0 : numpy.ndarray (5,)
        Trim input, order ``INPUT_NAMES``.
    residual : float
        ``max |xdot - xdot_target|`` at ``(x0, u0)``.
    xdot : numpy.ndarray (7,)
        State derivative at the trim.
    held : dict
        Held trim variables and their values (rad, lbf).
    free : tuple of str
        Free (solved-for) trim variables.
    rule : str
        ``"square"`` (Newton) or ``"least-norm"``.
    reference : dict or None
        The least-norm reference ``zref`` (``None`` for square problems).
    iterations : int
    """

    variant: str
    V0: float
    h0: float
    eta0: float
    etadot0: float
    x0: np.ndarray = field(repr=False)
    u0: np.ndarray = field(repr=False)
    residual: float
    xdot: np.ndarray = field(repr=False)
    held: dict
    free: tuple[str, ...]
    rule: str
    reference: dict | None = None
    iterations: int = 0

    @property
    def z(self) -> dict[str, float]:
        """All six trim variables by name (rad, lbf)."""
        return {"alpha": float(self.x0[X["alpha"]]),
                **{n: float(v) for n, v in zip(TRIM_VARIABLES[1:], self.u0, strict=True)}}

    @property
    def is_equilibrium(self) -> bool:
        """True when ``etadot0 == 0`` (a true equilibrium, not a quasi-trim)."""
        return self.etadot0 == 0.0


_CACHE: dict[int, tuple[VFAModel, ca.Function]] = {}


def _trim_function(m: VFAModel) -> ca.Function:
    """CasADi function ``(z, c=[V0,h0,eta0,etadot0]) -> (F(4), J(4x6), xdot(7))``."""
    hit = _CACHE.get(id(m))
    if hit is not None and hit[0] is m:
        return hit[1]
    z = ca.SX.sym("z", len(TRIM_VARIABLES))
    c = ca.SX.sym("c", 4)
    V0, h0, eta0, etadot0 = c[0], c[1], c[2], c[3]
    alpha = z[Z["alpha"]]
    x = ca.vertcat(V0, alpha, h0, alpha, 0, eta0, etadot0)
    u = z[1:]
    xdot = m.f(x, u, ca.DM.zeros(m.n_d))
    F = ca.vertcat(*[xdot[X[n]] for n in TRIM_EQUATIONS])
    fun = ca.Function("vfa_trim", [z, c], [F, ca.jacobian(F, z), xdot],
                      ["z", "c"], ["F", "J", "xdot"])
    _CACHE[id(m)] = (m, fun)
    return fun


#: Newton starting points (alpha, T, d_ac, d_ao, d_ec, d_eo), tried in turn until one
#: converges within bounds: moderate deflections near the thesis' trims, then neutral
#: surfaces, then a high-lift start.
_STARTS = (
    (math.radians(8.0), 100.0, math.radians(15.0), math.radians(25.0), math.radians(4.0),
     math.radians(-18.0)),
    (math.radians(4.0), 60.0, 0.0, 0.0, 0.0, 0.0),
    (math.radians(12.0), 200.0, math.radians(25.0), math.radians(35.0), math.radians(-10.0),
     math.radians(-30.0)),
)


def _initial_guesses(held: Mapping[str, float], guess: Mapping[str, float] | None):
    """Starting points for Newton: the user's guess first (if any), then ``_STARTS``."""
    starts = []
    for k, base in enumerate(_STARTS):
        z = np.array(base, dtype=float)
        if k == 0 and guess:
            for n, v in guess.items():
                z[Z[n]] = float(v)
        for n, v in held.items():
            z[Z[n]] = v
        starts.append(z)
    return starts


def _fmt_z(names, z) -> str:
    parts = []
    for n in names:
        v = z[Z[n]]
        parts.append(f"{n}={v:.6g} lbf" if n == "T" else f"{n}={math.degrees(v):.6g} deg")
    return ", ".join(parts) if parts else "none"


def _newton_square(fun, z0, free_idx, c, max_iter=50):
    z = z0.copy()
    F, J, _ = (np.array(a) for a in fun(z, c))
    F = F.ravel()
    it = 0
    while it < max_iter:
        it += 1
        Jf = J[:, free_idx]
        try:
            dz = np.linalg.solve(Jf, -F)
        except np.linalg.LinAlgError:
            break
        step, nF = 1.0, np.linalg.norm(F)
        while True:
            zt = z.copy()
            zt[free_idx] += step * dz
            Ft, Jt, _ = (np.array(a) for a in fun(zt, c))
            Ft = Ft.ravel()
            finite = bool(np.all(np.isfinite(Ft)) and np.all(np.isfinite(Jt)))
            if (finite and np.linalg.norm(Ft) < nF) or step < 1e-4:
                break
            step *= 0.5
        if not finite:  # no finite point along the Newton direction: give up here
            break
        z, F, J = zt, Ft, Jt
        if np.max(np.abs(F)) < 1e-3 * TRIM_TOL or np.max(np.abs(step * dz)) < 1e-15:
            break
    return z, it


def _least_norm(fun, zref, z0, free_idx, c, w, max_iter=100):
    """Closest solution to ``zref`` (weights ``w``) of F(z) = 0 over the free variables.

    Iterates ``z+ = zref + W^-1 J^T (J W^-1 J^T)^-1 (J (z - zref) - F(z))`` whose fixed
    points are exactly the KKT points of ``min (z-zref)^T W (z-zref) s.t. F(z) = 0``.
    """
    z = z0.copy()
    Winv = 1.0 / w[free_idx]
    it = 0
    while it < max_iter:
        it += 1
        F, J, _ = (np.array(a) for a in fun(z, c))
        F = F.ravel()
        Jf = J[:, free_idx]
        dzf = z[free_idx] - zref[free_idx]
        G = (Jf * Winv) @ Jf.T
        try:
            lam = np.linalg.solve(G, Jf @ dzf - F)
        except np.linalg.LinAlgError:
            break
        z_new = z.copy()
        z_new[free_idx] = zref[free_idx] + Winv * (Jf.T @ lam)
        if not np.all(np.isfinite(z_new)):
            break
        step = np.max(np.abs(z_new - z) / (1.0 + np.abs(z)))
        z = z_new
        if step < 1e-13 and np.max(np.abs(F)) < 1e-3 * TRIM_TOL:
            break
    return z, it


def _assess(fun, z, c, etadot0, bounds):
    """Residual (max |xdot - target|) and the names of variables outside the bounds."""
    xdot = np.array(fun(z, c)[2]).ravel()
    target = np.zeros(len(STATE_NAMES))
    target[X["eta"]] = etadot0
    resid = float(np.max(np.abs(xdot - target))) if np.all(np.isfinite(xdot)) else math.inf
    oob = [n for n in TRIM_VARIABLES if not bounds.of(n)[0] <= z[Z[n]] <= bounds.of(n)[1]]
    return resid, oob


def trim(m: VFAModel, V0: float = 30.0, h0: float = 40_000.0, eta0: float = math.radians(10.0),
         etadot0: float = 0.0, hold: Mapping[str, float] | None = None, *,
         reference: Mapping[str, float] | None = None,
         weights: Mapping[str, float] | None = None, bounds: TrimBounds | None = None,
         guess: Mapping[str, float] | None = None) -> TrimPoint:
    """Solve for a trim (``etadot0 = 0``) or quasi-trim (``etadot0 != 0``).

    The spec's trim rules (module docstring), one function each: check the condition and
    the holds (:func:`_checked_condition`); four free variables - Newton
    (:func:`_solve_square`); more - the least-norm solution closest to the reference
    (:func:`_least_norm_reference`, :func:`_solve_least_norm`); accept only residual
    ``<= TRIM_TOL`` within bounds (:func:`_accept`).

    Parameters
    ----------
    m : VFAModel
    V0, h0 : float
        Airspeed (ft/s) and geometric altitude (ft).
    eta0, etadot0 : float
        Dihedral (rad) and dihedral rate (rad/s).
    hold : mapping, optional
        Held trim variables ``{name: value}`` (rad, lbf), names from ``TRIM_VARIABLES``.
        Default: ``DEFAULT_HOLD`` for ``etadot0 = 0``, nothing (quasi-trim rule) otherwise.
    reference : mapping, optional
        Least-norm reference ``zref`` (all six variables); default: the ``etadot0 = 0``
        trim with the default holds at the same V0, h0, eta0.
    weights : mapping, optional
        Least-norm weights (default ``DEFAULT_WEIGHTS``).
    bounds : TrimBounds, optional
    guess : mapping, optional
        Starting values for free variables (Newton, square problems); if Newton fails from
        it, the built-in starting points are tried in turn.

    Returns
    -------
    TrimPoint

    Raises
    ------
    ValueError
        Unknown variable names, or fewer than four free variables.
    TrimInfeasibleError
        No solution within bounds with residual <= 1e-9.
    """
    bounds = TrimBounds() if bounds is None else bounds
    if hold is None:
        hold = dict(DEFAULT_HOLD) if etadot0 == 0.0 else {}
    hold = _checked_condition(V0, h0, eta0, etadot0, hold)
    free = tuple(n for n in TRIM_VARIABLES if n not in hold)
    n_eq = len(TRIM_EQUATIONS)
    if len(free) < n_eq:
        raise ValueError(
            f"trim is over-determined: {len(free)} free variables {list(free)} for {n_eq} "
            f"equations; hold at most {len(TRIM_VARIABLES) - n_eq} of {TRIM_VARIABLES}")
    fun = _trim_function(m)
    c = np.array([V0, h0, eta0, etadot0], dtype=float)
    free_idx = np.array([Z[n] for n in free], dtype=int)
    zref_dict = None
    if len(free) == n_eq:
        rule = "square"
        z, iters = _solve_square(fun, hold, guess, free_idx, c, etadot0, bounds)
    else:
        rule = "least-norm"
        zref_dict = _least_norm_reference(m, V0, h0, eta0, bounds, reference)
        z, iters = _solve_least_norm(fun, zref_dict, hold, weights, free_idx, c)
    cond = (f"variant {m.variant}, V0={V0:g} ft/s, h0={h0:g} ft, "
            f"eta0={math.degrees(eta0):g} deg, etadot0={math.degrees(etadot0):g} deg/s")
    resid, xdot = _accept(fun, z, c, etadot0, bounds, cond, free, hold, rule, iters)
    x0 = np.array([V0, z[Z["alpha"]], h0, z[Z["alpha"]], 0.0, eta0, etadot0])
    u0 = np.array(z[1:], dtype=float)
    for a in (x0, u0, xdot):
        a.setflags(write=False)
    return TrimPoint(variant=m.variant, V0=float(V0), h0=float(h0), eta0=float(eta0),
                     etadot0=float(etadot0), x0=x0, u0=u0, residual=resid, xdot=xdot,
                     held=dict(hold), free=free, rule=rule, reference=zref_dict,
                     iterations=iters)


def _checked_condition(V0: float, h0: float, eta0: float, etadot0: float,
                       hold: Mapping[str, float]) -> dict[str, float]:
    """The held trim variables as ``{name: float}``, after checking their names and the
    flight condition (finite, ``V0 > 0``, ``h0`` inside the standard atmosphere).

    Examples
    --------
    >>> _checked_condition(30.0, 40_000.0, 0.17, 0.0, {"alpha": 0})
    {'alpha': 0.0}
    """
    hold = {str(k): float(v) for k, v in hold.items()}
    unknown = sorted(set(hold) - set(TRIM_VARIABLES))
    if unknown:
        raise ValueError(f"cannot hold {unknown}: trim variables are {TRIM_VARIABLES}")
    for label, val in (("V0", V0), ("h0", h0), ("eta0", eta0), ("etadot0", etadot0)):
        if not math.isfinite(val):
            raise ValueError(f"trim condition {label} must be finite, got {val!r}")
    if V0 <= 0.0:
        raise ValueError(f"trim airspeed V0 must be positive, got {V0!r} ft/s")
    if not H_MIN_FT <= h0 <= H_MAX_FT:
        raise ValueError(f"trim altitude h0 = {h0:g} ft is outside the 1976 standard "
                         f"atmosphere's range [{H_MIN_FT:g}, {H_MAX_FT:g}] ft")
    return hold


def _solve_square(fun, hold, guess, free_idx, c, etadot0, bounds):
    """Four free variables: Newton from the user's ``guess`` and the built-in starts in turn
    (:func:`_initial_guesses`), stopping at the first solution within bounds with residual
    ``<= TRIM_TOL``; else the best one found. Returns ``(z, iterations)``."""
    if guess:
        bad = sorted(set(guess) - set(TRIM_VARIABLES))
        if bad:
            raise ValueError(f"unknown trim variables in guess: {bad}")
    best = None
    for z0 in _initial_guesses(hold, guess):
        z_try, it_try = _newton_square(fun, z0, free_idx, c)
        r_try, oob = _assess(fun, z_try, c, etadot0, bounds)
        key = (bool(oob), r_try > TRIM_TOL, r_try)
        if best is None or key < best[0]:
            best = (key, z_try, it_try)
        if not oob and r_try <= TRIM_TOL:
            break
    _, z, iters = best
    return z, iters


def _least_norm_reference(m, V0, h0, eta0, bounds, reference):
    """The least-norm reference ``zref`` (all six variables): ``reference`` as given, or
    the ``etadot0 = 0`` trim with the default holds at the same ``V0, h0, eta0``."""
    if reference is None:
        try:
            base = trim(m, V0, h0, eta0, 0.0, None, bounds=bounds)
        except TrimInfeasibleError as exc:
            raise TrimInfeasibleError(
                f"least-norm reference (the etadot0 = 0 trim) failed: {exc}") from None
        return base.z
    missing = sorted(set(TRIM_VARIABLES) - set(reference))
    if missing:
        raise ValueError(f"least-norm reference misses trim variables {missing}")
    return {n: float(reference[n]) for n in TRIM_VARIABLES}


def _solve_least_norm(fun, zref_dict, hold, weights, free_idx, c):
    """More than four free variables: the solution closest to ``zref`` (held variables at
    their values) in the weighted norm (:func:`_least_norm`). Returns ``(z, iterations)``."""
    zref = np.array([zref_dict[n] for n in TRIM_VARIABLES])
    for n, v in hold.items():
        zref[Z[n]] = v
    wd = dict(DEFAULT_WEIGHTS if weights is None else weights)
    w = np.array([float(wd[n]) for n in TRIM_VARIABLES])
    if np.any(w[free_idx] <= 0.0):
        raise ValueError("least-norm weights of free variables must be positive")
    return _least_norm(fun, zref, zref.copy(), free_idx, c, w)


def _accept(fun, z, c, etadot0, bounds, cond, free, hold, rule, iters):
    """Acceptance of a solution ``z``: residual ``<= TRIM_TOL`` and every variable within
    ``bounds``, else :class:`TrimInfeasibleError` saying which and why.
    Returns ``(residual, xdot)``."""
    xdot = np.array(fun(z, c)[2], dtype=float).ravel()
    resid, out_of_bounds = _assess(fun, z, c, etadot0, bounds)
    tried = f"free {_fmt_z(free, z)}; held {_fmt_z(tuple(hold), z)}"
    if not resid <= TRIM_TOL:
        raise TrimInfeasibleError(
            f"infeasible trim ({cond}): no solution found, residual {resid:.3e} > "
            f"{TRIM_TOL:g} after {iters} {rule} iterations; {tried}")
    if out_of_bounds:
        raise TrimInfeasibleError(
            f"infeasible trim ({cond}): no solution within bounds, the solution found "
            f"(residual {resid:.3e}) has {', '.join(out_of_bounds)} outside TrimBounds; {tried}")
    return resid, xdot
