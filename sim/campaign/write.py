"""The write step of a campaign: the run table, the summary and the plots of one campaign.

:mod:`~.results` turns journal records into table rows and writes the table;
:mod:`~.report` and :mod:`~.plots` read those rows. This module calls the three in order,
so that none of them calls another's writer (the campaign package has no import circle).

Examples
--------
>>> import tempfile
>>> from pathlib import Path
>>> from vfa.sim.campaign.spec import parse_spec
>>> spec = parse_spec({"campaign": {"scenario": "none", "controllers": ["rd3"], "runs": 1,
...     "seed": 1, "backend": "python", "t_final": 1.0}, "parameters": {"actuator": {
...     "omega_n": {"dist": "uniform", "low": 1.0, "high": 2.0}}}})
>>> rec = {"run": 0, "controller": "rd3", "status": "ok", "message": "",
...     "params": {"actuator.omega_n": 1.5}, "metrics": {"success": True}, "wall_time": 0.1,
...     "worker": "w"}
>>> sorted(write_all(Path(tempfile.mkdtemp()), spec, [rec], runner="m:f", write_plots=False))
['report.md', 'runs.csv', 'runs.parquet', 'summary.json']
"""

from __future__ import annotations

from pathlib import Path
from typing import TextIO

from . import plots, report
from .payoff import write_payoff_table
from .payoff_plot import payoff_map
from .results import records_to_rows, write_table
from .spec import CampaignSpec

__all__ = ["write_all", "write_figures"]


def write_all(out_dir: Path, spec: CampaignSpec, records: list[dict], *, runner: str,
              backend_note: str = "", write_plots: bool = True, resimulate_worst: int = 3,
              stream: TextIO | None = None, context: dict | None = None) -> tuple[str, ...]:
    """Write the table, ``summary.json``, ``report.md``, ``payoff.parquet`` (when the
    campaign has a baseline and an adaptive law) and (optionally) the plots; return the
    file names."""
    rows = records_to_rows(records)
    files = [p.name for p in write_table(rows, out_dir)]
    summary = report.summarize(spec, rows, runner=runner, backend_note=backend_note)
    files.append(report.write_summary(summary, out_dir).name)
    files.append(report.write_markdown(summary, out_dir).name)
    pay = write_payoff_table(rows, list(spec.controllers), list(spec.parameter_names), out_dir)
    if pay is not None:
        files.append(pay.name)
    if write_plots:
        files += write_figures(out_dir, spec, rows, runner=runner,
                               resimulate_worst=resimulate_worst, stream=stream, context=context)
    return tuple(files)


def write_figures(out_dir: Path, spec: CampaignSpec, rows: list[dict], *, runner: str,
                  resimulate_worst: int = 3, stream: TextIO | None = None,
                  context: dict | None = None) -> list[str]:
    """Write every plot of a campaign (success map, payoff map, settled-error histogram,
    worst trajectories); return the file names written."""
    names = (plots.success_map(out_dir, spec, rows), payoff_map(out_dir, spec, rows),
             plots.settled_error_hist(out_dir, spec, rows),
             plots.worst_trajectories(out_dir, spec, rows, runner, resimulate_worst, stream,
                                      context))
    return [name for name in names if name]
