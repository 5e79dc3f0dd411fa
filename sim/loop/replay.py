"""A run directory of ``vfa sim`` read back: its result, its law, and its controller states.

``DIR/metrics.json`` (metrics + ``meta``) and ``DIR/trajectory.npz`` hold the logged signals
and the adaptive parameters, not the whole controller state. :func:`load_run` rebuilds
the :class:`~vfa.sim.loop.simulate.SimResult` of the run from them (trajectory hash verified,
scenario rebuilt from its source with the run's ``t_final``, ``seed``, ``dt``, ``log_dt`` and
checked against the stored configuration); :func:`run_law` rebuilds the law from the same
``meta`` (controller kind, ``--design``, ``--tables``, options); :func:`replay_states`
re-runs it (same backend, same seed: deterministic) with the controller state logged and
refuses a replay that does not reproduce the stored trajectory, so that frozen-parameter
snapshots can be taken at any logged instant (Figs. 4-6b, 5-3, 6-5).

Examples
--------
>>> run = load_run("out/fig4-5b_rd1")  # doctest: +SKIP
>>> t, xc = replay_states(run, run_law(run))  # doctest: +SKIP
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from vfa.controller.design.designs import load_design
from vfa.controller.runtime import Law
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.output import trajectory_hash
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import SimResult, simulate
from vfa.sim.scenarios.scenario import Scenario, load_scenario

__all__ = ["RunRecord", "load_run", "run_scenario", "run_law", "replay_states",
           "REPLAY_RTOL"]

#: A replay must reproduce the stored ``u`` and ``z`` to this relative accuracy.
REPLAY_RTOL = 1e-9
_SHIPPED = "vfa.sim/scenarios/"


@dataclass(frozen=True, eq=False)
class RunRecord:
    """A run directory read back: ``result`` (the run's SimResult, without the final
    controller state), ``metrics`` (``metrics.json`` without ``meta``), ``meta``."""

    directory: Path
    result: SimResult
    metrics: dict[str, Any]
    meta: dict[str, Any]

    @property
    def kind(self) -> str:
        """Controller kind (``rd3`` for a gain-scheduled ``rd3+sched`` run)."""
        return str(self.meta["controller"]).split("+")[0]


def _plain(x: Any) -> Any:
    return json.loads(json.dumps(x))


def run_scenario(meta: dict[str, Any]) -> Scenario:
    """The run's scenario: loaded from its source, with the run's time settings and seed.

    Raises
    ------
    ValueError
        The scenario file changed since the run (its configuration differs from ``meta``).
    """
    stored = meta["scenario"]
    src = str(stored.get("source", ""))
    name = src[len(_SHIPPED):-len(".toml")] if src.startswith(_SHIPPED) else src
    sc = load_scenario(name).replace(**{k: stored[k] for k in ("t_final", "seed", "dt",
                                                               "log_dt")})
    if _plain(sc.to_dict()) != _plain(stored):
        diff = sorted(k for k in stored if _plain(sc.to_dict().get(k)) != _plain(stored[k]))
        raise ValueError(f"scenario {src!r} changed since the run (sections {diff} differ "
                         "from the run's metrics.json meta)")
    return sc


def _arrays(directory: Path, meta: dict[str, Any]) -> dict[str, np.ndarray]:
    path = directory / "trajectory.npz"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found (a run directory of `vfa sim`)")
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    if trajectory_hash(arrays) != meta.get("trajectory_sha256"):
        raise ValueError(f"{path}: trajectory hash differs from metrics.json (file edited?)")
    return arrays


def load_run(directory: str | Path) -> RunRecord:
    """Read a run directory of ``vfa sim`` (module docstring).

    Raises
    ------
    FileNotFoundError
        No ``metrics.json`` / ``trajectory.npz`` in ``directory``.
    ValueError
        Trajectory hash mismatch, or the scenario changed since the run.
    """
    directory = Path(directory)
    mpath = directory / "metrics.json"
    if not mpath.is_file():
        raise FileNotFoundError(f"{mpath} not found (a run directory of `vfa sim`)")
    doc = json.loads(mpath.read_text())
    meta = doc.pop("meta", None)
    if not isinstance(meta, dict) or "scenario" not in meta:
        raise ValueError(f"{mpath}: no run meta (not written by `vfa sim`)")
    a = _arrays(directory, meta)
    sc = run_scenario(meta)
    res = SimResult(
        scenario=sc, controller_name=str(meta["controller"]), plant=build_plant(sc),
        t=a["t"], x=a["x"], u=a["u"], y=a["y"], z=a["z"], z_cmd=a["z_cmd"],
        z_cmd_raw=a["z_cmd_raw"], params=a["params"], delta=a["delta"],
        delta_rate=a["delta_rate"], surf=a["surf"], diverged=bool(doc["diverged"]),
        reason=doc.get("diverged_reason") or "", t_diverged=doc.get("diverged_time"),
        wall_time=float(doc.get("wall_time_s", 0.0)), n_steps=int(doc["n_steps"]),
        dt=float(meta["dt"]), seed=int(meta["seed"]),
        extra={"backend": meta.get("backend", "python")})
    return RunRecord(directory, res, doc, meta)


def run_law(run: RunRecord) -> Law:
    """The run's law, rebuilt from ``meta`` (``--design`` record, ``--tables``, options)."""
    meta = run.meta
    design = load_design(meta["design"]) if meta.get("design") else None
    return build_controller(run.result.scenario, run.kind, tables=meta.get("tables"),
                            design=design, **dict(meta.get("controller_options") or {}))


def replay_states(run: RunRecord, law: Law, build_dir: str | Path | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``(t, xc)``: the controller state at every logged time of the run, by re-running it.

    Raises
    ------
    RuntimeError
        The replay does not reproduce the stored ``u``/``z`` to :data:`REPLAY_RTOL` (the code
        or an input changed since the run).
    """
    res = run.result
    rep = simulate(res.scenario, law, backend=res.extra.get("backend", "python"),
                   plant=res.plant, build_dir=build_dir, check_dt=False)
    for name in ("u", "z"):
        a, b = getattr(rep, name), getattr(res, name)
        scale = max(float(np.max(np.abs(b))) if b.size else 0.0, 1e-12)
        err = float(np.max(np.abs(a - b))) / scale if a.shape == b.shape else np.inf
        if not err <= REPLAY_RTOL:
            raise RuntimeError(f"replay of {run.directory} does not reproduce its stored "
                               f"{name} (relative difference {err:.3g}): the code or an input "
                               "changed since the run; run `vfa sim` again")
    if rep.xc.shape != (rep.t.size, law.n_xc):
        raise RuntimeError(f"the simulator logged no controller states (xc {rep.xc.shape})")
    return rep.t, rep.xc
