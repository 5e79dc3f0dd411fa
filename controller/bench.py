"""Controller-layer benchmark: ``vfa tables`` on the default grid and design scaling.

:func:`run` uses ``out/trim_grid.json`` when it exists, else computes the default 25-point
grid with ``vfa.model`` (not timed), then times :func:`~vfa.controller.tables.build_tables`
(rd1, rd2, rd3 at every point = 75 certified designs; target < 10 s) and reports the
per-design share and how many designs certified (the build fails if any is not).

:func:`scaling` times ``rd1`` and ``rd3`` designs on VFA-like plants of growing size
(:func:`vfa_like_plant`: the rigid 4-state block plus lightly damped flexible modes,
``p = 12`` outputs, 2 inputs), fits the exponent of ``t ~ n^k`` over the largest three
sizes, and measures the same rd1 designs with the margins' frequency responses by one
dense solve per frequency (:func:`~vfa.controller.margins.freqresp_dense`, grids and
points: the margin code before issue 17) in the same run: their time ratio, whether the
certificates are identical and the largest relative difference of the margins.
``VFA_BENCH_LARGE=1`` adds n = 320, 640.

Examples
--------
>>> rows = run()  # doctest: +SKIP
>>> rows[1][1]  # doctest: +SKIP
75.0
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from vfa.model import build_model, trim_grid
from vfa.model.grid import write_trim_grid

from . import margins as _margins
from .actuated import actuated_plant
from .designs import DESIGNS
from .plant import Plant
from .tables import TABLE_DESIGNS  # noqa: F401  (registers rd2/rd3 in DESIGNS)

__all__ = ["run", "scaling", "vfa_like_plant", "fit_exponent"]

#: Plant sizes of :func:`scaling` (``VFA_BENCH_LARGE=1``: :data:`LARGE_SIZES` too).
SIZES = (20, 40, 80, 160)
LARGE_SIZES = (320, 640)
#: Sizes at which the dense-solve baseline is measured in the same run.
BASELINE_SIZES = (20, 40, 80)


def vfa_like_plant(n: int, p: int = 12, m: int = 2, order: int = 0, seed: int = 0) -> Plant:
    """A VFA-like design plant with ``n`` plant states (before actuators and integrators).

    A rigid longitudinal block (4 states) and ``(n - 4) // 2`` flexible modes at
    ``1..20`` rad/s with damping 0.01..0.05, weakly coupled (1 %), random input and output
    matrices (``p`` outputs, the first ``m`` tracked), actuators of ``order`` in front
    (0: rd1, 2: rd3) via :func:`~vfa.controller.actuated.actuated_plant`.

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
    t0 = time.perf_counter()
    rec = DESIGNS[method](P)
    return time.perf_counter() - t0, rec


def _dense_response(self, omega, refine=True):
    return _margins.freqresp_dense(self, omega)


def scaling(sizes=None) -> list[tuple[str, float, str]]:
    """Design-time scaling rows (module docstring)."""
    if sizes is None:
        sizes = SIZES + (LARGE_SIZES if os.environ.get("VFA_BENCH_LARGE") else ())
    rows: list[tuple[str, float, str]] = []
    for method, order in (("rd1", 0), ("rd3", 2)):
        ts = []
        for n in sizes:
            t, rec = _timed(method, vfa_like_plant(n, order=order))
            ts.append(t)
            rows.append((f"design {method} n={n} p=12 (certified={rec.spr.certified})", t, "s"))
            if method == "rd1" and n in BASELINE_SIZES:
                fast, cond = _margins.LoopGain._response, _margins.MODAL_MAX_COND
                _margins.LoopGain._response = _dense_response
                _margins.MODAL_MAX_COND = 0.0  # no modal search grids either
                try:
                    t0, rec0 = _timed(method, vfa_like_plant(n, order=order))
                finally:
                    _margins.LoopGain._response = fast
                    _margins.MODAL_MAX_COND = cond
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
        k = fit_exponent(sizes[-3:], ts[-3:])
        rows.append((f"design {method}: fitted exponent t ~ n^k over n={list(sizes[-3:])}", k,
                     ""))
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
