"""``payoff_map.png``: every sample of a campaign placed over the two most varied sampled
parameters, one panel per adaptive law, coloured by its payoff class
(:func:`~.payoff.classify`: kept, harm, rescue, missed, beyond, lost, open, outside, not
judged). With one varied parameter the second axis is the sample index.

Examples
--------
>>> sorted(COLOURS) == sorted(CLASSES)
True
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .payoff import CLASSES, laws_of, per_sample
from .plots import _is_log, _numeric, _plain_log_ticks, _save, most_varied
from .spec import CampaignSpec

__all__ = ["COLOURS", "payoff_map"]

#: Colour of each class (good: greens/blue, bad: reds, undecided: greys).
COLOURS = {"kept": "#1a9850", "harm": "#d73027", "rescue": "#4575b4", "missed": "#fdae61",
           "beyond": "#74add1", "lost": "#7f3b08", "open_ok": "#a6d96a", "open_fail": "#f46d43",
           "outside": "#999999", "not_judged": "#dddddd"}


def payoff_map(out_dir: Path, spec: CampaignSpec, rows: list[dict]) -> str | None:
    """Write ``payoff_map.png``; return its name (None: no baseline, no adaptive law or no
    varied parameter)."""
    ctrls = list(spec.controllers)
    laws = laws_of(ctrls)
    if "baseline" not in ctrls or not laws:
        return None
    names = [n for n in spec.parameter_names if n != "noise.seed"]
    base = [r for r in rows if r["controller"] == "baseline"]
    cols = {n: (f"param.{n}" if base and f"param.{n}" in base[0] else n) for n in names}
    base = [{**r, **{n: r.get(c) for n, c in cols.items()}} for r in base]
    axes = most_varied(base, names, 2)
    if not axes:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    where = {r["run"]: r for r in base}
    recs = per_sample(rows, ctrls)
    fig, axs = plt.subplots(1, len(laws), figsize=(4.6 * len(laws) + 1.6, 4.2), squeeze=False,
                            constrained_layout=True)
    for ax, law in zip(axs[0], laws, strict=True):
        mine = [r for r in recs if r["law"] == law and r["run"] in where]
        pts = [where[r["run"]] for r in mine]
        x = _numeric(pts, axes[0])
        y = _numeric(pts, axes[1]) if len(axes) > 1 else np.array([float(r["run"])
                                                                    for r in mine])
        for k in CLASSES:
            sel = np.array([r["class"] == k for r in mine], dtype=bool)
            if sel.any():
                ax.scatter(x[sel], y[sel], s=10, c=COLOURS[k], label=f"{k} {int(sel.sum())}",
                           edgecolors="none")
        if _is_log(spec, axes[0]):
            ax.set_xscale("log")
            _plain_log_ticks(ax.xaxis)
        if len(axes) > 1 and _is_log(spec, axes[1]):
            ax.set_yscale("log")
            _plain_log_ticks(ax.yaxis)
        ax.set_xlabel(axes[0])
        ax.set_ylabel(axes[1] if len(axes) > 1 else "sample")
        ax.set_title(f"{law} vs baseline / clairvoyant")
        ax.legend(fontsize=6, loc="best", markerscale=1.5)
    fig.suptitle(f"{spec.name}: where adaptation pays")
    path = Path(out_dir) / "payoff_map.png"
    _save(fig, path)
    plt.close(fig)
    return path.name
