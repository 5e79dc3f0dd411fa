"""Campaign plots: success map, settled-error histograms, worst-run trajectories.

* ``success_map.png`` - success fraction of the judged runs (not-judged runs and
  infrastructure failures left out, :func:`~.results.outcome`) over the two most varied
  numeric parameters
  (:func:`most_varied`), one heat-map panel per controller, bins logarithmic for
  log-distributed parameters; empty bins grey; spec regions drawn as boxes. With a single
  varied parameter: success fraction per bin, one line per controller.
* ``settled_error_hist.png`` - histogram of ``settled_error_rel`` (settled error as a
  fraction of the command step; success threshold 0.05 dashed), per controller; runs that
  diverged or did not finish are counted in the legend.
* ``worst_runs.png`` - the worst failing runs (round-robin over controllers: the worst of
  each first) re-simulated with logging (tracked outputs and commands against time), when
  the runner can log (the vfa simulator).

Examples
--------
>>> rows = [{"a": float(i), "b": float(i % 3), "c": 1.0} for i in range(9)]
>>> most_varied(rows, ["c", "b", "a"])
['a', 'b']
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .spec import CampaignSpec
from .watchdog import call_with_timeout

__all__ = ["most_varied", "write_plots"]


def _numeric(rows: list[dict], col: str) -> np.ndarray:
    vals = []
    for r in rows:
        v = r.get(col)
        vals.append(float(v) if isinstance(v, int | float) and not isinstance(v, bool)
                    else math.nan)
    return np.asarray(vals)


def most_varied(rows: list[dict], names: list[str], k: int = 2) -> list[str]:
    """The ``k`` numeric parameters with the most distinct values (ties: given order)."""
    scored = []
    for i, n in enumerate(names):
        v = _numeric(rows, n)
        v = v[np.isfinite(v)]
        nd = len(np.unique(v))
        if nd > 1:
            scored.append((-min(nd, 50), i, n))
    return [n for _, _, n in sorted(scored)[:k]]


def _edges(v: np.ndarray, log: bool, nbins: int) -> np.ndarray:
    u = np.unique(v[np.isfinite(v)])
    if len(u) <= nbins:  # grid-like: one bin per value
        mids = np.sqrt(u[:-1] * u[1:]) if log and u.min() > 0 else 0.5 * (u[:-1] + u[1:])
        lo = u[0] ** 2 / mids[0] if log and u.min() > 0 else u[0] - (mids[0] - u[0])
        hi = u[-1] ** 2 / mids[-1] if log and u.min() > 0 else u[-1] + (u[-1] - mids[-1])
        return np.concatenate([[lo], mids, [hi]])
    if log and u.min() > 0:
        return np.geomspace(u.min(), u.max() * (1 + 1e-12), nbins + 1)
    return np.linspace(u.min(), u.max() + 1e-12 * max(1.0, abs(u.max())), nbins + 1)


def _is_log(spec: CampaignSpec, name: str) -> bool:
    try:
        return spec.distribution(name).log_scale
    except KeyError:
        return False


def _save(fig: Any, path: Path) -> None:
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)


def _plain_log_ticks(axis: Any) -> None:
    import matplotlib.ticker as mt

    axis.set_major_formatter(mt.FormatStrFormatter("%g"))
    axis.set_minor_formatter(mt.FormatStrFormatter("%g"))
    axis.set_tick_params(which="minor", labelsize=6)


def success_map(out_dir: Path, spec: CampaignSpec, rows: list[dict], nbins: int | None = None
                ) -> str | None:
    """Write ``success_map.png``; return its name (None when no parameter varies).

    ``nbins`` per axis defaults to ``sqrt(runs per controller / 5)`` clipped to 4..15
    (about five runs per cell).
    """
    if nbins is None:
        per = max(1, len(rows) // max(1, len(spec.controllers)))
        nbins = int(min(15, max(4, round(math.sqrt(per / 5)))))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .results import JUDGED, row_outcome

    rows = [r for r in rows if row_outcome(r) in JUDGED]
    names = [n for n in spec.parameter_names if n != "noise.seed"]
    # a parameter colliding with a metric name is stored as param.<name>
    cols = {n: (f"param.{n}" if rows and f"param.{n}" in rows[0] else n) for n in names}
    rows = [{**r, **{n: r.get(c) for n, c in cols.items()}} for r in rows]
    axes_names = most_varied(rows, names, 2)
    if not axes_names:
        return None
    ctrls = list(spec.controllers)
    if len(axes_names) == 1:
        (px,) = axes_names
        x = _numeric(rows, px)
        ex = _edges(x, _is_log(spec, px), nbins)
        fig, ax = plt.subplots(figsize=(7, 4))
        for c in ctrls:
            sel = np.array([r["controller"] == c for r in rows])
            succ = np.array([bool(r.get("success")) for r in rows])
            idx = np.clip(np.searchsorted(ex, x[sel], side="right") - 1, 0, len(ex) - 2)
            frac = [succ[sel][idx == b].mean() if np.any(idx == b) else np.nan
                    for b in range(len(ex) - 1)]
            mids = np.sqrt(ex[:-1] * ex[1:]) if _is_log(spec, px) else 0.5 * (ex[:-1] + ex[1:])
            ax.plot(mids, frac, "o-", label=c)
        if _is_log(spec, px):
            ax.set_xscale("log")
            _plain_log_ticks(ax.xaxis)
        ax.set_xlabel(px)
        ax.set_ylabel("success fraction")
        ax.set_ylim(-0.05, 1.05)
        ax.legend()
        ax.set_title(f"{spec.name}: success fraction ({len(rows)} runs)")
    else:
        px, py = axes_names
        x, y = _numeric(rows, px), _numeric(rows, py)
        lx, ly = _is_log(spec, px), _is_log(spec, py)
        ex, ey = _edges(x, lx, nbins), _edges(y, ly, nbins)
        fig, axs = plt.subplots(1, len(ctrls), figsize=(4.2 * len(ctrls) + 1.2, 4.0),
                                squeeze=False, constrained_layout=True)
        im = None
        for ax, c in zip(axs[0], ctrls, strict=True):
            sel = np.array([r["controller"] == c for r in rows])
            succ = np.array([bool(r.get("success")) for r in rows], dtype=float)[sel]
            ok = np.isfinite(x[sel]) & np.isfinite(y[sel])
            tot, _, _ = np.histogram2d(x[sel][ok], y[sel][ok], bins=[ex, ey])
            win, _, _ = np.histogram2d(x[sel][ok], y[sel][ok], bins=[ex, ey],
                                       weights=succ[ok])
            with np.errstate(invalid="ignore", divide="ignore"):
                frac = np.where(tot > 0, win / np.maximum(tot, 1), np.nan)
            cmap = matplotlib.colormaps["RdYlGn"].with_extremes(bad="0.8")
            im = ax.pcolormesh(ex, ey, np.ma.masked_invalid(frac.T), cmap=cmap, vmin=0, vmax=1)
            for reg in spec.regions:
                b = {n: (lo, hi) for n, lo, hi in reg.bounds}
                if px in b and py in b:
                    (x0, x1), (y0, y1) = b[px], b[py]
                    ax.add_patch(matplotlib.patches.Rectangle(
                        (x0, y0), x1 - x0, y1 - y0, fill=False, lw=1.5, ls="--", ec="k"))
                    ax.text(x0, y1, reg.name, fontsize=7, va="bottom")
            if lx:
                ax.set_xscale("log")
                _plain_log_ticks(ax.xaxis)
            if ly:
                ax.set_yscale("log")
                _plain_log_ticks(ax.yaxis)
            n_ok = int(succ.sum())
            ax.set_title(f"{c}: {n_ok}/{int(sel.sum())} succeed")
            ax.set_xlabel(px)
        axs[0][0].set_ylabel(py)
        fig.colorbar(im, ax=axs[0].tolist(), label="success fraction")
        fig.suptitle(f"{spec.name}: success map")
    path = out_dir / "success_map.png"
    _save(fig, path)
    plt.close(fig)
    return path.name


def settled_error_hist(out_dir: Path, spec: CampaignSpec, rows: list[dict]) -> str:
    """Write ``settled_error_hist.png``; return its name."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    allv = np.array([r.get("settled_error_rel") for r in rows
                     if isinstance(r.get("settled_error_rel"), float)
                     and math.isfinite(r["settled_error_rel"]) and r["settled_error_rel"] > 0])
    if allv.size:
        lo, hi = max(allv.min(), 1e-6), max(allv.max(), 1e-5)
        bins = np.geomspace(lo / 1.01, hi * 1.01, 40)
    else:
        bins = np.geomspace(1e-4, 10, 40)
    for c in spec.controllers:
        rs = [r for r in rows if r["controller"] == c]
        v = np.array([r["settled_error_rel"] for r in rs
                      if isinstance(r.get("settled_error_rel"), float)
                      and math.isfinite(r["settled_error_rel"])])
        v = np.clip(v, bins[0], bins[-1])
        n_bad = len(rs) - len(v)
        ax.hist(v, bins=bins, histtype="step", lw=1.5,
                label=f"{c} (diverged/failed to finish: {n_bad})")
    ax.axvline(0.05, color="k", ls="--", lw=1, label="success threshold 0.05")
    ax.set_xscale("log")
    ax.set_xlabel("settled error / command step (max over channels)")
    ax.set_ylabel("runs")
    ax.legend(fontsize=7, loc="upper left", framealpha=0.8)
    ax.set_title(f"{spec.name}: settled tracking error")
    path = out_dir / "settled_error_hist.png"
    _save(fig, path)
    plt.close(fig)
    return path.name


def worst_trajectories(out_dir: Path, spec: CampaignSpec, rows: list[dict], runner: str,
                       k: int = 3, stream: TextIO | None = None,
                       context: dict | None = None) -> str | None:
    """Re-simulate the ``k`` worst failing runs with logging; write ``worst_runs.png``."""
    from .adapter import DEFAULT_RUNNER, trajectory
    from .report import severity_key
    from .results import row_outcome

    if runner != DEFAULT_RUNNER or k <= 0:
        return None
    failing = [r for r in sorted(rows, key=severity_key) if row_outcome(r) == "failure"]
    # round-robin over controllers: the worst failing run of each, then the next ...
    per = {c: [r for r in failing if r["controller"] == c] for c in spec.controllers}
    bad: list[dict] = []
    depth = 0
    while len(bad) < k and any(len(v) > depth for v in per.values()):
        bad += [v[depth] for v in per.values() if len(v) > depth][: k - len(bad)]
        depth += 1
    if not bad:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    logged = []
    for r in bad:
        params = {}
        for n in [*spec.parameter_names, "noise.seed"]:
            for col in (f"param.{n}", n):
                if col in r:
                    params[n] = r[col]
        try:
            res = call_with_timeout(
                lambda r=r, params=params: trajectory(spec.scenario, params, r["controller"],
                                                      backend=spec.backend, context=context),
                spec.timeout)
        except Exception as exc:  # noqa: BLE001 - a plot must not sink the campaign
            # (RunTimeout included)
            if stream is not None:
                print(f"vfa campaign: could not re-simulate run {r['run']} "
                      f"({r['controller']}): {exc}", file=stream)
            continue
        logged.append((r, res))
    if not logged:
        return None
    n_ch = max(np.asarray(res.z).shape[1] for _, res in logged)
    fig, axs = plt.subplots(len(logged), n_ch, figsize=(6 * n_ch, 2.6 * len(logged)),
                            squeeze=False, constrained_layout=True)
    for i, (r, res) in enumerate(logged):
        names = list(getattr(res.scenario, "tracked", [f"z{j}" for j in range(n_ch)]))
        for j in range(n_ch):
            ax = axs[i][j]
            z, zc = np.asarray(res.z)[:, j], np.asarray(res.z_cmd)[:, j]
            if names[j] == "eta_deg":
                z, zc = np.degrees(z), np.degrees(zc)
            ax.plot(res.t, zc, "k--", lw=1, label="command")
            ax.plot(res.t, z, lw=1.2, label="response")
            ax.set_ylabel({"eta_deg": "eta - eta0 [deg]", "az": "A_z [ft/s^2]"}.get(
                names[j], names[j]))
            pv = ", ".join(f"{n}={v:.3g}" for n, v in r.items()
                           if n in spec.parameter_names and isinstance(v, float))
            ax.set_title(f"run {r['run']} {r['controller']} [{r['status']}] {pv}", fontsize=8)
            if i == len(logged) - 1:
                ax.set_xlabel("t [s]")
    axs[0][0].legend(fontsize=7)
    path = out_dir / "worst_runs.png"
    _save(fig, path)
    plt.close(fig)
    return path.name


def write_plots(out_dir: Path, spec: CampaignSpec, rows: list[dict], *, runner: str,
                resimulate_worst: int = 3, stream: TextIO | None = None,
                context: dict | None = None) -> list[str]:
    """Write all plots; return the file names written."""
    from .payoff_plot import payoff_map

    out = []
    for name in (success_map(out_dir, spec, rows), payoff_map(out_dir, spec, rows),
                 settled_error_hist(out_dir, spec, rows),
                 worst_trajectories(out_dir, spec, rows, runner, resimulate_worst, stream,
                                    context)):
        if name:
            out.append(name)
    return out
