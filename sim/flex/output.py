"""Files written by ``vfa flex workflow``: timing, summary, the design and its plant, figures.

* ``timing.json``: seconds per stage (``model_build``, ``model_trim``, ``model_linearize``,
  ``reduction``, ``selection``, ``design``, ``certificate``, ``analysis``, ``closed_loop``...);
* ``summary.json``: :meth:`~.workflow.WorkflowResult.summary`;
* ``design_rd1.json``: the certified rd1 record (the ``vfa design`` format, content hash:
  ``vfa codegen --design`` and ``vfa sim --design`` read it);
* ``plant_reduced.json``: the augmented reduced design plant (PLANT.json, (4.5));
* ``fig4_7_sigma.png``, ``fig4_8_poles_zeros.png``, ``fig4_9_gang_of_six.png`` (and the
  closed-loop figure when stage 6 ran).

Every JSON file carries ``meta`` with the configuration, the code version and a content hash.

Examples
--------
>>> from vfa.sim.flex.output import WRITTEN
>>> "timing.json" in WRITTEN
True
"""

from __future__ import annotations

from pathlib import Path

from vfa.controller.plants.plant import to_jsonable
from vfa.model.provenance import code_version, content_hash, write_json_atomic

from .plots import plot_workflow
from .workflow import WorkflowResult

__all__ = ["WRITTEN", "write_workflow", "with_meta"]

WRITTEN = ("timing.json", "summary.json", "design_rd1.json", "plant_reduced.json")


def with_meta(body: dict, config: dict) -> dict:
    """``body`` with ``meta = {config, code_version, content_hash(body)}``."""
    body = to_jsonable(body)
    return {**body, "meta": {"config": to_jsonable(config),
                             "code_version": code_version("vfa.sim.flex"),
                             "content_hash": content_hash(body)}}


def write_workflow(res: WorkflowResult, out: str | Path, plots: bool = True) -> list[Path]:
    """Write the files of the module docstring; returns their paths."""
    out = Path(out)
    cfg = res.config.as_dict()
    paths = [write_json_atomic(out / "timing.json", with_meta({"timing": res.timing}, cfg)),
             write_json_atomic(out / "summary.json", with_meta(res.summary(), cfg))]
    if res.design is not None:
        paths.append(write_json_atomic(out / "design_rd1.json",
                                       with_meta(res.design.to_dict(), cfg)))
        paths.append(write_json_atomic(out / "plant_reduced.json",
                                       res.design.plant.to_dict()))
    if plots:
        paths += plot_workflow(res, out)
    return paths
