"""Metrics, files and figures of a JSBSim run (``vfa sim <jsbsim scenario>``).

Metrics follow :mod:`vfa.sim.analysis.metrics`: settled error per tracked output (largest mean
``|z - z_cmd|`` over the last 10 s of every command segment), success = not diverged and
every settled error <= 5 % of the channel's smallest command step, integral of ``|e|``,
surface use (largest ``|deflection - trim|``, RMS rate) and speed (simulated / wall seconds).

Examples
--------
>>> m = jsbsim_metrics(run)  # doctest: +SKIP
>>> m["success"], m["real_time_factor"]  # doctest: +SKIP
(True, 27.3)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from vfa.controller.design.designs import load_design
from vfa.model.provenance import code_version, content_hash, write_json_atomic
from vfa.sim.analysis.metrics import SUCCESS_FRACTION, integral_abs_error, settled_errors

from .loop import JSBSimRun, run_jsbsim
from .scenario import load_jsbsim_scenario

__all__ = ["jsbsim_metrics", "write_jsbsim_run", "plot_jsbsim_run", "run_jsbsim_sim"]


def jsbsim_metrics(run: JSBSimRun) -> dict[str, Any]:
    """JSON-ready metrics of ``run`` (module docstring)."""
    sc = run.scenario
    names = run.names["z"]
    steps = {}
    for z, ch in sc.commands.channels:
        vals = [ch.initial] + [v for _, v in ch.steps]
        jumps = [abs(b - a) for a, b in zip(vals[:-1], vals[1:], strict=True) if b != a]
        steps[z] = min(jumps) if jumps else None
    changes = np.unique([t for _, ch in sc.commands.channels for t, _ in ch.steps])
    out: dict[str, Any] = {"scenario": sc.name, "controller": run.controller,
                           "backend": run.backend, "diverged": run.diverged,
                           "reason": run.reason, "t_end": run.t_end}
    if run.diverged:
        out["settled_error"], out["success"], out["integral_abs_error"] = None, False, None
    else:
        # the initial hold [0, first change) is no command segment (vfa.sim.analysis.metrics' rule):
        # a failure present from t = 0 acts there before any command
        keep = run.t >= (changes[0] if changes.size else 0.0) - 1e-9
        se = settled_errors(run.t[keep], run.z_cmd[keep], run.z[keep], changes, run.t_end)
        out["settled_error"] = dict(zip(names, se.tolist(), strict=True))
        out["success"] = bool(all(steps[z] is None or e <= SUCCESS_FRACTION * steps[z]
                                  for z, e in out["settled_error"].items()))
        out["integral_abs_error"] = dict(zip(names, integral_abs_error(
            run.t, run.z_cmd, run.z).tolist(), strict=True))
    trim = np.array([run.lin.trim.surfaces[s] for s in run.names["surfaces"]])
    dev = run.surface - trim
    rate = np.diff(run.surface, axis=0) / np.diff(run.t)[:, None] if run.t.size > 1 else dev
    out["step_size"] = steps
    out["max_surface_deflection_deg"] = dict(zip(run.names["surfaces"], np.degrees(
        np.abs(dev).max(axis=0)).tolist(), strict=True))
    out["rms_surface_rate_deg_s"] = dict(zip(run.names["surfaces"], np.degrees(
        np.sqrt(np.mean(rate ** 2, axis=0))).tolist(), strict=True))
    out["wall_time_s"] = run.wall_time
    out["cpu_time_s"] = run.cpu_time
    out["real_time_factor_cpu"] = run.t_end / run.cpu_time if run.cpu_time > 0 else None
    out["jsbsim_time_s"] = run.jsbsim_time
    out["real_time_factor"] = run.t_end / run.wall_time if run.wall_time > 0 else None
    out["jsbsim_real_time_factor"] = run.t_end / run.jsbsim_time if run.jsbsim_time > 0 \
        else None
    out["rate_hz"] = sc.rate_hz
    return out


def write_jsbsim_run(run: JSBSimRun, metrics: dict, out: str | Path,
                     extra: dict | None = None) -> dict[str, Path]:
    """``out/metrics.json`` (with meta: config, code version, content hash) and
    ``out/trajectory.npz``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    config = {"scenario": run.scenario.to_dict(), "controller": run.controller,
              "backend": run.backend, "names": run.names, "trim": run.lin.trim.to_json(),
              **(extra or {})}
    doc = {"meta": {"config": config, "code_version": dict(code_version("vfa.sim")),
                    "content_hash": content_hash(metrics)}, **metrics}
    mpath = write_json_atomic(out / "metrics.json", doc)
    tpath = out / "trajectory.npz"
    np.savez(tpath, t=run.t, y=run.y, z=run.z, z_cmd=run.z_cmd, z_cmd_raw=run.z_cmd_raw,
             u=run.u, surface=run.surface, params=run.params, env=run.env,
             xc_final=run.xc_final)
    return {"metrics": mpath, "trajectory": tpath}


def plot_jsbsim_run(run: JSBSimRun, out: str | Path) -> Path:
    """``out/<scenario>_<controller>.png``: tracked outputs and commands, surfaces."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nz, m = run.z.shape[1], run.surface.shape[1]
    fig, axes = plt.subplots(nz + m, 1, figsize=(8, 2.2 * (nz + m)), sharex=True)
    axes = np.atleast_1d(axes)
    for i, z in enumerate(run.names["z"]):
        axes[i].plot(run.t, run.z[:, i], label=f"{z} (deviation)")
        axes[i].plot(run.t, run.z_cmd[:, i], "--", label="command")
        axes[i].legend(loc="best", fontsize=7)
    for j, s in enumerate(run.names["surfaces"]):
        axes[nz + j].plot(run.t, np.degrees(run.surface[:, j]), label=f"{s} (deg, absolute)")
        axes[nz + j].legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("t (s)")
    verdict = "diverged: " + run.reason if run.diverged else "inside the envelope"
    fig.suptitle(f"{run.scenario.name}: {run.controller} ({run.backend}) - {verdict}",
                 fontsize=9)
    path = Path(out) / f"{run.scenario.name}_{run.controller}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def run_jsbsim_sim(args: argparse.Namespace) -> int:
    """``vfa sim`` on a JSBSim scenario (called by :func:`vfa.sim.commands.run_sim`)."""
    sc = load_jsbsim_scenario(args.scenario)
    changes = {k: v for k, v in (("t_final", args.t_final), ("seed", args.seed))
               if v is not None}
    if args.dt is not None:
        raise ValueError("--dt: a JSBSim scenario runs at its [plant] rate_hz")
    for flag, value in (("--tables", args.tables), ("--snapshot", args.snapshot),
                        ("--no-dt-check", args.no_dt_check)):
        if value:
            raise ValueError(f"{flag} does not apply to a JSBSim scenario ({sc.name})")
    if changes:
        sc = sc.replace(**changes)
    opts = {k: v for k, v in (("sigma", args.sigma), ("gamma", args.gamma)) if v is not None}
    design = load_design(args.design) if args.design else None
    run = run_jsbsim(sc, args.controller, backend=args.backend, design=design,
                     build_dir=args.build_dir, **opts)
    metrics = jsbsim_metrics(run)
    paths = write_jsbsim_run(run, metrics, args.out, {"design": args.design,
                                                      "controller_options": opts})
    if args.plot:
        plot_jsbsim_run(run, args.out)
    print(json.dumps({k: metrics[k] for k in ("scenario", "controller", "diverged", "success",
                                              "settled_error", "real_time_factor_cpu")}))
    print(f"wrote {paths['metrics']} and {paths['trajectory']}")
    return 0
