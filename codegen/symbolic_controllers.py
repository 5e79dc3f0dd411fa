"""The run-time controllers as CasADi SX functions ``(xc, y, z_cmd, sched) -> (xc_dot, u)``.

An independent symbolic formulation of the controllers of ``vfa.controller.runtime`` (the
NumPy reference), written from the thesis equations, gain-scheduled in the measured
dihedral ``sched = eta`` (rad) with the design matrices interpolated linearly between the
grid points of the gain tables (:mod:`vfa.codegen.interp`), clamped outside.

Signal conventions (those of ``vfa.controller.runtime.interface``): ``y = [y_p; z]`` are
the physical measurements (VFA: ``q``, ``eta``, ``A_z`` deviations), ``z_cmd`` the commands of
the tracked outputs; the integral errors ``w_z = int (z - z_cmd) dt`` are controller states
and the thesis' augmented measurement ``y_th = C x = [y_p; w_z]`` is rebuilt from them.

Baseline (4.7)-(4.8) (observer-based LQR, observer = CRM)::

    w_z_dot = z - z_cmd
    u_bl    = -K x_m
    x_m_dot = A x_m + B u_bl + B_z z_cmd + L (y_th - C x_m)
    u       = u_bl

Examples
--------
>>> import numpy as np
>>> n, m = 3, 1
>>> tabs = {k: np.stack([v, v]) for k, v in dict(A=-np.eye(n), B=np.ones((n, m)),
...         Bz=np.zeros((n, 1)), C=np.eye(2, n), K=np.ones((m, n)), L=np.ones((n, 2))).items()}
>>> ctrl = baseline(GainTables(np.array([0.1, 0.2]), tabs), n_yp=1)
>>> ctrl.n_xc, ctrl.rhs.name_in()
(4, ['xc', 'y', 'zcmd', 'sched'])
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from vfa.controller.runtime.base import parameter_rate as _parameter_rate
from vfa.controller.runtime.base import sign_matrix

from . import toolchain
from .interp import hat_weights, interpolate_table


@dataclass(frozen=True, eq=False)
class GainTables:
    """Design matrices on a grid of the scheduling variable.

    Attributes
    ----------
    grid : ndarray (N,)
        Strictly increasing scheduling-variable values (rad).
    tables : dict
        Name -> array of shape ``(N, ...)`` (first axis = grid point).
    """

    grid: np.ndarray
    tables: Mapping[str, np.ndarray]

    def content_hash(self) -> str:
        """sha256 of the canonical JSON of grid and tables."""
        return toolchain.content_hash({
            "grid": np.asarray(self.grid, dtype=float).tolist(),
            "tables": {k: np.asarray(v, dtype=float).tolist() for k, v in self.tables.items()},
        })

    def at(self, sched: ca.SX) -> dict[str, ca.SX]:
        """All design matrices at the (symbolic) scheduling variable."""
        w = hat_weights(sched, self.grid)
        return {k: interpolate_table(w, v) for k, v in self.tables.items()}


@dataclass(frozen=True, eq=False)
class SymbolicController:
    """A controller ready for code generation (see the module docstring)."""

    kind: str
    rhs: ca.Function
    xc0: np.ndarray
    layout: dict[str, slice]
    y_names: tuple[str, ...]
    z_names: tuple[str, ...]
    u_names: tuple[str, ...]
    feedthrough: bool
    tables_hash: str = ""
    options: dict = field(default_factory=dict)

    @property
    def n_xc(self) -> int:
        """Controller state dimension."""
        return int(self.rhs.size1_in(0))


#: Matrices of ``vfa.controller.runtime.gains.LawMatrices`` carried into the tables.
LAW_ARRAYS: tuple[str, ...] = ("A", "B", "C", "Bz", "K", "L", "S", "Rinv")


def gain_tables(gains) -> GainTables:
    """Tables of a run-time gain object (``FixedMatrices`` or ``ScheduledMatrices``).

    Every matrix of :data:`LAW_ARRAYS` present in the design points and the zero-adding
    filter coefficients ``coeffs`` (as a row vector) are stacked along the grid axis.
    """
    if getattr(gains, "scheduled", False):
        grid = np.asarray(gains.breakpoints, dtype=float)
        points = list(gains.points)
    else:
        grid = np.zeros(1)
        points = [gains.reference]
    tables: dict[str, np.ndarray] = {}
    for k in LAW_ARRAYS:
        vals = [getattr(pt, k) for pt in points]
        if all(v is not None for v in vals):
            tables[k] = np.stack([np.asarray(v, dtype=float) for v in vals])
    if points[0].coeffs:
        tables["coeffs"] = np.stack([np.asarray(pt.coeffs, dtype=float)[None, :]
                                     for pt in points])
    return GainTables(grid=grid, tables=tables)


def from_runtime(controller) -> SymbolicController:
    """The symbolic counterpart of a ``vfa.controller.runtime`` controller instance.

    Uses the instance's gain schedule (``gains``), configuration (``cfg``) and names; the
    equations are this module's own formulation of the same thesis laws.
    """
    kind = str(getattr(controller, "name", "")).split("+")[0]
    builders = {"baseline": _baseline_from_runtime, "rd1": _rd1_from_runtime,
                "rd2": _rd2_from_runtime, "rd3": _rd3_from_runtime}
    if kind not in builders:
        raise ValueError(f"no compiled formulation for controller kind {kind!r} "
                         f"(available: {sorted(builders)})")
    sym = builders[kind](controller)
    theirs = {k: (v.start, v.stop) for k, v in controller.layout.items()}
    mine = {k: (v.start, v.stop) for k, v in sym.layout.items()}
    if theirs != mine:
        raise ValueError(f"compiled {kind} state layout {mine} differs from the reference "
                         f"controller's {theirs}")
    return sym


def _names(controller) -> dict:
    return {"y_names": tuple(controller.y_names), "z_names": tuple(controller.z_names),
            "u_names": tuple(controller.u_names)}


def _baseline_from_runtime(controller) -> SymbolicController:
    ref = controller.gains.reference
    return baseline(gain_tables(controller.gains), n_yp=ref.p - ref.d, **_names(controller))


def _initial_part(controller, name: str) -> np.ndarray:
    """Initial value of a state component, read from the instance's initial state."""
    return np.asarray(controller.unpack(controller.initial_state())[name], dtype=float)


def _rd1_from_runtime(controller) -> SymbolicController:
    ref = controller.gains.reference
    return rd1(gain_tables(controller.gains), ref.n_p, controller.config, _names(controller),
               Theta0=_initial_part(controller, "Theta"),
               Lambda0=_initial_part(controller, "Lambda"))


def _rd2_from_runtime(controller) -> SymbolicController:
    return rd2(gain_tables(controller.gains), controller.config, _names(controller),
               Omega0=_initial_part(controller, "Omega"), psi0=_initial_part(controller, "psi"))


def _rd3_from_runtime(controller) -> SymbolicController:
    ref = controller.gains.reference
    return rd3(gain_tables(controller.gains), ref.n_p, controller.config, _names(controller),
               mu_xi=controller.mu_xi, mu_nu=controller.mu_nu,
               xc0=np.asarray(controller.initial_state(), dtype=float))


def _slices(blocks: list[tuple[str, int]]) -> dict[str, slice]:
    out, pos = {}, 0
    for name, k in blocks:
        out[name] = slice(pos, pos + k)
        pos += k
    return out


def baseline(gains: GainTables, n_yp: int, y_names=("q", "eta", "Az"), z_names=("eta", "Az"),
             u_names=("u_e", "u_a")) -> SymbolicController:
    """Gain-scheduled baseline observer-based controller (4.7)-(4.8).

    Parameters
    ----------
    gains : GainTables
        Tables ``A, B, Bz, C, K, L`` of the augmented design plant (4.4)/(5.3)/(6.46).
    n_yp : int
        Number of strictly proper measurements ``y_p`` at the front of ``y``.
    """
    t0 = {k: np.asarray(v)[0] for k, v in gains.tables.items()}
    n, m = t0["B"].shape
    d = t0["Bz"].shape[1]
    p_y = n_yp + d
    lay = _slices([("w_z", d), ("x_m", n)])
    xc = ca.SX.sym("xc", d + n)
    y = ca.SX.sym("y", p_y)
    zc = ca.SX.sym("zcmd", d)
    s = ca.SX.sym("sched", 1)
    g = gains.at(s)
    w_z, x_m = xc[lay["w_z"]], xc[lay["x_m"]]
    y_th = ca.vertcat(y[:n_yp], w_z)
    u_bl = -ca.mtimes(g["K"], x_m)
    xm_dot = (ca.mtimes(g["A"], x_m) + ca.mtimes(g["B"], u_bl) + ca.mtimes(g["Bz"], zc)
              + ca.mtimes(g["L"], y_th - ca.mtimes(g["C"], x_m)))
    xc_dot = ca.vertcat(y[n_yp:] - zc, xm_dot)
    rhs = ca.Function("baseline_rhs", [xc, y, zc, s], [xc_dot, u_bl],
                      ["xc", "y", "zcmd", "sched"], ["xc_dot", "u"])
    return SymbolicController(kind="baseline", rhs=rhs, xc0=np.zeros(d + n), layout=lay,
                              y_names=tuple(y_names), z_names=tuple(z_names),
                              u_names=tuple(u_names), feedthrough=False,
                              tables_hash=gains.content_hash())


# ------------------------------------------------------------------ adaptive-law helpers
def _sym_matrix(v: ca.SX, rows: int, cols: int) -> ca.SX:
    """Row-major view of a state block as a ``rows x cols`` matrix."""
    return ca.reshape(v, cols, rows).T


def _flat(M: ca.SX) -> ca.SX:
    """Row-major flattening (inverse of :func:`_sym_matrix`)."""
    return ca.reshape(M.T, M.numel(), 1)


def projection_columns(theta: ca.SX, Y: ca.SX, bound: float, eps: float,
                       gamma: float) -> ca.SX:
    """Column-wise projection operator (4.56), ``Gamma = gamma I``.

    For each column ``th`` with update direction ``y``: ``f = ((1+eps)|th|^2 - b^2)/(eps b^2)``,
    ``grad f = 2 (1+eps) th / (eps b^2)``; the rate is ``gamma y`` minus its component along
    ``grad f`` scaled by ``f`` when ``f > 0`` and ``grad f . gamma y > 0``.
    """
    cols = []
    c_f = (1.0 + eps) / (eps * bound**2)
    c_g = 2.0 * (1.0 + eps) / (eps * bound**2)
    for j in range(theta.shape[1]):
        th, y = theta[:, j], Y[:, j]
        gy = gamma * y
        f = c_f * ca.dot(th, th) - 1.0 / eps
        g = c_g * th
        g_gy = ca.dot(g, gy)
        g_gg = gamma * ca.dot(g, g)
        safe = ca.if_else(g_gg > 0, g_gg, 1.0)
        active = ca.logic_and(f > 0, g_gy > 0)
        cols.append(ca.if_else(active, gy - gamma * g * (g_gy / safe) * f, gy))
    return ca.horzcat(*cols)


def parameter_rate(name: str, theta: ca.SX, direction: ca.SX, gamma: float, cfg) -> ca.SX:
    """The run-time rule (``vfa.controller.runtime.base.parameter_rate``: adaptation off,
    sigma-modification (6.92), projection (4.56)) on CasADi expressions."""
    return _parameter_rate(name, theta, direction, gamma, cfg,
                           zeros=lambda t: ca.SX.zeros(*t.shape), project=projection_columns)


def config_options(cfg) -> dict:
    """JSON-ready form of a run-time configuration (part of the build cache key)."""
    import dataclasses

    out = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        out[f.name] = dict(v) if hasattr(v, "items") else v
    return out


class _Sym:
    """Symbols and interpolated matrices of one controller evaluation."""

    def __init__(self, gains: GainTables, blocks: list[tuple[str, tuple[int, ...]]],
                 p: int, d: int):
        sizes = [(k, int(np.prod(s))) for k, s in blocks]
        self.lay = _slices(sizes)
        self.shapes = dict(blocks)
        self.n_xc = sum(k for _, k in sizes)
        self.xc = ca.SX.sym("xc", self.n_xc)
        self.y = ca.SX.sym("y", p)
        self.zc = ca.SX.sym("zcmd", d)
        self.s = ca.SX.sym("sched", 1)
        self.M = gains.at(self.s)

    def part(self, name: str) -> ca.SX:
        v = self.xc[self.lay[name]]
        shp = self.shapes[name]
        return _sym_matrix(v, *shp) if len(shp) == 2 else v

    def function(self, name: str, rates: dict[str, ca.SX], u: ca.SX) -> ca.Function:
        parts = []
        for k in self.lay:
            r = rates[k]
            parts.append(_flat(r) if len(self.shapes[k]) == 2 else r)
        return ca.Function(name, [self.xc, self.y, self.zc, self.s], [ca.vertcat(*parts), u],
                           ["xc", "y", "zcmd", "sched"], ["xc_dot", "u"])


def _dims(gains: GainTables) -> tuple[int, int, int, int]:
    B = np.asarray(gains.tables["B"])[0]
    C = np.asarray(gains.tables["C"])[0]
    Bz = np.asarray(gains.tables["Bz"])[0]
    return B.shape[0], B.shape[1], C.shape[0], Bz.shape[1]


def rd1(gains: GainTables, n_p: int, cfg, names: dict, Theta0=None,
        Lambda0=None) -> SymbolicController:
    """Relative-degree-one adaptive controller (4.6)-(4.11), projection (4.56)::

        u_bl = -K x_m,  u = Lambda^T u_bl - Theta^T Phi(x_mp)             (4.6), (4.7), (4.9)
        x_m_dot = A x_m + B u_bl + B_z z_cmd + L_rho e_y,  e_y = y_th - C x_m      (4.8)
        Theta_dot = Gamma_theta Phi e_y^T S_1^T sign(Lambda*)                       (4.11)
        Lambda_dot = -Gamma_lambda u_bl e_y^T S_1^T sign(Lambda*)
    """
    n, m, p, d = _dims(gains)
    n_phi = n_p if cfg.regressor == "x_p" else n
    S = _Sym(gains, [("w_z", (d,)), ("x_m", (n,)), ("Theta", (n_phi, m)),
                     ("Lambda", (m, m))], p, d)
    M = S.M
    x_m, w_z, Th, Lam = S.part("x_m"), S.part("w_z"), S.part("Theta"), S.part("Lambda")
    n_yp = p - d
    u_bl = -ca.mtimes(M["K"], x_m)
    phi = x_m[:n_phi]
    u = ca.mtimes(Lam.T, u_bl) - ca.mtimes(Th.T, phi)
    e_y = ca.vertcat(S.y[:n_yp], w_z) - ca.mtimes(M["C"], x_m)
    dx = (ca.mtimes(M["A"], x_m) + ca.mtimes(M["B"], u_bl) + ca.mtimes(M["Bz"], S.zc)
          + ca.mtimes(M["L"], e_y))
    v = ca.mtimes(M["S"][:m, :], e_y)
    sgn = sign_matrix(cfg, m)
    dir_th = ca.mtimes(ca.mtimes(phi, v.T), sgn)
    dir_lam = -ca.mtimes(ca.mtimes(u_bl, v.T), sgn)
    rates = {"w_z": S.y[n_yp:] - S.zc, "x_m": dx,
             "Theta": parameter_rate("Theta", Th, dir_th, cfg.gamma_theta, cfg),
             "Lambda": parameter_rate("Lambda", Lam, dir_lam, cfg.gamma_lambda, cfg)}
    th0 = np.zeros((n_phi, m)) if Theta0 is None else np.asarray(Theta0, dtype=float)
    la0 = np.eye(m) if Lambda0 is None else np.asarray(Lambda0, dtype=float)
    xc0 = np.zeros(S.n_xc)
    xc0[S.lay["Theta"]] = th0.ravel()
    xc0[S.lay["Lambda"]] = la0.ravel()
    return SymbolicController(kind="rd1", rhs=S.function("rd1_rhs", rates, u), xc0=xc0,
                              layout=S.lay, feedthrough=False,
                              tables_hash=gains.content_hash(), options=config_options(cfg),
                              **names)


def rd2(gains: GainTables, cfg, names: dict, Omega0=None, psi0=None) -> SymbolicController:
    """Relative-degree-two adaptive controller (5.5)-(5.11), (5.25).

    With ``pi(s) = a1 s + a0`` realised by first-order filter states (``a1 chi_dot + a0 chi
    = w``) and the product rule with the known parameter rates (no differentiation of
    measured signals)::

        e_y = y_th - C x_m,  e_sy = R^-1 S e_y,  u_bl = -K x_m                  (5.6), (5.10)
        u_bar = chi_u,  x_bar = a1 chi_x,  e_bar = a1 chi_e                              (5.11)
        xi = [u_bar; -x_m; -x_bar]                                                        (5.8)
        Omega_dot = -Gamma xi e_y^T S_2^T,  psi_dot = Gamma e_bar e_y^T S_2^T             (5.25)
        x_m_dot = A x_m + B_2 (u_bl + pi(s)[psi^T e_bar]) + B_z z_cmd + L e_y             (5.9)
        u = pi(s)[Omega^T xi] = a1 (Omega_dot^T xi + Omega^T xi_dot) + a0 Omega^T xi     (5.7)
    """
    n, m, p, d = _dims(gains)
    n_xi = m + 2 * n
    S = _Sym(gains, [("w_z", (d,)), ("x_m", (n,)), ("chi_u", (m,)), ("chi_x", (n,)),
                     ("chi_e", (p,)), ("Omega", (n_xi, m)), ("psi", (p, m))], p, d)
    M = S.M
    a1, a0 = M["coeffs"][0, 0], M["coeffs"][0, 1]
    x_m, w_z = S.part("x_m"), S.part("w_z")
    chi_u, chi_x, chi_e = S.part("chi_u"), S.part("chi_x"), S.part("chi_e")
    Om, psi = S.part("Omega"), S.part("psi")
    n_yp = p - d
    e_y = ca.vertcat(S.y[:n_yp], w_z) - ca.mtimes(M["C"], x_m)
    e_sy = ca.mtimes(M["Rinv"], ca.mtimes(M["S"], e_y))
    u_bl = -ca.mtimes(M["K"], x_m)

    def filt(chi, w):
        return (w - a0 * chi) / a1

    d_chi_u, d_chi_x, d_chi_e = filt(chi_u, u_bl), filt(chi_x, x_m), filt(chi_e, e_sy)
    e_bar = a1 * chi_e
    xi = ca.vertcat(chi_u, -x_m, -a1 * chi_x)
    v = ca.mtimes(M["S"][:m, :], e_y)
    d_Om = parameter_rate("Omega", Om, -ca.mtimes(xi, v.T), cfg.gamma_omega, cfg)
    d_psi = parameter_rate("psi", psi, ca.mtimes(e_bar, v.T), cfg.gamma_psi, cfg)
    pi_psi_e = (a1 * (ca.mtimes(d_psi.T, e_bar) + ca.mtimes(psi.T, a1 * d_chi_e))
                + a0 * ca.mtimes(psi.T, e_bar))
    d_x_m = (ca.mtimes(M["A"], x_m) + ca.mtimes(M["B"], u_bl + pi_psi_e)
             + ca.mtimes(M["Bz"], S.zc) + ca.mtimes(M["L"], e_y))
    d_xi = ca.vertcat(d_chi_u, -d_x_m, -a1 * d_chi_x)
    u = a1 * (ca.mtimes(d_Om.T, xi) + ca.mtimes(Om.T, d_xi)) + a0 * ca.mtimes(Om.T, xi)
    rates = {"w_z": S.y[n_yp:] - S.zc, "x_m": d_x_m, "chi_u": d_chi_u, "chi_x": d_chi_x,
             "chi_e": d_chi_e, "Omega": d_Om, "psi": d_psi}
    om0 = (np.vstack([np.eye(m), np.zeros((2 * n, m))]) if Omega0 is None
           else np.asarray(Omega0, dtype=float))
    ps0 = np.zeros((p, m)) if psi0 is None else np.asarray(psi0, dtype=float)
    xc0 = np.zeros(S.n_xc)
    xc0[S.lay["Omega"]] = om0.ravel()
    xc0[S.lay["psi"]] = ps0.ravel()
    return SymbolicController(kind="rd2", rhs=S.function("rd2_rhs", rates, u), xc0=xc0,
                              layout=S.lay, feedthrough=True,
                              tables_hash=gains.content_hash(), options=config_options(cfg),
                              **names)


def _row(M: ca.SX, i: int) -> ca.SX:
    """Row ``i`` of a matrix as a column vector."""
    return M[i, :].T


def rd3(gains: GainTables, n_p: int, cfg, names: dict, mu_xi: float, mu_nu: float,
        xc0: np.ndarray | None = None) -> SymbolicController:
    """Relative-degree-three adaptive controller (6.50)-(6.66), tuners (6.80)-(6.86), (6.92).

    Same law and the same documented readings of the thesis as the NumPy reference
    (``vfa.controller.runtime.rd3``, choices 1-10 of its docstring): zero-adding filters
    ``pi(s) chi = w`` with ``pi(s) = a2 s^2 + a1 s + a0`` realised by second-order states
    ``[chi; chi_dot]``, every ``pi(s)[P^T w]`` expanded by the product rule with the tuner
    outputs and their exact derivatives, ``e_sy = [I_m 0] R^-1 S e_y``, ``Psi_1`` stored on
    its ``n_p`` support rows, ``Psi_1^T`` acting on ``x_mp - e_y0`` with the exact accessible
    part ``A_p dx_m`` of the second derivative::

        u   = pi[Lambda^T u_bar] - pi[Psi2^T x_bar1] - pi[Psi3^T x_bar2] - U_Psi1      (6.63)
        x_m_dot = A x_m + B3 u_bl + Bz z_cmd + L e_y + F_L + F_xm                     (6.52)
        Omega'_dot = -Gamma xi e_y^T S3^T sign,  Phi'_dot = -Gamma v e_y^T S3^T          (6.86)
        X_dot = (A_h X + b_h theta') g,  g = 1 + mu |w|^2                          (6.80)-(6.83)
    """
    n, m, p, d = _dims(gains)
    n_xi, n_v = m + n_p + 2 * n, 3 * m
    S = _Sym(gains, [
        ("w_z", (d,)), ("x_m", (n,)),
        ("chi_u", (2, m)), ("chi_x", (2, n)), ("chi_e", (2, m)), ("chi_e12", (2, m)),
        ("e_y0", (n_p,)), ("chi_w", (2, m)), ("chi_w12", (2, m)),
        ("Omega_p", (n_xi, m)), ("X1_Omega", (n_xi, m)), ("X2_Omega", (n_xi, m)),
        ("Phi_p", (n_v, m)), ("X1_Phi", (n_v, m)), ("X2_Phi", (n_v, m)),
    ], p, d)
    M = S.M
    a2, a1, a0 = (M["coeffs"][0, j] for j in range(3))
    A, B3, C, L = M["A"], M["B"], M["C"], M["L"]
    B32 = ca.mtimes(A, B3) * a2 + B3 * a1                                   # (6.60)
    Lp = L[:n_p, :]
    n_yp = p - d

    # second-order filter pi(s) chi = w on a (2, k) block: rows chi, chi_dot
    def fl(name):
        X = S.part(name)
        return _row(X, 0), _row(X, 1)

    def chi_dd(c, w):
        return (w - a1 * c[1] - a0 * c[0]) / a2

    def f_rhs(c, w):
        return ca.vertcat(c[1].T, chi_dd(c, w).T)

    def out1(c):
        return a2 * c[1] + a1 * c[0]

    def out2(c):
        return a2 * c[0]

    def out2_d1(c):
        return a2 * c[1]

    # high-order tuner, g = 1 + mu |x|^2
    def gain(mu, x):
        return 1.0 + mu * ca.dot(x, x) if mu else ca.SX(1.0)

    def gain_rate(mu, x, xd):
        return 2.0 * mu * ca.dot(x, xd) if mu else ca.SX(0.0)

    def inner(X1, X2, target):
        return (-a0 * X1 - a1 * X2 + a0 * target) / a2

    def pi_prod(P, dP, ddP, w, dw, ddw):
        return (a2 * (ca.mtimes(ddP.T, w) + 2.0 * ca.mtimes(dP.T, dw) + ca.mtimes(P.T, ddw))
                + a1 * (ca.mtimes(dP.T, w) + ca.mtimes(P.T, dw)) + a0 * ca.mtimes(P.T, w))

    def f32(w, dw):
        return ca.mtimes(B32, dw) + a0 * ca.mtimes(B3, w)

    def f33(P, dP, ddP, w, dw, ddw):
        return ca.mtimes(B3, pi_prod(P, dP, ddP, w, dw, ddw))

    om_rows = {"Lambda": (0, m), "Psi1": (m, m + n_p), "Psi2": (m + n_p, m + n_p + n),
               "Psi3": (m + n_p + n, n_xi)}
    ph_rows = {"psi1": (0, m), "psi2": (m, 2 * m), "LphT": (2 * m, 3 * m)}

    def blk(Mx, rows, key):
        a, b = rows[key]
        return Mx[a:b, :]

    x_m, w_z = S.part("x_m"), S.part("w_z")
    e_y = ca.vertcat(S.y[:n_yp], w_z) - ca.mtimes(C, x_m)                  # (6.61)
    e_sy = ca.mtimes(M["Rinv"], ca.mtimes(M["S"], e_y))[:m]
    u_bl = -ca.mtimes(M["K"], x_m)                                          # (6.51)
    x_mp = x_m[:n_p]
    e_y0 = S.part("e_y0")
    cu, cx, ce, ce12, cw, cw12 = (fl(k) for k in ("chi_u", "chi_x", "chi_e", "chi_e12",
                                                   "chi_w", "chi_w12"))
    ub = (cu[0], cu[1], chi_dd(cu, u_bl))                                   # (6.66)
    xb1_0, xb1_1 = out1(cx), x_m - a0 * cx[0]
    xb2 = (out2(cx), out2_d1(cx), a2 * chi_dd(cx, x_m))
    xi = ca.vertcat(ub[0], -x_mp, -xb1_0, -xb2[0])                          # (6.79)
    g_xi = gain(mu_xi, xi)
    X1O, X2O, OmP = S.part("X1_Omega"), S.part("X2_Omega"), S.part("Omega_p")
    Om, dOm = X1O, g_xi * X2O
    de_y0 = ca.mtimes(Lp, e_y) - cfg.ey0_leak * e_y0                     # (6.62), choice 10
    omega = (ca.mtimes(blk(dOm, om_rows, "Psi1").T, e_y0)
             + ca.mtimes(blk(Om, om_rows, "Psi1").T, de_y0))                # (6.62)
    e1 = (out1(ce), e_sy - a0 * ce[0])
    e2 = (out2(ce), out2_d1(ce), a2 * chi_dd(ce, e_sy))
    e12_01 = (out2(ce12), out2_d1(ce12))
    w1 = (out1(cw), omega - a0 * cw[0])
    w12_01 = (out2(cw12), out2_d1(cw12))
    v = ca.vertcat(-(e1[0] + e12_01[0] + w12_01[0]), -e2[0], -w1[0])      # (6.79)
    v_d = ca.vertcat(-(e1[1] + e12_01[1] + w12_01[1]), -e2[1], -w1[1])
    g_v = gain(mu_nu, v)
    X1P, X2P, PhP = S.part("X1_Phi"), S.part("X2_Phi"), S.part("Phi_p")
    Ph, dPh = X1P, g_v * X2P
    ddPh = gain_rate(mu_nu, v, v_d) * X2P + g_v * g_v * inner(X1P, X2P, PhP)
    psi1 = tuple(blk(P, ph_rows, "psi1") for P in (Ph, dPh, ddPh))
    psi2 = tuple(blk(P, ph_rows, "psi2") for P in (Ph, dPh, ddPh))
    LphT = tuple(blk(P, ph_rows, "LphT") for P in (Ph, dPh))
    s1 = ca.mtimes(psi1[0].T, e1[0])
    s1_d = ca.mtimes(psi1[1].T, e1[0]) + ca.mtimes(psi1[0].T, e1[1])
    e12 = (*e12_01, a2 * chi_dd(ce12, s1_d))
    s2 = ca.mtimes(LphT[0].T, w1[0])
    s2_d = ca.mtimes(LphT[1].T, w1[0]) + ca.mtimes(LphT[0].T, w1[1])
    w12 = (*w12_01, a2 * chi_dd(cw12, s2_d))
    F_L = f32(s1, s1_d) + f33(*psi1, *e12) + f33(*psi2, *e2)              # (6.57)
    F_xm = f32(s2, s2_d) + f33(*psi1, *w12)                                # (6.58)
    d_x_m = (ca.mtimes(A, x_m) + ca.mtimes(B3, u_bl) + ca.mtimes(M["Bz"], S.zc)
             + ca.mtimes(L, e_y) + F_L + F_xm)                              # (6.52)
    xi_d = ca.vertcat(ub[1], -d_x_m[:n_p], -xb1_1, -xb2[1])
    ddOm = gain_rate(mu_xi, xi, xi_d) * X2O + g_xi * g_xi * inner(X1O, X2O, OmP)
    xb1 = (xb1_0, xb1_1, d_x_m - a0 * cx[1])

    def ob(key):
        return tuple(blk(P, om_rows, key) for P in (Om, dOm, ddOm))

    r0 = x_mp - e_y0
    r1 = d_x_m[:n_p] - de_y0
    r2 = ca.mtimes(A[:n_p, :], d_x_m) + cfg.ey0_leak * de_y0              # choices 3, 10
    P1, dP1, ddP1 = ob("Psi1")
    U_psi1 = (a2 * (ca.mtimes(ddP1.T, r0) + 2.0 * ca.mtimes(dP1.T, r1) + ca.mtimes(P1.T, r2))
              + a1 * (ca.mtimes(dP1.T, r0) + ca.mtimes(P1.T, r1)) + a0 * ca.mtimes(P1.T, x_mp))
    u = pi_prod(*ob("Lambda"), *ub) - pi_prod(*ob("Psi2"), *xb1) - pi_prod(*ob("Psi3"), *xb2) \
        - U_psi1                                                            # (6.63)
    vS = ca.mtimes(M["S"][:m, :], e_y)
    sgn = sign_matrix(cfg, m)
    d_OmP = parameter_rate("Omega", OmP, -ca.mtimes(ca.mtimes(xi, vS.T), sgn),
                           cfg.gamma_omega, cfg)                            # (6.86)
    if cfg.known_wz_zero:  # choice 9: the Psi2/Psi3 rows on w_z (last d states of x_m) held
        keep = np.ones((n_xi, m))
        keep[np.r_[m + n_p + n - d: m + n_p + n, m + n_p + 2 * n - d: n_xi]] = 0.0
        d_OmP = d_OmP * ca.DM(keep)
    d_PhP = parameter_rate("Phi", PhP, -ca.mtimes(v, vS.T), cfg.gamma_phi, cfg)
    rates = {
        "w_z": S.y[n_yp:] - S.zc, "x_m": d_x_m,
        "chi_u": f_rhs(cu, u_bl), "chi_x": f_rhs(cx, x_m), "chi_e": f_rhs(ce, e_sy),
        "chi_e12": f_rhs(ce12, s1_d), "e_y0": de_y0, "chi_w": f_rhs(cw, omega),
        "chi_w12": f_rhs(cw12, s2_d),
        "Omega_p": d_OmP, "X1_Omega": g_xi * X2O, "X2_Omega": g_xi * inner(X1O, X2O, OmP),
        "Phi_p": d_PhP, "X1_Phi": g_v * X2P, "X2_Phi": g_v * inner(X1P, X2P, PhP),
    }
    if xc0 is None:
        xc0 = np.zeros(S.n_xc)
        om0 = np.vstack([np.eye(m), np.zeros((n_xi - m, m))]).ravel()
        ph0 = np.vstack([np.zeros((2 * m, m)), np.eye(m)]).ravel()
        for k, val in (("Omega_p", om0), ("X1_Omega", om0), ("Phi_p", ph0), ("X1_Phi", ph0)):
            xc0[S.lay[k]] = val
    opts = {**config_options(cfg), "mu_xi": float(mu_xi), "mu_nu": float(mu_nu)}
    return SymbolicController(kind="rd3", rhs=S.function("rd3_rhs", rates, u),
                              xc0=np.asarray(xc0, dtype=float), layout=S.lay,
                              feedthrough=True, tables_hash=gains.content_hash(),
                              options=opts, **names)
