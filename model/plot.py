"""Plots of a trim grid: trim values and eigenvalues vs dihedral (cf. Gibson Figs. 6-7).

Examples
--------
>>> from vfa.model.grid import load_trim_grid  # doctest: +SKIP
>>> plot_trim_grid(load_trim_grid("out/trim_grid.json"), "out/plots")  # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .dynamics import INPUT_NAMES, X  # noqa: E402
from .figure_fit import fit_texts  # noqa: E402
from .grid import TrimGridFile  # noqa: E402


def _save(fig, path: Path) -> Path:
    tmp = path.with_name("." + path.name + ".tmp.png")
    fit_texts(fig)
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def plot_trim_grid(grid: TrimGridFile, out_dir: str | os.PathLike) -> list[Path]:
    """Write ``trim_values.png`` and ``eigenvalues.png`` into ``out_dir``.

    Parameters
    ----------
    grid : TrimGridFile
        From :func:`vfa.model.grid.load_trim_grid`.
    out_dir : path

    Returns
    -------
    list of Path
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rates = sorted({r.etadot0_deg_s for r in grid.points})
    variant = grid.meta.get("variant", "?")

    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), sharex=True)
    names = ("alpha",) + INPUT_NAMES
    for ax, name in zip(axes.ravel(), names, strict=True):
        for rate in rates:
            pts = sorted((r for r in grid.points if r.etadot0_deg_s == rate),
                         key=lambda r: r.eta0_deg)
            eta = [r.eta0_deg for r in pts]
            if name == "alpha":
                val = [math.degrees(r.x0[X["alpha"]]) for r in pts]
            else:
                k = INPUT_NAMES.index(name)
                val = [r.u0[k] if name == "T" else math.degrees(r.u0[k]) for r in pts]
            ax.plot(eta, val, "o-", ms=3, label=f"{rate:g} deg/s")
        ax.set_title(f"{name} ({'lbf' if name == 'T' else 'deg'})")
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("eta0 (deg)")
    axes[0, 0].legend(title="etadot0", fontsize=7)
    fig.suptitle(f"VFA trim values vs dihedral ({variant} variant)")
    fig.tight_layout()
    paths = [_save(fig, out / "trim_values.png")]

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5))
    eq = sorted((r for r in grid.points if r.etadot0_deg_s == 0.0) or grid.points,
                key=lambda r: r.eta0_deg)
    etas = np.array([r.eta0_deg for r in eq])
    eigs = np.array([r.eigenvalues for r in eq])
    sc = None
    for j in range(eigs.shape[1]):
        sc = ax1.scatter(eigs[:, j].real, eigs[:, j].imag, c=etas, cmap="viridis", s=14)
    ax1.axvline(0.0, color="k", lw=0.6)
    ax1.set_xlabel("Re (1/s)")
    ax1.set_ylabel("Im (rad/s)")
    ax1.set_title("eigenvalues of A6 (etadot0 = 0)")
    if sc is not None:
        fig.colorbar(sc, ax=ax1, label="eta0 (deg)")
    for name in ("short_period", "phugoid", "dihedral_fast", "dihedral_slow"):
        re = []
        for r in eq:
            md = [d for d in r.modes if d["name"] == name]
            re.append(md[0]["eigenvalues"][0][0] if md else np.nan)
        ax2.plot(etas, re, "o-", ms=3, label=name)
    ax2.axhline(0.0, color="k", lw=0.6)
    ax2.set_yscale("symlog", linthresh=0.01)
    ax2.set_xlabel("eta0 (deg)")
    ax2.set_ylabel("real part (1/s)")
    ax2.set_title("mode real parts vs dihedral")
    ax2.legend(fontsize=8)
    ax2.grid(True, alpha=0.3)
    fig.suptitle(f"VFA eigenvalues vs dihedral ({variant} variant)")
    fig.tight_layout()
    paths.append(_save(fig, out / "eigenvalues.png"))
    return paths
