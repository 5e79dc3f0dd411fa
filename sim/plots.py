"""Figures in the style of the thesis (matplotlib, Agg backend).

* :func:`plot_tracking` - Figs. 4-5, 5-1, 6-1: tracked outputs (eta in deg, A_z in ft/s^2)
  with their commands, one line per controller;
* :func:`plot_surfaces` - actuator deflections (deg, incl. trim) and rates (deg/s);
* :func:`plot_parameters` - adaptive parameter trajectories (Figs. 4-12, 5-2, 6-2);
* :func:`plot_run` - all three for one or more runs into a directory.

Examples
--------
>>> import matplotlib
>>> matplotlib.get_backend().lower()  # doctest: +SKIP
'agg'
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .simulate import SimResult  # noqa: E402

__all__ = ["plot_tracking", "plot_surfaces", "plot_parameters", "plot_run"]

_LABEL = {"eta": r"$\eta$ (deg)", "Az": r"$A_z$ (ft/s$^2$)"}


def _z_report(res: SimResult, i: int) -> tuple[np.ndarray, np.ndarray]:
    name = res.plant.z_names[i]
    z, zc = res.z[:, i], res.z_cmd[:, i]
    if name == "eta":
        off = res.scenario.plant.eta0_deg
        return np.degrees(z) + off, np.degrees(zc) + off
    return z, zc


def plot_tracking(runs: Sequence[SimResult], path: Path, title: str = "") -> Path:
    """Tracked outputs and commands of one or more runs (same scenario)."""
    first = max(runs, key=lambda r: r.t_end)  # the longest run carries the whole command
    nz = len(first.plant.z_names)
    fig, axes = plt.subplots(nz, 1, figsize=(8, 2.6 * nz), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        _, zc = _z_report(first, i)
        ax.plot(first.t, zc, "k--", lw=1.2, label="command")
        for r in runs:
            z, _ = _z_report(r, i)
            lab = r.controller_name + (" (diverged)" if r.diverged else "")
            ax.plot(r.t, z, lw=1.0, label=lab)
        ax.set_ylabel(_LABEL.get(first.plant.z_names[i], first.plant.z_names[i]))
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title or f"{first.scenario.name}: tracking")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_surfaces(runs: Sequence[SimResult], path: Path, title: str = "") -> Path:
    """Actuator deflections (absolute, deg) and rates (deg/s) per channel."""
    first = runs[0]
    m = first.plant.m
    trim = np.degrees(first.plant.trim_deflections)
    fig, axes = plt.subplots(2, m, figsize=(5 * m, 5), sharex=True, squeeze=False)
    for j in range(m):
        for r in runs:
            axes[0, j].plot(r.t, np.degrees(r.delta[:, j]) + trim[j], lw=1.0,
                            label=r.controller_name)
            axes[1, j].plot(r.t, np.degrees(r.delta_rate[:, j]), lw=1.0)
        name = first.plant.u_names[j]
        axes[0, j].set_ylabel(f"{name} deflection (deg)")
        axes[1, j].set_ylabel(f"{name} rate (deg/s)")
        axes[1, j].set_xlabel("time (s)")
        for ax in axes[:, j]:
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    fig.suptitle(title or f"{first.scenario.name}: surfaces")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_parameters(res: SimResult, path: Path, title: str = "") -> Path | None:
    """Adaptive parameter trajectories of one run (None when it has none)."""
    if res.params.size == 0 or res.params.shape[1] == 0:
        return None
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(res.t, res.params, lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("adaptive parameters")
    ax.grid(True, alpha=0.3)
    ax.set_title(title or f"{res.scenario.name}: {res.controller_name} parameters")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_sweep(points: Sequence, path: Path, title: str = "") -> Path:
    """Fig. 6-7: MMSTD of eta and delta_a against the disturbance frequency, one line per
    sigma (:class:`vfa.sim.sweep.SweepPoint`); runs that left the envelope are marked x."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for sigma in sorted({p.sigma for p in points}):
        pts = sorted((p for p in points if p.sigma == sigma), key=lambda p: p.frequency_rad_s)
        w = np.array([p.frequency_rad_s for p in pts])
        for ax, key in zip(axes, ("mmstd_eta_deg", "mmstd_delta_a_deg"), strict=True):
            v = np.array([getattr(p, key) for p in pts])
            line, = ax.plot(w, v, "o-", lw=1.0, ms=4, label=f"sigma = {sigma:g}")
            bad = np.array([p.diverged for p in pts])
            if bad.any():
                ax.plot(w[bad], v[bad], "x", color=line.get_color(), ms=9,
                        label=f"sigma = {sigma:g}: left the envelope")
    axes[0].set_ylabel("MMSTD eta (deg)")
    axes[1].set_ylabel("MMSTD delta_a (deg)")
    axes[1].set_xlabel("disturbance frequency (rad/s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title or "sinusoidal disturbance sweep (Fig. 6-7)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_run(runs: Sequence[SimResult], out_dir: Path, prefix: str = "") -> list[Path]:
    """Tracking, surfaces and (per adaptive run) parameter figures into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = prefix or runs[0].scenario.name
    paths = [plot_tracking(runs, out_dir / f"{stem}_tracking.png"),
             plot_surfaces(runs, out_dir / f"{stem}_surfaces.png")]
    for r in runs:
        p = plot_parameters(r, out_dir / f"{stem}_{r.controller_name}_parameters.png")
        if p is not None:
            paths.append(p)
    return paths
