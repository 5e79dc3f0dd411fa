"""OBLTR comparison design (Lavretsky-Wise, Ref. [18] ch. 14; thesis (4.35)-(4.39)).

.. math::

    Q_v = Q_{v0} + \\frac{v+1}{v} \\bar B \\bar B^T,\\quad R_v = \\frac{v}{v+1} R_{v0}
    \\quad (4.35)

    P_v \\bar A^T + \\bar A P_v - P_v C^T R_v^{-1} C P_v + Q_v = 0 \\quad (4.36),
    \\qquad L_v = P_v C^T R_v^{-1} \\quad (4.37)

    W = U_w V_w,\\; U_w \\Lambda_w V_w = svd(\\bar B^T C^T R_{v0}^{1/2}) \\quad (4.39),
    \\qquad W R_{v0}^{-1/2} = [W_1, W_2] \\quad (4.38)

``Abar = A + shift I``; the thesis' example (4.52) uses ``shift = 0`` (default), the
text's (4.19) would use ``mu*``. ``W_1`` is the first ``m`` rows of ``W`` itself: that
is what (4.53) prints; (4.38) as printed, ``W R_v0^-1/2 = [W_1, W_2]``, would give
``W_1 / 100`` for ``R_v0 = 1e4 I`` (a positive scale only: the SPR direction is the same).

Certificate: the closed form has none (only ``P_v -> P_0`` as ``v -> 0``, (4.40));
:func:`kyp_certificate_search` looks for ``P = Cw^T (Cw Bbar)^-1 Cw + N^T W_p N`` with
``W_p > 0`` making the Lyapunov inequality hold (the feasibility part of (4.54); no SDP
solver is used). :func:`min_trace_P0` solves (4.54) itself (log-barrier) and reproduces (4.55).

Examples
--------
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
>>> d = design_obltr(thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10, v=6e-4, Qv0=1,
...                  Rv0=1e4)
>>> d.W1.round(4).tolist()  # (4.53)
[[0.2437, -0.9698]]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from vfa.controller.design.assumptions import check_rd1_assumptions
from vfa.controller.design.certificates import SPRCertificate, check_spr
from vfa.controller.design.lqr import LQRDesign, design_lqr, weight_matrix
from vfa.controller.design.options import reject_unused
from vfa.controller.design.spr_blocks import null_pair
from vfa.controller.design.squaring_up import (
    SquaredInputs,
    SquaringUp,
    square_up,
    squaring_up_from_dict,
)
from vfa.controller.errors import DesignError
from vfa.controller.plants.plant import Plant, to_jsonable
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = ["OBLTRDesign", "design_obltr", "obltr_gain", "kyp_certificate_search", "min_trace_P0"]


def obltr_gain(Abar, Bbar, C, v: float, Qv0: Any = 1.0, Rv0: Any = 1.0):
    """(4.35)-(4.39): returns ``L_v, P_v, W, W R_v0^-1/2``."""
    if not v > 0:
        raise DesignError(f"OBLTR needs v > 0 (4.35), got v = {v}")
    n = Abar.shape[0]
    p = C.shape[0]
    Q0 = weight_matrix(Qv0, n, "Qv0")
    R0 = weight_matrix(Rv0, p, "Rv0")
    Qv = Q0 + (v + 1) / v * Bbar @ Bbar.T
    Rv = v / (v + 1) * R0
    try:
        Pv = sla.solve_continuous_are(Abar.T, C.T, Qv, Rv)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"OBLTR Riccati equation (4.36) has no stabilising solution: {exc}") \
            from None
    Pv = 0.5 * (Pv + Pv.T)
    Lv = Pv @ C.T @ np.linalg.inv(Rv)
    R0h = sla.sqrtm(R0).real
    U, _, Vt = np.linalg.svd(Bbar.T @ C.T @ R0h)
    W = U @ Vt
    WR = W @ np.linalg.inv(R0h)
    return Lv, Pv, W, WR


def kyp_certificate_search(A, L, C, Bbar, S, *, B=None, Theta=None, Lambda=None,
                           maxiter: int = 400, max_refine_dim: int = 8
                           ) -> tuple[np.ndarray, SPRCertificate]:
    """Search ``P = Cs^T (Cs Bbar)^-1 Cs + N^T W_p N`` (``Cs = S C``; ``Cs Bbar`` must be
    symmetric positive definite) making ``(A_e - LC)^T P + P (A_e - LC) < 0``.

    Every such ``P`` satisfies ``P Bbar = Cs^T`` (Lemma 3.5). Step 1 (any size): with
    ``Z = N (A_e - LC) M`` Hurwitz, ``W_1`` solving ``Z^T W_1 + W_1 Z = -I`` and a 1-D
    search over ``W_p = c W_1``. Step 2 (only when step 1 fails and ``n - p <=
    max_refine_dim``): minimise a smooth max-eigenvalue over ``W_p = G G^T``.
    Returns the best ``P`` and its certificate (check ``cert.certified``).
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    Cs = S @ C
    M, N = null_pair(Bbar, Cs)
    k = N.shape[0]
    P0 = Cs.T @ np.linalg.solve(Cs @ Bbar, Cs)
    P0 = 0.5 * (P0 + P0.T)
    Ae = A.copy()
    if Theta is not None:
        lam = np.eye(B.shape[1]) if Lambda is None else np.atleast_2d(Lambda)
        Ae = Ae + B @ lam @ np.asarray(Theta).reshape(n, -1).T
    Acl = Ae - L @ C

    def lmax_rel(P):
        Ly = Acl.T @ P + P @ Acl
        return float(np.max(np.linalg.eigvalsh(0.5 * (Ly + Ly.T)))) / max(
            np.linalg.norm(P, 2), 1e-300)

    def cert_of(P):
        return check_spr(A, L, C, Bbar, S, P, B=B, Theta=Theta, Lambda=Lambda)

    best_P, best_v = P0 + N.T @ N, np.inf
    Z = N @ Acl @ M
    if k and np.all(np.linalg.eigvals(Z).real < 0):
        W1 = sla.solve_continuous_lyapunov(Z.T, -np.eye(k))
        W1 = 0.5 * (W1 + W1.T)
        for c in np.logspace(-6, 8, 57):
            P = P0 + c * N.T @ W1 @ N
            v = lmax_rel(P)
            if v < best_v:
                best_P, best_v = P, v
        if best_v < 0:
            cert = cert_of(best_P)
            if cert.certified:
                return best_P, cert
    if k == 0 or k > max_refine_dim:
        return best_P, cert_of(best_P)
    iu = np.tril_indices(k)

    def P_of(g):
        G = np.zeros((k, k))
        G[iu] = g
        return P0 + N.T @ (G @ G.T + 1e-9 * np.eye(k)) @ N

    def f(g):
        P = P_of(g)
        Ly = Acl.T @ P + P @ Acl
        w = np.linalg.eigvalsh(0.5 * (Ly + Ly.T))
        t = 50.0 / max(np.abs(w).max(), 1e-12)
        return float(w.max() + np.log(np.sum(np.exp(t * (w - w.max())))) / t) / max(
            np.linalg.norm(P, 2), 1e-12)

    from scipy.optimize import minimize  # 0.3 s to import: only where it is used

    best = None
    for scale in (1.0, 10.0, 100.0):
        g0 = (np.sqrt(scale) * np.eye(k))[iu]
        res = minimize(f, g0, method="Nelder-Mead" if k <= 2 else "BFGS",
                       options={"maxiter": maxiter})
        if best is None or res.fun < best.fun:
            best = res
    P = P_of(best.x)
    if lmax_rel(P) > best_v:
        P = best_P
    return P, cert_of(P)


@dataclass(frozen=True, eq=False)
class _TraceProblem:
    """The decision variable of (4.54): ``P = P_0 + N^T W_p N`` with
    ``P_0 = Cw^T (Cw Bbar)^-1 Cw`` (Lemma 3.5: every ``P`` with ``P Bbar = Cw^T``) and
    ``W_p = sum_ij x_ij E_ij`` over the symmetric basis ``E_ij`` (upper triangle ``iu``);
    the Lyapunov matrix ``(A - LC)^T P + P (A - LC) = lyap0 + sum_ij x_ij D_ij`` is affine
    in ``x``."""

    P0: np.ndarray
    N: np.ndarray
    iu: tuple[np.ndarray, np.ndarray]
    basis: list
    dlyap: list
    lyap0: np.ndarray

    @classmethod
    def build(cls, A, L, C, Bbar, S) -> _TraceProblem:
        """The pieces for ``Cw = S C`` and ``A - L C``."""
        A = np.asarray(A, dtype=float)
        Cs = S @ C
        _, N = null_pair(Bbar, Cs)
        k = N.shape[0]
        P0 = Cs.T @ np.linalg.solve(Cs @ Bbar, Cs)
        P0 = 0.5 * (P0 + P0.T)
        Acl = A - L @ C
        iu = np.triu_indices(k)
        basis = []
        for i, j in zip(*iu, strict=True):
            E = np.zeros((k, k))
            E[i, j] = E[j, i] = 1.0
            basis.append(E)
        dlyap = [Acl.T @ N.T @ E @ N + N.T @ E @ N @ Acl for E in basis]
        return cls(P0=P0, N=N, iu=iu, basis=basis, dlyap=dlyap, lyap0=Acl.T @ P0 + P0 @ Acl)

    @property
    def k(self) -> int:
        """Size of ``W_p`` (``n - p``)."""
        return self.N.shape[0]

    def W_of(self, x):
        """``W_p(x)``."""
        return sum(xi * E for xi, E in zip(x, self.basis, strict=True))

    def lyap(self, x):
        """The Lyapunov matrix at ``x``."""
        return self.lyap0 + sum(xi * D for xi, D in zip(x, self.dlyap, strict=True))

    def lmax(self, x) -> float:
        """Its largest eigenvalue (must be < 0)."""
        return float(np.max(np.linalg.eigvalsh(self.lyap(x))))

    def result(self, x):
        """``(P, lambda_max, Tr(W_p^T W_p))`` at ``x``."""
        W = self.W_of(x)
        return self.P0 + self.N.T @ W @ self.N, self.lmax(x), float(np.sum(W**2))


def _strictly_feasible_start(tp: _TraceProblem, starts: tuple[float, ...]) -> np.ndarray:
    """Step 1 of the (4.54) solver: SLSQP on ``Tr(W_p^2)`` subject to
    ``lambda_max(Lyap) <= -1e-3 max(1, ||lyap0||)`` and ``W_p >= 0`` from ``s0 I`` for each
    start; the best feasible result (or the best infeasible one)."""
    from scipy.optimize import minimize as _minimize  # 0.3 s to import: only where used

    W_of, lmax, k, iu = tp.W_of, tp.lmax, tp.k, tp.iu
    scale = max(1.0, float(np.linalg.norm(tp.lyap0, 2)))
    cons = [{"type": "ineq", "fun": lambda x: -lmax(x) - 1e-3 * scale},
            {"type": "ineq", "fun": lambda x: float(np.min(np.linalg.eigvalsh(W_of(x))))}]
    best = None
    for s0 in starts:
        r = _minimize(lambda x: float(np.sum(W_of(x) ** 2)), (s0 * np.eye(k))[iu],
                      constraints=cons, method="SLSQP", options={"maxiter": 500, "ftol": 1e-12})
        feasible = lmax(r.x) < 0 and np.min(np.linalg.eigvalsh(W_of(r.x))) > 0
        key = (not feasible, r.fun)
        if best is None or key < best[0]:
            best = (key, r.x)
    return np.array(best[1], dtype=float)


def _barrier_path(tp: _TraceProblem, x: np.ndarray) -> np.ndarray:
    """Step 2 of the (4.54) solver: damped Newton (exact gradient and Hessian) on
    ``Tr(W_p^2) - mu (log det(-Lyap) + log det W_p)`` along ``mu = 1e-2 Tr(W_p^2) ... 1e-12``
    from a strictly feasible ``x``."""
    basis, dlyap, lyap, W_of = tp.basis, tp.dlyap, tp.lyap, tp.W_of

    def phi(x, mu):
        M, W = -lyap(x), W_of(x)
        lm, lw = np.linalg.eigvalsh(M), np.linalg.eigvalsh(W)
        if lm.min() <= 0 or lw.min() <= 0:
            return np.inf
        return float(np.sum(W**2) - mu * (np.sum(np.log(lm)) + np.sum(np.log(lw))))

    def grad_hess(x, mu):
        Mi, Wi, W = np.linalg.inv(-lyap(x)), np.linalg.inv(W_of(x)), W_of(x)
        dM = [-D for D in dlyap]
        g = np.array([2 * np.sum(W * E) - mu * (np.trace(Mi @ Dm) + np.trace(Wi @ E))
                      for E, Dm in zip(basis, dM, strict=True)])
        nb = len(basis)
        H = np.empty((nb, nb))
        for a in range(nb):
            for b in range(nb):
                H[a, b] = (2 * np.sum(basis[a] * basis[b])
                           + mu * (np.trace(Mi @ dM[a] @ Mi @ dM[b])
                                   + np.trace(Wi @ basis[a] @ Wi @ basis[b])))
        return g, H

    for mu in np.geomspace(1e-2 * max(1.0, float(np.sum(W_of(x) ** 2))), 1e-12, 21):
        for _ in range(50):
            g, H = grad_hess(x, mu)
            dx = -np.linalg.solve(H, g)
            if -g @ dx < 1e-16:
                break
            t, f0 = 1.0, phi(x, mu)
            while phi(x + t * dx, mu) > f0 + 0.25 * t * (g @ dx) and t > 1e-12:
                t *= 0.5
            x = x + t * dx
    return x


def min_trace_P0(A, L, C, Bbar, S, *,
                 starts: tuple[float, ...] = (1.0,)):
    """(4.54): ``min Tr(W_p^T W_p)`` s.t. ``W_p > 0``, ``(A - LC)^T P + P (A - LC) < 0``,
    ``P = Cw^T (Cw Bbar)^-1 Cw + N^T W_p N`` with ``Cw = S C``.

    Solved without an SDP parser (the thesis used Yalmip). The problem is convex with a
    strictly convex objective, so its minimiser is unique: SLSQP on the entries of the
    symmetric ``W_p`` (constraint ``lambda_max(Lyap) <= -margin``, from several starting
    points) finds a strictly feasible point (:func:`_strictly_feasible_start`), then a
    log-barrier path (damped Newton on ``Tr(W_p^2) - mu (log det(-Lyap) + log det W_p)``,
    ``mu -> 1e-12``, :func:`_barrier_path`) converges to the minimiser independently of
    round-off (SLSQP alone stalls on the non-smooth ``lambda_max`` constraint). The
    minimiser lies on the boundary of the feasible set (the Lyapunov expression is only
    semidefinite there), so the returned ``lyap_max_eig`` is ~0 and the point does not by
    itself give a strict certificate.

    Returns
    -------
    P0 : ndarray
    lyap_max_eig : float
    trace_WpWp : float

    Examples
    --------
    >>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
    >>> P = thesis_plant_4_43()
    >>> d = design_obltr(P, Q=[1, 1, .01, .01, .01], R=10, v=6e-4, Qv0=1, Rv0=1e4,
    ...                  certify=False, margins=False)
    >>> P0, lmax, tr = min_trace_P0(P.A, d.L_v, P.C, d.Bbar1, d.W)
    >>> abs(lmax) < 1e-6, round(tr)   # boundary point of (4.54)
    (True, 2043)
    """
    tp = _TraceProblem.build(A, L, C, Bbar, S)
    x = _strictly_feasible_start(tp, starts)                   # 1) strictly feasible point
    if tp.lmax(x) >= 0 or np.min(np.linalg.eigvalsh(tp.W_of(x))) <= 0:
        return tp.result(x)
    return tp.result(_barrier_path(tp, x))                     # 2) log-barrier path


@dataclass(frozen=True, eq=False)
class OBLTRDesign(SquaredInputs):
    """OBLTR design: ``L_v`` (4.37)/(4.52), ``W``/``W1`` (4.38)-(4.39)/(4.53), ``P_v``."""

    plant: Plant
    lqr: LQRDesign
    squaring: SquaringUp
    K: np.ndarray
    L_v: np.ndarray
    P_v: np.ndarray
    W: np.ndarray
    S: np.ndarray           # W (p x p); S1 = W1 = its first m rows (4.53)
    S1: np.ndarray
    P: np.ndarray | None
    P0_star: np.ndarray | None = None
    params: dict = field(default_factory=dict)
    spr: SPRCertificate | None = None
    spr_uncertain: SPRCertificate | None = None
    margins: Any = None
    kind: str = "obltr"

    @property
    def L(self) -> np.ndarray:
        """Observer gain (= ``L_v``)."""
        return self.L_v

    @property
    def W1(self) -> np.ndarray:
        """(4.53)."""
        return self.S1

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (``K, L, L_v, P_v, W, S, S1, W1, P, Bbar1, B_s1, spr, margins``)."""
        out: dict[str, Any] = {"kind": self.kind, "plant": self.plant.to_dict(), "K": self.K,
                               "L": self.L_v, "L_v": self.L_v, "P_v": self.P_v, "W": self.W,
                               "S": self.S, "S1": self.S1, "W1": self.S1, "P": self.P,
                               "P0_star": self.P0_star,
                               "Bbar1": self.Bbar1, "B_s1": self.B_s1,
                               "squaring": self.squaring.to_dict(), "params": self.params}
        lq = self.lqr.to_dict()
        lq.pop("plant", None)
        out["lqr"] = lq
        out["spr"] = None if self.spr is None else self.spr.to_dict()
        out["spr_uncertain"] = None if self.spr_uncertain is None else self.spr_uncertain.to_dict()
        if self.margins is not None:
            out.update(self.margins.to_summary())
        return to_jsonable(out)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> OBLTRDesign:
        """Inverse of :meth:`to_dict`."""
        from vfa.controller.analysis.margins import LoopMargins

        plant = Plant.from_dict(d["plant"])
        lq = dict(d["lqr"])
        lq["plant"] = d["plant"]
        arr = {k: np.array(d[k], dtype=float) for k in ("K", "L_v", "P_v", "W", "S", "S1")}
        return cls(
            plant=plant, lqr=LQRDesign.from_dict(lq),
            squaring=squaring_up_from_dict(d["squaring"], plant.B), **arr,
            P=None if d.get("P") is None else np.array(d["P"], dtype=float),
            P0_star=None if d.get("P0_star") is None else np.array(d["P0_star"], dtype=float),
            params=dict(d.get("params", {})),
            spr=None if d.get("spr") is None else SPRCertificate.from_dict(d["spr"]),
            spr_uncertain=None if d.get("spr_uncertain") is None else
            SPRCertificate.from_dict(d["spr_uncertain"]),
            margins=LoopMargins.from_summary(d) if "margins" in d else None,
        )


def design_obltr(plant: Plant, Q: Any = 1.0, R: Any = 1.0, v: float = 1e-3, Qv0: Any = 1.0,
                 Rv0: Any = 1.0, shift: float = 0.0, squaring_lqr: str | bool = "auto",
                 certify: bool = True, min_trace: bool = False, check_assumptions: bool = True,
                 margins: bool = True, **unknown: Any) -> OBLTRDesign:
    """OBLTR observer (4.35)-(4.39) with the LQR ``K`` of Step 4.3.

    Parameters
    ----------
    plant : Plant
    Q, R : LQR weights.
    v, Qv0, Rv0 : OBLTR parameters of (4.35) (scalars = times identity).
    shift : float
        ``Abar = A + shift I`` in (4.36) (thesis example: 0).
    certify : bool
        Search a KYP certificate ``P`` (:func:`kyp_certificate_search`).
    min_trace : bool
        Also compute ``P0*`` of (4.54) (:func:`min_trace_P0`; boundary point, ~0.5 s).
    squaring_lqr, check_assumptions, margins
        Case II option (C.20); run Step 4.1 first; compute the input-loop margins.

    Any other keyword raises :class:`DesignError` naming it.
    """
    if unknown:
        reject_unused("obltr", unknown)
    if check_assumptions:
        check_rd1_assumptions(plant)
    A, B, C = plant.A, plant.B, plant.C
    n, m = plant.n, plant.m
    lq = design_lqr(plant, Q=Q, R=R, margins=margins)
    sq = square_up(A, B, C, lqr=squaring_lqr)
    Lv, Pv, W, _WR = obltr_gain(A + float(shift) * np.eye(n), sq.Bbar, C, float(v), Qv0, Rv0)
    P = cert = cert_u = None
    if certify:
        P, cert = kyp_certificate_search(A, Lv, C, sq.Bbar, W)
        if plant.Theta is not None:
            _, cert_u = kyp_certificate_search(A, Lv, C, sq.Bbar, W, B=B, Theta=plant.Theta,
                                               Lambda=plant.lambda_star())
    P0s = min_trace_P0(A, Lv, C, sq.Bbar, W)[0] if min_trace else None
    mg = None
    if margins:
        from vfa.controller.analysis.loop_gain import observer_loop
        from vfa.controller.analysis.margins import input_loop_margins

        mg = input_loop_margins(observer_loop(A, B, C, lq.K, Lv))
    params = {"Q": lq.Q, "R": lq.R, "v": float(v), "Qv0": weight_matrix(Qv0, n, "Qv0"),
              "Rv0": weight_matrix(Rv0, plant.p, "Rv0"), "shift": float(shift)}
    return OBLTRDesign(plant=plant, lqr=lq, squaring=sq, K=lq.K, L_v=Lv, P_v=Pv, W=W, S=W,
                       S1=W[:m], P=P, P0_star=P0s, params=params, spr=cert,
                       spr_uncertain=cert_u, margins=mg)
