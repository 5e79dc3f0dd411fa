"""A campaign over ``Lambda*`` on Dask: the bank-to-turn runs of the full-order aircraft for a
list of actuator effectiveness values (thesis 4.3.2: a power surge ``Lambda* = 1.5``).

The closed loop of each law is built and compiled once in the parent
(:func:`vfa.sim.loop.compiled.loop_library`); ``Lambda*`` is a run-time parameter of the library
(``ri.p``), so the workers only load the shared object by path and run it
(:func:`.worker.run_library`: no CasADi graph, no compiler, no model on the workers). The parent
turns every worker output into a :class:`vfa.sim.loop.simulate.SimResult` and its
:func:`~.closed_loop.tracking_metrics`. The cluster is an embedded
``distributed.LocalCluster`` (one single-threaded worker process per ``workers``) or the
scheduler at ``scheduler``; ``workers=0`` runs in-process (no Dask).

Examples
--------
>>> lambda_grid("0.5, 1.5")
(0.5, 1.5)
"""

from __future__ import annotations

import dataclasses
import logging
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from distributed import Client, LocalCluster
from vfa.controller.plants.plant import to_jsonable
from vfa.model.provenance import write_json_atomic
from vfa.sim.loop.compiled import loop_library
from vfa.sim.loop.run_inputs import RunOutput
from vfa.sim.loop.simulate import result_from_run

from .actuators import thesis_actuators
from .closed_loop import THETA_T, PreparedCase, prepare_case, sim_plant, tracking_metrics
from .plant import full_order_plant_model, parabolic_dihedral
from .worker import run_library

__all__ = ["lambda_grid", "lambda_campaign"]


def lambda_grid(text: str) -> tuple[float, ...]:
    """Comma-separated positive ``Lambda*`` values."""
    vals = tuple(float(v) for v in text.split(",") if v.strip())
    if not vals or any(not np.isfinite(v) or v <= 0 for v in vals):
        raise ValueError(f"Lambda* values must be finite and > 0, got {text!r}")
    return vals


def _prepared(res, kind: str, t_final: float, dt: float, tip_ft: float, pf: Path,
              pm) -> PreparedCase:
    """The uncertain case of ``kind``: the closed-loop stage's loop when it ran with the same
    ``t_final`` and ``dt`` (its compiled library is then reused as it is), else a new one."""
    done = getattr(res, "prepared", {}).get(kind)
    if done is not None and done.scenario.t_final == t_final and done.inputs.h == dt:
        return done.with_case(res, "uncertain", tip_ft=tip_ft)
    return prepare_case(res, kind, "uncertain", t_final, dt, tip_ft=tip_ft, plant_file=pf,
                        pm=pm)


def _inputs_for(case: PreparedCase, res, lam: float, tip_ft: float):
    """The case's run inputs with ``Lambda* = lam I`` (everything else unchanged)."""
    plant = sim_plant(case.plant_model, lam, THETA_T, parabolic_dihedral(res.model, tip_ft))
    ri = dataclasses.replace(case.inputs, p=plant.p)
    return plant, ri


def lambda_campaign(res, lambdas: Sequence[float], kinds: Sequence[str] = ("baseline", "rd1"),
                    t_final: float = 80.0, dt: float = 0.01, tip_ft: float = 10.0,
                    workers: int = 2, scheduler: str | None = None, build_dir=None) -> dict:
    """The uncertain bank-to-turn case for every ``Lambda*`` in ``lambdas`` and law in
    ``kinds`` (module docstring).

    Parameters
    ----------
    res : WorkflowResult
        A workflow run through the design stage.
    lambdas : sequence of float
        ``Lambda*`` values (``Lambda* = value * I``).
    kinds : sequence of str
        Laws (``baseline``, ``rd1``).
    t_final, dt, tip_ft : float
        Run length, step (s) and the initial dihedral of the outer wing (ft).
    workers : int
        Embedded Dask workers (0: in-process).
    scheduler : str, optional
        Address of an existing Dask scheduler (instead of the embedded cluster).
    build_dir : path, optional
        Where the libraries are compiled (default: :mod:`vfa.sim.loop.compiled`'s, so the
        libraries of the closed-loop stage are found there and reused).

    Returns
    -------
    dict
        JSON-ready ``{"lambdas", "runs": [{"lambda_star", "kind", **tracking_metrics}]}``.
    """
    with tempfile.TemporaryDirectory(prefix="vfa-flex-") as tmp:
        pf = Path(tmp) / "plant_reduced.json"
        write_json_atomic(pf, res.design.plant.to_dict())
        pm = getattr(res, "plant_model", None) or full_order_plant_model(
            res.model, res.models, res.selection.names, thesis_actuators())
        cases = {k: _prepared(res, k, t_final, dt, tip_ft, pf, pm) for k in kinds}
    libs = {k: loop_library(c.loop, build_dir) for k, c in cases.items()}
    jobs = []
    for k in kinds:
        for lam in lambdas:
            plant, ri = _inputs_for(cases[k], res, float(lam), tip_ft)
            jobs.append((k, float(lam), plant, ri))
    args = [(str(libs[k].shared), libs[k].closed_loop_prefix, ri.x0, ri.p, *ri.whole(),
             ri.h, ri.n_steps, ri.every) for k, _, _, ri in jobs]
    outs = _execute(args, workers, scheduler)
    runs = []
    for (k, lam, plant, ri), out in zip(jobs, outs, strict=True):
        c = cases[k]
        r = result_from_run(c.scenario, c.law, plant, c.loop, ri, out, "compiled")
        runs.append({"lambda_star": lam, "kind": k, **tracking_metrics(r)})
    return to_jsonable({"lambdas": list(lambdas), "kinds": list(kinds), "t_final": t_final,
                        "dt": dt, "tip_ft": tip_ft, "workers": workers, "runs": runs})


def _execute(args: list[tuple], workers: int, scheduler: str | None) -> list[RunOutput]:
    """Every run of ``args`` in-process (``workers=0``), on ``scheduler`` or on an embedded
    LocalCluster, in order."""
    if workers == 0 and scheduler is None:
        outs = [run_library(*a) for a in args]
    elif scheduler is not None:
        with Client(scheduler, timeout="20s") as client:
            outs = client.gather([client.submit(run_library, *a, pure=False) for a in args])
    else:
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=":0", scheduler_kwargs={"dashboard": False},
                          silence_logs=logging.CRITICAL) as cluster, Client(cluster) as client:
            outs = client.gather([client.submit(run_library, *a, pure=False) for a in args])
    return [RunOutput(**o) for o in outs]
