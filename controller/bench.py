"""Controller-layer benchmark: ``vfa tables`` on the default grid and design scaling.

:func:`run` uses ``out/trim_grid.json`` when it exists, else computes the default 25-point
grid with ``vfa.model`` (not timed), then times :func:`~vfa.controller.tables.build_tables`
(rd1, rd2, rd3 at every point = 75 certified designs; target < 10 s) and reports the
per-design share and how many designs certified (the build fails if any is not).

:func:`scaling` times ``rd1`` and ``rd3`` designs on VFA-like plants of growing size
(:func:`vfa_like_plant`: the rigid 4-state block plus lightly damped flexible modes,
``p = 12`` outputs, 2 inputs), fits the exponent of ``t ~ n^k`` over the largest three
sizes, and measures the same rd1 designs with the margins' frequency responses by one
dense solve per frequency (:func:`~vfa.controller.analysis.loop_gain.freqresp_dense`, grids and
points: the margin code before issue 17) in the same run: their time ratio, whether the
certificates are identical and the largest relative difference of the margins. At
:data:`SEARCH_BASELINE_SIZES` it also designs, in the same run, rd3 with the eps search by
bisection (:func:`bisection_search`, the search before the interpolation-guided one) and
rd1 with the margins' crossovers refined one Brent search at a time on each channel's own
state-space loop (:func:`brent_siso_margins`): CPU-time ratios, number of H-infinity norms,
whether the eps agree to the search's ``rtol`` and the margins to 1e-9; and rd3 with the
certificate's full delta scan (:func:`_full_scan`, every delta solved, the scan before
:func:`~vfa.controller.design.rd_certificate._first_solvable`): the CPU ratio and whether
the records are identical (content hash). All times are CPU times. Each design also runs
at the size of its goal (:data:`GOALS`: rd3 at n = 320 <= 10 s, rd1 at n = 640 <= 60 s;
:func:`goal_rows`: time, goal, ratio), and the exponents are fitted over the largest three
sizes, the goal's included. ``VFA_BENCH_LARGE=1`` runs both designs at n = 320 and 640, and
the same-run baselines at n = 320 too.

Examples
--------
>>> rows = run()  # doctest: +SKIP
>>> rows[1][1]  # doctest: +SKIP
75.0
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq
from vfa.controller.analysis import loop_gain as _loop_gain
from vfa.controller.analysis import margins as _margins
from vfa.controller.analysis import schur_response as _schur
from vfa.controller.design import rd_certificate as _rd
from vfa.controller.design.designs import DESIGNS
from vfa.controller.plants.actuated import actuated_plant
from vfa.controller.plants.plant import Plant
from vfa.model import build_model, trim_grid
from vfa.model.grid import write_trim_grid
from vfa.model.provenance import content_hash

from .tables import TABLE_DESIGNS  # noqa: F401  (registers rd2/rd3 in DESIGNS)

__all__ = ["run", "scaling", "vfa_like_plant", "fit_exponent", "bisection_search",
           "brent_siso_margins", "goal_rows", "GOALS"]

#: Plant sizes of :func:`scaling`, and the sizes each design adds for its goal
#: (:data:`GOALS`; ``VFA_BENCH_LARGE=1``: :data:`LARGE_SIZES` for both designs).
SIZES = (20, 40, 80, 160)
LARGE_SIZES = (320, 640)
#: Design-time goals of issue 30 (CPU seconds at ``n`` plant states, ``p = 12``).
GOALS: dict[str, tuple[int, float]] = {"rd3": (320, 10.0), "rd1": (640, 60.0)}
#: Sizes at which the dense-solve baseline is measured in the same run.
BASELINE_SIZES = (20, 40, 80)
#: Sizes at which the bisection eps search (rd3) and the per-crossover Brent margins (rd1)
#: are measured in the same run.
SEARCH_BASELINE_SIZES = (80, 160, 320)


def vfa_like_plant(n: int, p: int = 12, m: int = 2, order: int = 0, seed: int = 0) -> Plant:
    """A VFA-like design plant with ``n`` plant states (before actuators and integrators).

    A rigid longitudinal block (4 states) and ``(n - 4) // 2`` flexible modes at
    ``1..20`` rad/s with damping 0.01..0.05, weakly coupled (1 %), random input and output
    matrices (``p`` outputs, the first ``m`` tracked), actuators of ``order`` in front
    (0: rd1, 2: rd3) via :func:`~vfa.controller.plants.actuated.actuated_plant`.

    Examples
    --------
    >>> P = vfa_like_plant(20)
    >>> (P.n, P.m, P.p)
    (22, 2, 14)
    """
    rng = np.random.default_rng(seed)
    nf = (n - 4) // 2
    A = np.zeros((n, n))
    A[:4, :4] = [[-0.02, 0.1, 0.0, -32.2 / 30.0], [-0.3, -1.2, 30.0, 0.0],
                 [0.01, -1.8, -1.5, 0.0], [0.0, 0.0, 1.0, 0.0]]
    wn, zeta = np.logspace(0.0, 1.3, nf), rng.uniform(0.01, 0.05, nf)
    for i in range(nf):
        k = 4 + 2 * i
        A[k:k + 2, k:k + 2] = [[0.0, 1.0], [-wn[i] ** 2, -2.0 * zeta[i] * wn[i]]]
    if n - 4 - 2 * nf:
        A[-1, -1] = -5.0
    A += 0.01 * rng.normal(size=(n, n)) * (np.abs(A).max() / n)
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(p, n)) / np.sqrt(n)
    return actuated_plant(A, B, C, C[:m], order=order)


def fit_exponent(ns, ts) -> float:
    """Least-squares slope ``k`` of ``log t = k log n + c``.

    Examples
    --------
    >>> round(fit_exponent([10, 20, 40], [1.0, 8.0, 64.0]), 6)
    3.0
    """
    return float(np.polyfit(np.log(ns), np.log(ts), 1)[0])


def _margin_values(rec) -> dict[str, float]:
    out = {}
    for key in ("margins", "classical_margins"):
        for k, v in (rec.to_dict().get(key) or {}).items():
            if k.startswith("w_") or not isinstance(v, (int, float, list)):
                continue  # w_*: the frequency of a flat minimum, ~1e-6 sensitive to rounding
            for j, x in enumerate(np.atleast_1d(np.asarray(v, dtype=float))):
                out[f"{key}.{k}[{j}]"] = float(x)
    return out


def _timed(method: str, P: Plant) -> tuple[float, object]:
    """CPU time of one design (other jobs on a shared machine do not inflate it)."""
    t0 = time.process_time()
    rec = DESIGNS[method](P)
    return time.process_time() - t0, rec


def goal_rows(method: str, times: dict[int, float]) -> list[tuple[str, float, str]]:
    """The goal of :data:`GOALS` for ``method`` against the CPU time measured at its size
    (``times``: n -> s, this run): the time, the goal and their ratio (<= 1 meets it).

    Examples
    --------
    >>> goal_rows("rd3", {80: 0.5, 320: 8.0})[2]
    ('design rd3 n=320: CPU / goal (<= 1 meets it)', 0.8, 'x')
    """
    n, goal = GOALS[method]
    if n not in times:
        return []
    return [(f"design {method} n={n}: CPU", times[n], "s"),
            (f"design {method} n={n}: goal", goal, "s"),
            (f"design {method} n={n}: CPU / goal (<= 1 meets it)", times[n] / goal, "x")]


def bisection_search(pc, lo: float, hi: float, g_lo: float, g_hi: float,
                     rtol: float) -> float:
    """The eps search by bisection on the exact test (geometric midpoints for ``lo > 0``):
    the baseline of :func:`~vfa.controller.design.rd_certificate._threshold_search` (same signature,
    same contract)."""
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi) if lo <= 0 else math.sqrt(lo * hi)
        if _rd.certificate_exists(pc, mid)[0]:
            hi = mid
        else:
            lo = mid
    return hi


def brent_siso_margins(loop, omega, grid=None) -> _margins.ClassicalMargins:
    """Classical margins of a SISO loop with one Brent search (``xtol = 1e-13`` in log
    frequency) per crossover on the loop's own point values: the baseline of
    :func:`~vfa.controller.analysis.margins._siso_margins` (same signature and result). A deliberate
    copy of that function with the per-crossing search it replaced: the bench times the two
    against each other, so this one must not call into the batched search."""
    def Lj(w: float) -> complex:
        return complex(loop.freqresp(np.array([w]))[0, 0, 0])

    def crossing(fun, lw, i):
        last = len(lw) - 1
        for a, b in ((i, i + 1), (max(i - 1, 0), i + 1), (i, min(i + 2, last))):
            try:
                return brentq(fun, lw[a], lw[b], xtol=1e-13)
            except ValueError:
                continue
        return None

    omega = np.asarray(omega, dtype=float)
    Lw = _margins._grid_response(loop, omega)[:, 0, 0] if grid is None else grid
    lw = np.log(omega)
    mag = np.log(np.abs(Lw) + 1e-300)
    gcs = [math.exp(x) for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]
           if (x := crossing(lambda x: np.log(abs(Lj(np.exp(x))) + 1e-300), lw, int(i)))
           is not None]
    pcs = []
    for i in np.nonzero(np.sign(Lw.imag[:-1]) != np.sign(Lw.imag[1:]))[0]:
        x = crossing(lambda x: Lj(np.exp(x)).imag, lw, int(i))
        if x is not None and (v := Lj(math.exp(x))).real < 0:
            pcs.append((math.exp(x), -1.0 / v.real))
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
    return _margins.ClassicalMargins((float(gm_lo), float(gm_hi)), pm_deg, w_gc, float(w_pc),
                                     "siso")


def _own_loop(A, B, C, D, parent, channel):
    return _loop_gain.LoopGain(A, B, C, D)


def _cpu_design(method: str, P: Plant, patches: dict | None = None) -> tuple[float, object]:
    """CPU time of one design (all threads of this process) with module attributes
    ``{(module, name): value}`` swapped in for it."""
    saved = {k: getattr(k[0], k[1]) for k in patches or {}}
    for (mod, name), v in (patches or {}).items():
        setattr(mod, name, v)
    try:
        t0 = time.process_time()
        rec = DESIGNS[method](P)
        return time.process_time() - t0, rec
    finally:
        for (mod, name), v in saved.items():
            setattr(mod, name, v)


def _norm_count(method: str, P: Plant, patches: dict | None = None):
    """``(cpu_s, record, number of H-infinity norms)`` of one design."""
    count = [0]
    hinf = _rd._hinf

    def counted(*a):
        count[0] += 1
        return hinf(*a)

    t, rec = _cpu_design(method, P, {**(patches or {}), (_rd, "_hinf"): counted})
    return t, rec, count[0]


def _baseline_rows(method: str, n: int, P: Plant) -> list[tuple[str, float, str]]:
    """Same-run baseline rows at ``n`` (module docstring)."""
    if method == "rd3":
        t_new, rec_new, k_new = _norm_count("rd3", P)
        t_old, rec_old, k_old = _norm_count("rd3", P, {(_rd, "_threshold_search"):
                                                       bisection_search})
        t_scan, rec_scan = _cpu_design("rd3", P, {(_rd, "_first_solvable"): _full_scan})
        e0, e1 = rec_old.eps_min_certified, rec_new.eps_min_certified
        return [
            (f"design rd3 n={n}: full delta scan of the certificate (before) / now, CPU, "
             "same run", t_scan / t_new, "x"),
            (f"design rd3 n={n}: record identical to the full-scan design (content hash)",
             float(content_hash(rec_scan.to_dict()) == content_hash(rec_new.to_dict())),
             "bool"),
            (f"design rd3 n={n}: bisection eps search (before) / now, CPU, same run",
             t_old / t_new, "x"),
            (f"design rd3 n={n}: H-infinity norms now / bisection", float(k_new),
             f"/ {k_old}"),
            (f"design rd3 n={n}: |eps_min - bisection's| / eps_min (search rtol 1e-6)",
             abs(e1 - e0) / abs(e0), "rel"),
            (f"design rd3 n={n}: certified (now, bisection)",
             float(rec_new.spr.certified), f"/ {rec_old.spr.certified:d}"),
        ]
    t_new, rec_new = _cpu_design("rd1", P)
    t_old, rec_old = _cpu_design("rd1", P, {(_margins, "_siso_margins"): brent_siso_margins,
                                            (_margins, "_ChannelLoop"): _own_loop})
    a, b = _margin_values(rec_old), _margin_values(rec_new)
    diff = max((abs(a[k] - b[k]) / max(abs(a[k]), 1e-300) for k in a
                if np.isfinite(a[k]) and a[k] != b[k]), default=0.0)
    return [
        (f"design rd1 n={n}: per-crossover Brent margins (before) / now, CPU, same run",
         t_old / t_new, "x"),
        (f"design rd1 n={n}: max rel. margin difference vs per-crossover Brent", diff, "rel"),
        (f"design rd1 n={n}: certificate identical to the Brent-margins design",
         float(rec_old.spr.to_dict() == rec_new.spr.to_dict()), "bool"),
    ]


def _full_scan(solve_at, k: int) -> int:
    """The certificate's delta scan from the largest delta (every one solved): the baseline
    of :func:`~vfa.controller.design.rd_certificate._first_solvable`."""
    return 0


def _dense_response(self, omega, refine=True):
    return _loop_gain.freqresp_dense(self, omega)


def scaling(sizes=None) -> list[tuple[str, float, str]]:
    """Design-time scaling rows (module docstring)."""
    large = bool(os.environ.get("VFA_BENCH_LARGE"))
    rows: list[tuple[str, float, str]] = []
    for method, order in (("rd1", 0), ("rd3", 2)):
        ns = sizes if sizes is not None else tuple(sorted(
            set(SIZES) | {GOALS[method][0]} | (set(LARGE_SIZES) if large else set())))
        ts = []
        for n in ns:
            t, rec = _timed(method, vfa_like_plant(n, order=order))
            ts.append(t)
            rows.append((f"design {method} n={n} p=12, CPU (certified={rec.spr.certified})",
                         t, "s"))
            if method == "rd1" and n in BASELINE_SIZES:
                fast, cond = _loop_gain.LoopGain._response, _schur.MODAL_MAX_COND
                _loop_gain.LoopGain._response = _dense_response
                _schur.MODAL_MAX_COND = 0.0  # no modal search grids either
                try:
                    t0, rec0 = _timed(method, vfa_like_plant(n, order=order))
                finally:
                    _loop_gain.LoopGain._response = fast
                    _schur.MODAL_MAX_COND = cond
                a, b = _margin_values(rec0), _margin_values(rec)
                diff = max((abs(a[k] - b[k]) / max(abs(a[k]), 1e-300) for k in a
                            if np.isfinite(a[k]) and a[k] != b[k]), default=0.0)
                same = rec0.spr.to_dict() == rec.spr.to_dict() if hasattr(rec.spr, "to_dict") \
                    else rec0.spr == rec.spr
                rows += [
                    (f"design rd1 n={n}: dense-solve margins (before) / now, same run",
                     t0 / t, "x"),
                    (f"design rd1 n={n}: certificate identical to the dense-solve design",
                     float(same), "bool"),
                    (f"design rd1 n={n}: max rel. margin difference vs dense solve", diff, "rel"),
                ]
            if n in SEARCH_BASELINE_SIZES and (n <= max(SIZES) or large):
                rows += _baseline_rows(method, n, vfa_like_plant(n, order=order))
        k = fit_exponent(ns[-3:], ts[-3:])
        rows.append((f"design {method}: fitted exponent t ~ n^k over n={list(ns[-3:])}", k,
                     ""))
        rows += goal_rows(method, dict(zip(ns, ts, strict=True)))
    return rows


def _grid_file(tmp: Path) -> Path:
    p = Path("out/trim_grid.json")
    if p.exists():
        return p
    m = build_model("thesis")
    return write_trim_grid(tmp / "trim_grid.json", m, trim_grid(m))


def _vfa_cmd() -> list[str]:
    exe = Path(sys.executable).with_name("vfa")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "vfa.sim.cli"]


def run() -> list[tuple[str, float, str]]:
    """``[(label, value, unit), ...]`` for ``make bench``."""
    rows: list[tuple[str, float, str]] = []
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        grid = _grid_file(tmp)
        for label, extra in (("default BLAS threads", {}),
                             ("OPENBLAS_NUM_THREADS=1", {"OPENBLAS_NUM_THREADS": "1",
                                                         "OMP_NUM_THREADS": "1"})):
            out = tmp / label.replace(" ", "_").replace("=", "")
            env = {**os.environ, **extra}
            t0 = time.perf_counter()
            res = subprocess.run([*_vfa_cmd(), "tables", "--grid", str(grid), "--out",
                                  str(out), "--quiet"], env=env, capture_output=True,
                                 text=True)
            wall = time.perf_counter() - t0
            if res.returncode != 0:
                rows.append((f"vfa tables ({label}) FAILED: {res.stderr.strip()[:80]}",
                             wall, "s"))
                continue
            doc = json.loads((out / "tables.json").read_text())
            n = sum(len(p["designs"]) for p in doc["points"])
            ok = sum(1 for p in doc["points"] for d in p["designs"].values()
                     if d["spr"]["certified"])
            rows.append((f"vfa tables, default grid, wall time ({label})", wall, "s"))
            rows.append((f"vfa tables ({label}): certified designs", float(ok), f"of {n}"))
    return rows + scaling()


if __name__ == "__main__":  # pragma: no cover
    for label, value, unit in run():
        print(f"{label:<60s} {value:12.4g} {unit}")
