"""Run figures written to PNG (Agg): the saving layer over :mod:`vfa.sim.figures.run_figures`.

* :func:`plot_tracking` - Figs. 4-5, 5-1, 6-1, 6-6: tracked outputs with their commands,
  shaded command segments and settled windows, each run's verdict in the title;
* :func:`plot_surfaces` - actuator deflections, effective surfaces, rates;
* :func:`plot_parameters` - adaptive parameter block norms (Figs. 4-6a, 5-2, 6-2);
* :func:`plot_sweep` - Fig. 6-7 MMSTD sweep;
* :func:`plot_run` - tracking, surfaces and (per adaptive run) parameters into a directory,
  file names ``<stem>_tracking.png``, ``<stem>_surfaces.png`` and
  ``fig<N>_<stem>_<controller>_parameters.png`` (``N`` the thesis figure, e.g. 6-2).

Examples
--------
>>> import matplotlib
>>> matplotlib.get_backend().lower()  # doctest: +SKIP
'agg'
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from vfa.sim.figures.figure_style import figure_stem, save, thesis_figure
from vfa.sim.figures.run_figures import (
    parameters_figure,
    surfaces_figure,
    sweep_figure,
    tracking_figure,
)
from vfa.sim.loop.simulate import SimResult

__all__ = ["plot_tracking", "plot_surfaces", "plot_parameters", "plot_sweep", "plot_run"]


def plot_tracking(runs: Sequence[SimResult], path: Path, title: str = "") -> Path:
    """Tracked outputs and commands of one or more runs (same scenario)."""
    return save(tracking_figure(runs, title), path)


def plot_surfaces(runs: Sequence[SimResult], path: Path, title: str = "") -> Path:
    """Actuator deflections, effective surfaces and rates per channel."""
    return save(surfaces_figure(runs, title), path)


def plot_parameters(res: SimResult, path: Path, title: str = "") -> Path | None:
    """Adaptive parameter block norms of one run (None when it has none)."""
    if res.params.size == 0 or res.params.shape[1] == 0:
        return None
    return save(parameters_figure([res], title=title), path)


def plot_sweep(points: Sequence, path: Path, title: str = "") -> Path:
    """Fig. 6-7: MMSTD of eta and delta_a against the disturbance frequency."""
    return save(sweep_figure(points, title), path)


def plot_run(runs: Sequence[SimResult], out_dir: Path, prefix: str = "") -> list[Path]:
    """Tracking, surfaces and (per adaptive run) parameter figures into ``out_dir``."""
    out_dir = Path(out_dir)
    stem = prefix or runs[0].scenario.name
    paths = [plot_tracking(runs, out_dir / f"{stem}_tracking.png"),
             plot_surfaces(runs, out_dir / f"{stem}_surfaces.png")]
    number = thesis_figure(runs[0].scenario.figure, "parameters")
    for r in runs:
        name = figure_stem(number, f"{stem}_{r.controller_name}_parameters")
        p = plot_parameters(r, out_dir / f"{name}.png")
        if p is not None:
            paths.append(p)
    return paths
