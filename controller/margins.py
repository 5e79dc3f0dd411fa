"""Input-loop gains and stability margins (classical and return-difference).

The loop is broken at the plant input (negative feedback, ``u = -w``):

- LQR: :math:`L_u^*(s) = K (sI - A)^{-1} B` (C.47) - :func:`lqr_loop`;
- observer-based: :math:`L_u(s) = K (sI - A + BK + LC)^{-1} L C (sI - A)^{-1} B` (C.48) -
  :func:`observer_loop`.

Return-difference (Lavretsky-Wise) margins, :func:`return_difference_margins`:
:math:`r_S = \\min_\\omega \\underline\\sigma(I + L_u(j\\omega))`,
:math:`r_T = \\min_\\omega \\underline\\sigma(I + L_u(j\\omega)^{-1})`,
``GM = [20 log10(1 - r_T), -20 log10(1 - r_S)]`` dB (an end is infinite when its r >= 1),
``PM = 2 asin(r / 2)`` with ``r = min(r_S, r_T)`` (``pm_S_deg``/``pm_T_deg`` give each).
These are the thesis' "[-44, 42] dB, +-59 deg" of Section 4.3.1.

Classical margins, :func:`classical_margins`: gain/phase crossovers of the SISO loop;
for ``m > 1`` loop-at-a-time (each channel broken with the others closed), worst case.

Examples
--------
>>> import numpy as np
>>> lg = lqr_loop(np.array([[0.0]]), np.array([[1.0]]), np.array([[1.0]]))  # L = 1/s
>>> mg = input_loop_margins(lg)
>>> round(mg.classical.pm_deg, 3), mg.gm_db[1]
(90.0, inf)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from .plant import from_jsonable_float, to_jsonable

__all__ = [
    "LoopGain",
    "lqr_loop",
    "observer_loop",
    "ClassicalMargins",
    "LoopMargins",
    "classical_margins",
    "return_difference_margins",
    "input_loop_margins",
    "default_omega",
]


@dataclass(frozen=True, eq=False)
class LoopGain:
    """State-space loop gain ``L(s) = C (sI - A)^-1 B + D`` (m x m), negative feedback."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    def freqresp(self, omega: np.ndarray) -> np.ndarray:
        """``L(j omega)`` stacked, shape ``(len(omega), m, m)`` (batched solves)."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        n = self.A.shape[0]
        out = np.empty((len(omega), self.C.shape[0], self.B.shape[1]), dtype=complex)
        eye = np.eye(n)
        for k0 in range(0, len(omega), 512):
            w = omega[k0:k0 + 512]
            M = 1j * w[:, None, None] * eye[None] - self.A[None]
            X = np.linalg.solve(M, np.broadcast_to(self.B, (len(w),) + self.B.shape))
            out[k0:k0 + 512] = self.C[None] @ X + self.D[None]
        return out

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A``."""
        return np.linalg.eigvals(self.A)


def lqr_loop(A, B, K) -> LoopGain:
    """:math:`L_u^* = K (sI - A)^{-1} B` (C.47)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    K = np.asarray(K, dtype=float)
    return LoopGain(A, B, K, np.zeros((K.shape[0], B.shape[1])))


def observer_loop(A, B, C, K, L) -> LoopGain:
    """(C.48): plant ``x' = A x + B v``, observer ``x_m' = (A - BK - LC) x_m + L C x``,
    ``w = K x_m``; ``L_u`` maps ``v -> w``."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    C = np.asarray(C, dtype=float)
    K = np.asarray(K, dtype=float)
    L = np.asarray(L, dtype=float)
    n, m = B.shape
    Acl = np.block([[A, np.zeros((n, n))], [L @ C, A - B @ K - L @ C]])
    Bcl = np.vstack([B, np.zeros((n, m))])
    Ccl = np.hstack([np.zeros((m, n)), K])
    return LoopGain(Acl, Bcl, Ccl, np.zeros((m, m)))


def default_omega(loop: LoopGain, n: int = 600, per_mode: int = 41) -> np.ndarray:
    """Frequency grid for the margin searches.

    A log grid over ``[1e-4, 1e4]`` widened to the loop's pole magnitudes ``x/ 100``, plus
    ``per_mode`` points at ``Im p + |Re p| [-5, 5]`` around every lightly damped pole
    (``|Re p| < |p| / 2``) of the loop and of its closed loop ``A - B (I + D)^-1 C``: near
    such a pole ``sigma_min(I + L)`` dips over a band of width ``~|Re p|``, which a log grid
    steps over (a 0.015-damped short period at 6.8 rad/s, sim/NOTES.md section 11).
    Numerically zero poles (integrators, ``|p| < 1e-8 max|p|``) do not widen the range:
    they would start the grid at ~1e-17 rad/s and thin it to ~27 points per decade.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[0.0, 1.0], [-49.0, -0.14]])  # zeta = 0.01 at 7 rad/s
    >>> w = default_omega(LoopGain(A, np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]),
    ...                            np.zeros((1, 1))))
    >>> int(np.sum(np.abs(w - 7.0) < 0.1)) >= 20
    True
    """
    m = loop.B.shape[1]
    ol = np.linalg.eigvals(loop.A) if loop.A.size else np.zeros(0, complex)
    try:
        cl = np.linalg.eigvals(loop.A - loop.B @ np.linalg.solve(np.eye(m) + loop.D, loop.C)) \
            if loop.A.size else np.zeros(0, complex)
    except np.linalg.LinAlgError:
        cl = np.zeros(0, complex)
    p = np.concatenate([ol, cl])
    mag = np.abs(p)
    sig = mag[mag > 1e-8 * max(1.0, float(mag.max()))] if mag.size else mag
    lo = min(1e-4, sig.min() / 100) if sig.size else 1e-4
    hi = max(1e4, sig.max() * 100) if sig.size else 1e4
    parts = [np.logspace(np.log10(lo), np.log10(hi), n)]
    light = p[(p.imag > 0) & (np.abs(p.real) < 0.5 * mag)]
    for lam in np.unique(np.round(light, 12)):
        width = max(abs(lam.real), 1e-9 * abs(lam))
        parts.append(lam.imag + width * np.linspace(-5.0, 5.0, per_mode))
    w = np.unique(np.concatenate(parts))
    return w[(w >= lo) & (w <= hi)]


def _smin_S(loop: LoopGain, w: float) -> float:
    Lw = loop.freqresp(np.array([w]))[0]
    return float(np.linalg.svd(np.eye(Lw.shape[0]) + Lw, compute_uv=False)[-1])


def _smin_T(loop: LoopGain, w: float) -> float:
    Lw = loop.freqresp(np.array([w]))[0]
    m = Lw.shape[0]
    try:
        X = np.eye(m) + np.linalg.inv(Lw)
    except np.linalg.LinAlgError:
        return float("inf")
    return float(np.linalg.svd(X, compute_uv=False)[-1])


def _smin_stack(X: np.ndarray) -> np.ndarray:
    return np.linalg.svd(X, compute_uv=False)[:, -1]


def _grid_S(loop: LoopGain, omega: np.ndarray) -> np.ndarray:
    Lw = loop.freqresp(omega)
    return _smin_stack(np.eye(Lw.shape[1])[None] + Lw)


def _grid_T(loop: LoopGain, omega: np.ndarray) -> np.ndarray:
    Lw = loop.freqresp(omega)
    m = Lw.shape[1]
    # sigma_min(I + L^-1) = sigma_min(L^-1 (L + I)); singular L -> treat as +inf
    out = np.full(len(omega), np.inf)
    ok = np.abs(np.linalg.det(Lw)) > 1e-300
    if np.any(ok):
        out[ok] = _smin_stack(np.eye(m)[None] + np.linalg.inv(Lw[ok]))
    return out


def _min_over_omega(f, omega: np.ndarray, grid=None) -> tuple[float, float]:
    vals = np.array([f(w) for w in omega]) if grid is None else grid
    i = int(np.nanargmin(vals))
    lo, hi = np.log(omega[max(i - 1, 0)]), np.log(omega[min(i + 1, len(omega) - 1)])
    best_w, best = float(omega[i]), float(vals[i])
    if hi > lo:
        res = minimize_scalar(lambda lw: f(float(np.exp(lw))), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-8})
        if res.fun < best:
            best_w, best = float(np.exp(res.x)), float(res.fun)
    return best, best_w


@dataclass(frozen=True)
class ClassicalMargins:
    """Classical margins: ``gm_db = (lower, upper)`` (dB; lower <= 0 <= upper; +-inf if
    no phase crossover on that side), ``pm_deg`` (smallest over gain crossovers; inf if
    none), the crossover frequencies, and ``method`` ("siso" / "loop-at-a-time")."""

    gm_db: tuple[float, float]
    pm_deg: float
    w_gc: float
    w_pc: float
    method: str = "siso"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (inf -> None)."""
        return to_jsonable({"gm_db": list(self.gm_db), "pm_deg": self.pm_deg, "w_gc": self.w_gc,
                            "w_pc": self.w_pc, "method": self.method})

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ClassicalMargins:
        """Inverse of :meth:`to_dict`."""
        lo, hi = d["gm_db"]
        return cls((from_jsonable_float(lo, -np.inf), from_jsonable_float(hi, np.inf)),
                   from_jsonable_float(d["pm_deg"]), from_jsonable_float(d.get("w_gc"), np.nan),
                   from_jsonable_float(d.get("w_pc"), np.nan), d.get("method", "siso"))


def _siso_margins(loop: LoopGain, omega: np.ndarray) -> ClassicalMargins:
    """Crossovers of a SISO loop from its frequency response on ``omega``, refined by
    Brent's method in log-frequency. Phase crossovers: ``Im L = 0`` with ``Re L < 0``
    (also at ``omega = 0`` when ``L(0)`` is finite, real and negative)."""
    from scipy.optimize import brentq

    def Lj(w: float) -> complex:
        return complex(loop.freqresp(np.array([w]))[0, 0, 0])

    omega = np.asarray(omega, dtype=float)
    Lw = loop.freqresp(omega)[:, 0, 0]
    lw = np.log(omega)
    mag = np.log(np.abs(Lw) + 1e-300)
    gcs: list[float] = []
    for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        gcs.append(float(np.exp(brentq(lambda x: np.log(abs(Lj(np.exp(x))) + 1e-300),
                                       lw[i], lw[i + 1], xtol=1e-13))))
    pcs: list[tuple[float, float]] = []
    im = Lw.imag
    for i in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        x = brentq(lambda x: Lj(np.exp(x)).imag, lw[i], lw[i + 1], xtol=1e-13)
        val = Lj(float(np.exp(x)))
        if val.real < 0:
            pcs.append((float(np.exp(x)), -1.0 / val.real))
    poles = loop.poles()
    scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    if not (poles.size and np.min(np.abs(poles)) < 1e-9 * scale):
        L0 = complex((loop.C @ np.linalg.solve(-loop.A, loop.B) + loop.D)[0, 0]) \
            if loop.A.size else complex(loop.D[0, 0])
        if L0.real < 0 and abs(L0.imag) <= 1e-12 * abs(L0):
            pcs.append((0.0, -1.0 / L0.real))
    up = [(g, w) for w, g in pcs if g > 1]
    dn = [(g, w) for w, g in pcs if 0 < g < 1]
    gm_hi = 20 * np.log10(min(up)[0]) if up else np.inf
    gm_lo = 20 * np.log10(max(dn)[0]) if dn else -np.inf
    w_pc = (min(up)[1] if up else (max(dn)[1] if dn else float("nan")))
    if gcs:
        pms = [abs(180.0 + np.degrees(np.angle(Lj(w)))) for w in gcs]
        pms = [min(p, 360.0 - p) for p in pms]
        k = int(np.argmin(pms))
        pm_deg, w_gc = float(pms[k]), float(gcs[k])
    else:
        pm_deg, w_gc = float("inf"), float("nan")
    return ClassicalMargins((float(gm_lo), float(gm_hi)), pm_deg, w_gc, float(w_pc), "siso")


def classical_margins(loop: LoopGain, omega: np.ndarray | None = None) -> ClassicalMargins:
    """Classical gain/phase margins (SISO) or loop-at-a-time worst case (MIMO)."""
    m = loop.B.shape[1]
    if omega is None:
        omega = default_omega(loop)
    if m == 1:
        return _siso_margins(loop, omega)
    worst: ClassicalMargins | None = None
    for i in range(m):
        others = [j for j in range(m) if j != i]
        Ai = loop.A - loop.B[:, others] @ loop.C[others, :]
        li = LoopGain(Ai, loop.B[:, [i]], loop.C[[i], :], np.zeros((1, 1)))
        cm = _siso_margins(li, omega)
        if worst is None:
            worst = cm
        else:
            worst = ClassicalMargins(
                (max(worst.gm_db[0], cm.gm_db[0]), min(worst.gm_db[1], cm.gm_db[1])),
                min(worst.pm_deg, cm.pm_deg), worst.w_gc if worst.pm_deg <= cm.pm_deg else cm.w_gc,
                worst.w_pc, "loop-at-a-time")
    assert worst is not None
    return ClassicalMargins(worst.gm_db, worst.pm_deg, worst.w_gc, worst.w_pc, "loop-at-a-time")


@dataclass(frozen=True)
class LoopMargins:
    """Return-difference margins (and the classical ones) of an input loop gain."""

    r_S: float
    r_T: float
    w_S: float
    w_T: float
    gm_db: tuple[float, float]
    pm_deg: float
    pm_S_deg: float
    pm_T_deg: float
    classical: ClassicalMargins | None = None

    def to_summary(self) -> dict[str, Any]:
        """``{"margins": {...}, "classical_margins": {...}}`` (JSON-ready)."""
        out = {
            "margins": to_jsonable({
                "gm_db": list(self.gm_db), "pm_deg": self.pm_deg, "r_S": self.r_S,
                "r_T": self.r_T, "w_S": self.w_S, "w_T": self.w_T, "pm_S_deg": self.pm_S_deg,
                "pm_T_deg": self.pm_T_deg, "kind": "return-difference (Lavretsky-Wise)",
            }),
            "classical_margins": None if self.classical is None else self.classical.to_dict(),
        }
        return out

    @classmethod
    def from_summary(cls, d: dict[str, Any]) -> LoopMargins:
        """Inverse of :meth:`to_summary` (reads ``d["margins"]``, ``d["classical_margins"]``)."""
        mg = d["margins"]
        lo, hi = mg["gm_db"]
        cm = d.get("classical_margins")
        return cls(
            r_S=from_jsonable_float(mg["r_S"]), r_T=from_jsonable_float(mg["r_T"]),
            w_S=from_jsonable_float(mg["w_S"], np.nan), w_T=from_jsonable_float(mg["w_T"], np.nan),
            gm_db=(from_jsonable_float(lo, -np.inf), from_jsonable_float(hi, np.inf)),
            pm_deg=from_jsonable_float(mg["pm_deg"]), pm_S_deg=from_jsonable_float(mg["pm_S_deg"]),
            pm_T_deg=from_jsonable_float(mg["pm_T_deg"]),
            classical=None if cm is None else ClassicalMargins.from_dict(cm),
        )


def _pm(r: float) -> float:
    return 180.0 if r >= 2 else float(np.degrees(2 * np.arcsin(r / 2)))


def return_difference_margins(loop: LoopGain, omega: np.ndarray | None = None) -> LoopMargins:
    """Return-difference margins (module docstring); classical left empty."""
    if omega is None:
        omega = default_omega(loop)
    rS, wS = _min_over_omega(lambda w: _smin_S(loop, w), omega, _grid_S(loop, omega))
    rT, wT = _min_over_omega(lambda w: _smin_T(loop, w), omega, _grid_T(loop, omega))
    lo = 20 * np.log10(1 - rT) if rT < 1 else -np.inf
    hi = -20 * np.log10(1 - rS) if rS < 1 else np.inf
    return LoopMargins(rS, rT, wS, wT, (float(lo), float(hi)), _pm(min(rS, rT)), _pm(rS), _pm(rT))


def input_loop_margins(loop: LoopGain, omega: np.ndarray | None = None) -> LoopMargins:
    """Return-difference and classical margins of ``loop``."""
    if omega is None:
        omega = default_omega(loop)
    rd = return_difference_margins(loop, omega)
    return LoopMargins(rd.r_S, rd.r_T, rd.w_S, rd.w_T, rd.gm_db, rd.pm_deg, rd.pm_S_deg,
                       rd.pm_T_deg, classical_margins(loop, omega))
