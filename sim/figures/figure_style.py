"""Common rules of every figure (Agg backend): thesis numbers, one legend per panel, saving.

* **Thesis numbers.** :func:`thesis_figure` maps a scenario's figure (``4-5b``, ``5-1a``,
  ``6-1c``, ``6-6``) and a figure kind (``tracking``, ``parameters``, ``snapshots``, ``vz``,
  ``spectrum``) to the thesis figure it is the counterpart of (``4-6a``, ``5-2``, ``6-5``,
  ``6-4``, ``6-3``); titles start with ``Fig. N`` and file names with ``figN_``.
* **Legends.** :func:`legend` adds one legend to a panel that has labelled artists.
* **Lines.** :data:`RUN_STYLES`: runs drawn over each other differ in colour, dash and width
  (the first is widest, so a later trace never hides it).
* **Saving.** :func:`save` fits every text inside the figure (wrapping titles, e.g. the
  tracking figure's verdict lines), writes a PNG and closes the figure.

Examples
--------
>>> thesis_figure("6-1b", "parameters"), thesis_figure("4-5b", "snapshots")
('6-2', '4-6b')
>>> thesis_figure("6-6", "snapshots") is None
True
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from vfa.model.figure_fit import fit_texts  # noqa: E402

__all__ = ["thesis_figure", "figure_stem", "legend", "save", "RUN_STYLES", "run_style",
           "controller_label", "plt", "fit_texts"]

#: Per figure kind: the scenario's figure family -> the thesis figure of that kind.
_COUNTERPARTS = {
    "parameters": {"4-5": "4-6a", "5-1": "5-2", "6-1": "6-2"},
    "snapshots": {"4-5": "4-6b", "5-1": "5-3", "6-1": "6-5"},
    "vz": {"6-1": "6-4"},
    "spectrum": {"6-1": "6-3"},
}
#: (dash, line width) of the runs of one figure, in order.
RUN_STYLES = (("-", 2.2), ("--", 1.6), (":", 1.6), ("-.", 1.3), ((0, (5, 1, 1, 1)), 1.1))


def thesis_figure(scenario_figure: str, kind: str) -> str | None:
    """The thesis figure of ``kind`` for a scenario of figure ``scenario_figure`` (module
    docstring); ``tracking`` and ``surfaces`` are the scenario's own figure.

    Raises
    ------
    ValueError
        Unknown ``kind``.
    """
    if kind in ("tracking", "surfaces"):
        return scenario_figure or None
    if kind not in _COUNTERPARTS:
        raise ValueError(f"unknown figure kind {kind!r}; known: tracking, surfaces, "
                         f"{', '.join(_COUNTERPARTS)}")
    return _COUNTERPARTS[kind].get(scenario_figure[:3]) if scenario_figure else None


def figure_stem(number: str | None, stem: str) -> str:
    """``fig<number>_<stem>`` (``stem`` alone when there is no number or it starts with it).

    Examples
    --------
    >>> figure_stem("6-2", "fig6-1b_rd3_parameters"), figure_stem("6-1b", "fig6-1b_tracking")
    ('fig6-2_fig6-1b_rd3_parameters', 'fig6-1b_tracking')
    """
    if not number or stem.startswith(f"fig{number}"):
        return stem
    return f"fig{number}_{stem}"


def controller_label(name: str) -> str:
    """Legend text of a controller: ``rd3+sched`` -> ``rd3 (gain-scheduled in eta)``."""
    kind, _, rest = name.partition("+")
    return f"{kind} (gain-scheduled in eta)" if rest == "sched" else name


def run_style(i: int) -> dict:
    """Keyword arguments of the ``i``-th run's line (:data:`RUN_STYLES`, colour ``C<i>``)."""
    ls, lw = RUN_STYLES[i % len(RUN_STYLES)]
    return {"color": f"C{i % 10}", "ls": ls, "lw": lw, "alpha": 0.9}


def legend(ax: Axes, **kwargs) -> None:
    """One legend on ``ax`` when it has labelled artists (small font, best location)."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, fontsize=7, loc=kwargs.pop("loc", "best"), **kwargs)


def save(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG to ``path`` (parents created) and close it; every title, label
    and legend is made to fit inside the figure first (:func:`vfa.model.figure_fit.fit_texts`:
    wrapped, the axes moved below a grown suptitle)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fit_texts(fig)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
