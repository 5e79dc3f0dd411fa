"""Robustness of a controller on a scenario: time-delay margin and noise response, one row.

:func:`robustness_row` designs the controller as ``vfa sim`` does (the clairvoyant at its
own step, :func:`vfa.sim.loop.clairvoyant.clairvoyant_step`), then

* the time-delay margin by bisection in simulation
(:func:`vfa.sim.analysis.delay_margin.delay_margin`:
  bracket ``[0, hi]``, stop at ``resolution``; the answer ``[last success, first failure]``);
* the noise response (:mod:`vfa.sim.analysis.noise_response`): RMS surface rate of the undelayed run
  with the sensor noise x each scale, and its success.

``vfa analyze delay-margin SCENARIO --controller KIND`` writes one row
(``robustness.json``); ``python -m vfa.sim.analysis.robustness_results`` runs the table of
``sim/RESULTS.md``.

Examples
--------
>>> row = robustness_row(load_scenario("fig4-5a").replace(t_final=20.0), "baseline",
...                      hi=0.5, resolution=0.1)  # doctest: +SKIP
>>> row["delay_margin"]["last_success"], row["delay_margin"]["first_failure"]  # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

from vfa.model.provenance import code_version, content_hash, write_json_atomic
from vfa.sim.analysis.delay_margin import delay_margin
from vfa.sim.analysis.metrics import compute_metrics
from vfa.sim.analysis.noise_response import (
    scaled_sensor_noise,
    sensor_noise_base,
    surface_rate_rms,
)
from vfa.sim.loop.clairvoyant import CLAIRVOYANT, clairvoyant_step
from vfa.sim.loop.controllers import CONTROLLER_KINDS, build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.loop.stepsize import closed_loop_step_limit
from vfa.sim.scenarios.scenario import Scenario, load_scenario

__all__ = ["NOISE_SCALES", "robustness_row", "add_delay_margin_parser"]

#: The sensor-noise factors of the noise response.
NOISE_SCALES = (1.0, 3.0, 10.0)


def robustness_row(sc: Scenario, kind: str, *, hi: float = 1.0, resolution: float = 0.05,
                   scales: tuple[float, ...] = NOISE_SCALES, backend: str = "compiled",
                   build_dir=None, law: Any = None) -> dict[str, Any]:
    """Delay margin and noise response of controller ``kind`` on ``sc`` (module docstring).

    Returns
    -------
    dict
        ``scenario, controller, t_final, dt, undelayed_success, delay_margin`` (the
        :class:`~vfa.sim.analysis.delay_margin.DelayBracket` as JSON), ``noise`` (``base``,
        ``source``, per scale ``rms_deg_s`` per input and ``success``), ``cpu_s`` (this
        process: the runs; the compiler runs in child processes), ``wall_s``.
    """
    c0, w0 = time.process_time(), time.perf_counter()
    plant = build_plant(sc)
    if law is None:
        law = build_controller(sc, kind)
    if kind == CLAIRVOYANT:  # its own step, made a divisor of log_dt (the same log grid)
        dt = clairvoyant_step(sc, closed_loop_step_limit(sc, law, plant)).dt
        if dt != sc.dt:
            sc = sc.replace(dt=sc.log_dt / math.ceil(sc.log_dt / dt - 1e-9))
    bracket = delay_margin(sc, law, hi=hi, resolution=resolution, backend=backend,
                           plant=plant, build_dir=build_dir)
    base, source = sensor_noise_base(sc)
    noise = []
    for s in scales:
        res = simulate(scaled_sensor_noise(sc, s), law, backend=backend, plant=plant,
                       build_dir=build_dir, check_dt=False)
        noise.append({"scale": float(s), "output_std": base * s,
                      "rms_deg_s": surface_rate_rms(res),
                      "success": compute_metrics(res)["success"]})
    first = bracket.probes[0][1] if bracket.probes else None
    return {"scenario": sc.name, "controller": kind, "t_final": sc.t_final, "dt": sc.dt,
            "backend": backend, "undelayed_success": first,
            "delay_margin": bracket.to_json(),
            "noise": {"base": base, "source": source, "unit": sc.noise.unit,
                      "u_names": list(plant.model.u_names), "runs": noise},
            "cpu_s": time.process_time() - c0, "wall_s": time.perf_counter() - w0}


def add_delay_margin_parser(modes: Any) -> None:
    """``vfa analyze delay-margin`` (registered by :mod:`vfa.sim.analysis.analyze`)."""
    d = modes.add_parser("delay-margin", help="time-delay margin (bisection in simulation) "
                         "and noise response of a controller on a scenario")
    d.add_argument("scenario", help="scenario name or .toml path")
    d.add_argument("--controller", required=True, choices=CONTROLLER_KINDS)
    d.add_argument("--max-delay", type=float, default=1.0,
                   help="upper end of the searched bracket [0, MAX] (s, default 1)")
    d.add_argument("--resolution", type=float, default=0.05,
                   help="stop when the bracket is this narrow (s, default 0.05)")
    d.add_argument("--noise-scales", default="1,3,10", help="sensor-noise factors")
    d.add_argument("--t-final", type=float, default=None, help="override t_final (s)")
    d.add_argument("--backend", default="compiled", choices=("python", "compiled"))
    d.add_argument("--build-dir", default="build/codegen", help="codegen cache")
    d.add_argument("--out", required=True, help="output directory (robustness.json)")
    d.set_defaults(func=_delay_margin_cmd)


def _scales(text: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ValueError(f"--noise-scales must be comma-separated numbers, got {text!r}") from None
    if not vals or any(not (v >= 0) for v in vals):
        raise ValueError(f"--noise-scales must be numbers >= 0, got {text!r}")
    return vals


def _delay_margin_cmd(args: argparse.Namespace) -> int:
    sc = load_scenario(args.scenario)
    if args.t_final is not None:
        sc = sc.replace(t_final=args.t_final)
    if not (args.max_delay >= sc.dt and args.resolution >= sc.dt):
        raise ValueError(f"--max-delay and --resolution must be at least one step dt = "
                         f"{sc.dt:g} s (got {args.max_delay:g}, {args.resolution:g})")
    row = robustness_row(sc, args.controller, hi=args.max_delay, resolution=args.resolution,
                         scales=_scales(args.noise_scales), backend=args.backend,
                         build_dir=args.build_dir)
    payload = {"row": row, "meta": {"config": sc.to_dict(), "code_version": code_version(
        "vfa.sim")}}
    payload["meta"]["content_hash"] = content_hash(payload["row"])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "robustness.json", payload)
    dm = row["delay_margin"]
    print(f"{sc.name} {args.controller}: delay margin in [{dm['last_success']}, "
          f"{dm['first_failure']}] s (bracket [0, {dm['hi']:g}], resolution "
          f"{dm['resolution']:g} s); surface-rate RMS deg/s at noise x "
          + ", ".join(f"{n['scale']:g}: {max(n['rms_deg_s']):.3g}" for n in row["noise"]["runs"]))
    print(f"wrote {out / 'robustness.json'}")
    return 0
