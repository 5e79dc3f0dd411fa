"""Stability margins (classical and return-difference) of an input loop gain.

The loop gains (C.47)/(C.48), broken at the plant input, are
:class:`~vfa.controller.analysis.loop_gain.LoopGain` records
(:mod:`vfa.controller.analysis.loop_gain`).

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
>>> from vfa.controller.analysis.loop_gain import lqr_loop
>>> lg = lqr_loop(np.array([[0.0]]), np.array([[1.0]]), np.array([[1.0]]))  # L = 1/s
>>> mg = input_loop_margins(lg)
>>> round(mg.classical.pm_deg, 3), mg.gm_db[1]
(90.0, inf)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from vfa.controller.analysis.crossings import batched_roots
from vfa.controller.analysis.loop_gain import LoopGain, default_omega
from vfa.controller.plants.plant import from_jsonable_float, to_jsonable

__all__ = [
    "ClassicalMargins",
    "LoopMargins",
    "classical_margins",
    "return_difference_margins",
    "input_loop_margins",
]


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


def _grid_response(loop: LoopGain, omega: np.ndarray) -> np.ndarray:
    """``L(j omega)`` on a search grid: in modal coordinates when ``A`` is well
    diagonalisable (:attr:`LoopGain.modal`), else the Schur solve without refinement (its
    values only place the minima and crossings; every reported number is a refined point
    value), unless a subclass has its own :meth:`LoopGain.freqresp`."""
    if type(loop).freqresp is LoopGain.freqresp:
        if loop.modal is not None:
            return loop.modal.transfer(1j * np.asarray(omega, dtype=float)) + loop.D[None]
        return loop._response(omega, refine=False)
    return loop.freqresp(omega)


def _grid_S(Lw: np.ndarray) -> np.ndarray:
    return _smin_stack(np.eye(Lw.shape[1])[None] + Lw)


def _grid_T(Lw: np.ndarray, omega: np.ndarray) -> np.ndarray:
    m = Lw.shape[1]
    # sigma_min(I + L^-1) = sigma_min(L^-1 (L + I)); singular L -> treat as +inf
    out = np.full(len(omega), np.inf)
    ok = np.abs(np.linalg.det(Lw)) > 1e-300
    if np.any(ok):
        out[ok] = _smin_stack(np.eye(m)[None] + np.linalg.inv(Lw[ok]))
    return out


def _min_over_omega(f, omega: np.ndarray, grid=None) -> tuple[float, float]:
    from scipy.optimize import minimize_scalar  # 0.3 s to import: only where it is used

    vals = np.array([f(w) for w in omega]) if grid is None else grid
    i = int(np.nanargmin(vals))
    lo, hi = np.log(omega[max(i - 1, 0)]), np.log(omega[min(i + 1, len(omega) - 1)])
    best_w, best = float(omega[i]), (float(f(float(omega[i]))) if grid is not None
                                     else float(vals[i]))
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


def _siso_margins(loop: LoopGain, omega: np.ndarray,
                  grid: np.ndarray | None = None) -> ClassicalMargins:
    """Crossovers of a SISO loop from its frequency response on ``omega`` (``grid``, when
    given: that response, shape ``(len(omega),)``), refined in log-frequency on refined
    point values, all crossings of a kind together (:func:`~.crossings.batched_roots`;
    where the point values do not bracket a grid sign change, the interval is widened by
    one grid point on either side, and a crossing without a bracket is dropped). Phase
    crossovers: ``Im L = 0`` with ``Re L < 0`` (also at ``omega = 0`` when ``L(0)`` is
    finite, real and negative)."""
    def L_at(w: np.ndarray) -> np.ndarray:
        return loop.freqresp(np.asarray(w, dtype=float))[:, 0, 0]

    def log_mag(x: np.ndarray) -> np.ndarray:
        return np.log(np.abs(L_at(np.exp(x))) + 1e-300)

    def imag(x: np.ndarray) -> np.ndarray:
        return L_at(np.exp(x)).imag

    omega = np.asarray(omega, dtype=float)
    Lw = _grid_response(loop, omega)[:, 0, 0] if grid is None else grid
    lw = np.log(omega)
    mag = np.log(np.abs(Lw) + 1e-300)
    idx = np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]
    gcs = [float(np.exp(x)) for x in batched_roots(log_mag, lw, idx) if x is not None]
    im = Lw.imag
    idx = np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]
    w_pcs = np.array([float(np.exp(x)) for x in batched_roots(imag, lw, idx) if x is not None])
    pcs: list[tuple[float, float]] = [
        (float(w), -1.0 / val.real) for w, val in zip(w_pcs, L_at(w_pcs), strict=True)
        if val.real < 0]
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
        pms = [abs(180.0 + np.degrees(np.angle(v))) for v in L_at(np.array(gcs))]
        pms = [min(p, 360.0 - p) for p in pms]
        k = int(np.argmin(pms))
        pm_deg, w_gc = float(pms[k]), float(gcs[k])
    else:
        pm_deg, w_gc = float("inf"), float("nan")
    return ClassicalMargins((float(gm_lo), float(gm_hi)), pm_deg, w_gc, float(w_pc), "siso")


def classical_margins(loop: LoopGain, omega: np.ndarray | None = None) -> ClassicalMargins:
    """Classical gain/phase margins (SISO) or loop-at-a-time worst case (MIMO)."""
    if omega is None:
        omega = default_omega(loop)
    return _classical(loop, omega, None)


def _channel_grid(Lw: np.ndarray, i: int) -> np.ndarray:
    """Loop-at-a-time response of input ``i`` with the others closed, from the full loop's
    ``L(j omega)`` (``L_ii - L_io (I + L_oo)^-1 L_oi``, the state-space loop of
    :func:`classical_margins` for ``D = 0``): the search grid without one more Schur form."""
    m = Lw.shape[1]
    o = [j for j in range(m) if j != i]
    Loo = np.eye(m - 1)[None] + Lw[:, o][:, :, o]
    X = np.linalg.solve(Loo, Lw[:, o][:, :, [i]])
    return Lw[:, i, i] - (Lw[:, [i]][:, :, o] @ X)[:, 0, 0]


@dataclass(frozen=True, eq=False)
class _ChannelLoop(LoopGain):
    """The loop-at-a-time loop of input ``channel`` of a ``D = 0`` loop ``parent`` (the
    other inputs closed: ``A - B_o C_o``), its point values from the parent's refined
    response by the formula of :func:`_channel_grid` - the parent's one Schur form serves
    every channel (no ``2n`` Schur form per channel)."""

    parent: LoopGain | None = None
    channel: int = 0

    def freqresp(self, omega: np.ndarray) -> np.ndarray:
        """``L_i(j omega)`` stacked, shape ``(len(omega), 1, 1)``."""
        assert self.parent is not None
        with np.errstate(all="ignore"):
            return _channel_grid(self.parent.freqresp(omega), self.channel)[:, None, None]


def _classical(loop: LoopGain, omega: np.ndarray, Lw: np.ndarray | None) -> ClassicalMargins:
    """:func:`classical_margins` on ``omega``; ``Lw``: the loop's grid response if known."""
    m = loop.B.shape[1]
    if m == 1:
        return _siso_margins(loop, omega, None if Lw is None else Lw[:, 0, 0])
    shared = not np.any(loop.D) and type(loop).freqresp is LoopGain.freqresp
    if shared and Lw is None:
        Lw = _grid_response(loop, omega)
    worst: ClassicalMargins | None = None
    for i in range(m):
        others = [j for j in range(m) if j != i]
        Ai = loop.A - loop.B[:, others] @ loop.C[others, :]
        li = (_ChannelLoop(Ai, loop.B[:, [i]], loop.C[[i], :], np.zeros((1, 1)), loop, i)
              if shared else LoopGain(Ai, loop.B[:, [i]], loop.C[[i], :], np.zeros((1, 1))))
        grid = None
        if shared:
            with np.errstate(all="ignore"):
                grid = _channel_grid(Lw, i)
            if not np.all(np.isfinite(grid)):
                grid = None
        cm = _siso_margins(li, omega, grid)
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
    return _return_difference(loop, omega, _grid_response(loop, omega))


def _return_difference(loop: LoopGain, omega: np.ndarray, Lw: np.ndarray) -> LoopMargins:
    """:func:`return_difference_margins` on ``omega`` with the grid response ``Lw``."""
    rS, wS = _min_over_omega(lambda w: _smin_S(loop, w), omega, _grid_S(Lw))
    rT, wT = _min_over_omega(lambda w: _smin_T(loop, w), omega, _grid_T(Lw, omega))
    lo = 20 * np.log10(1 - rT) if rT < 1 else -np.inf
    hi = -20 * np.log10(1 - rS) if rS < 1 else np.inf
    return LoopMargins(rS, rT, wS, wT, (float(lo), float(hi)), _pm(min(rS, rT)), _pm(rS), _pm(rT))


def input_loop_margins(loop: LoopGain, omega: np.ndarray | None = None) -> LoopMargins:
    """Return-difference and classical margins of ``loop``."""
    if omega is None:
        omega = default_omega(loop)
    Lw = _grid_response(loop, omega)
    rd = _return_difference(loop, omega, Lw)
    return LoopMargins(rd.r_S, rd.r_T, rd.w_S, rd.w_T, rd.gm_db, rd.pm_deg, rd.pm_S_deg,
                       rd.pm_T_deg, _classical(loop, omega, Lw))
