"""The JSBSim evidence table (sim/jsbsim/README.md): every shipped JSBSim scenario under four
cases - nominal, 50 % effectiveness loss of the axis' first surface (elevator; aileron on the
lateral axis) from t = 0, a CG shift (an added mass of 5 % of the weight placed so the CG
moves 4 % of the mean aerodynamic chord aft: less static margin; on the lateral axis, whose
elevator stays at trim, 1 % of the span to the right) from t = 0, JSBSim's Milspec
turbulence (severity 3, 30 kt at 20 ft) - flown by the baseline, the adaptive law of the
plant's relative degree (:func:`controllers_for`: rd1, or rd3 behind a stated second-order
actuator) and the clairvoyant (the baseline designed on the true plant of the failure;
nominal and turbulence: the baseline itself; not behind a stated actuator with an
effectiveness failure, which its true plant does not model) on the compiled backend.

``python -m vfa.sim.jsbsim.evidence --out DIR`` writes ``DIR/evidence.json`` (with meta),
``DIR/evidence.md`` (the table) and one figure per run.

Examples
--------
>>> cases = case_scenarios(load_jsbsim_scenario("jsbsim-f16-pitch"))  # doctest: +SKIP
>>> list(cases)  # doctest: +SKIP
['nominal', 'loss50', 'cg_aft', 'turbulence']
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from vfa.model.provenance import code_version, content_hash, write_json_atomic
from vfa.sim.loop.clairvoyant import CLAIRVOYANT

from .fdm import open_fdm
from .loop import run_jsbsim
from .output import jsbsim_metrics, plot_jsbsim_run
from .scenario import Failure, JSBSimScenario, jsbsim_scenario_names, load_jsbsim_scenario

__all__ = ["case_scenarios", "controllers_for", "main"]


def controllers_for(sc: JSBSimScenario) -> tuple[str, ...]:
    """The controllers of ``sc``'s rows: the baseline, ``rd<order + 1>`` (the plant's
    relative degree with the stated actuator) and the clairvoyant.

    >>> from .scenario import load_jsbsim_scenario
    >>> controllers_for(load_jsbsim_scenario("jsbsim-f16-pitch-rd3"))
    ('baseline', 'rd3', 'clairvoyant')
    """
    return ("baseline", f"rd{sc.actuator_order + 1}", CLAIRVOYANT)


def case_scenarios(sc: JSBSimScenario) -> dict[str, JSBSimScenario]:
    """The four cases of ``sc`` (module docstring)."""
    fdm = open_fdm(sc.aircraft, sc.rate_hz)
    fdm.exec.run_ic()
    weight, mac_in = fdm["inertia/weight-lbs"], 12.0 * fdm["metrics/cbarw-ft"]
    span_in = 12.0 * fdm["metrics/bw-ft"]
    lateral = sc.axis == "lateral"
    first = {"longitudinal": "elevator", "lateral": "aileron", "full": "elevator"}[sc.axis]
    return {
        "nominal": sc,
        "loss50": sc.replace(name=f"{sc.name}-loss50",
                             failures=(Failure("effectiveness", first, 0.5, 0.0),)),
        ("cg_right" if lateral else "cg_aft"): sc.replace(
            name=f"{sc.name}-cg", mass_lb=0.05 * weight, mass_start=0.0,
            mass_shift_in=0.0 if lateral else 0.04 * mac_in,
            mass_shift_y_in=0.01 * span_in if lateral else 0.0),
        "turbulence": sc.replace(name=f"{sc.name}-turbulence", turbulence_severity=3,
                                 turbulence_w20_kt=30.0),
    }


def _row(name: str, case: str, kind: str, m: dict) -> dict:
    se = m["settled_error"]
    return {"scenario": name, "case": case, "controller": kind, "success": m["success"],
            "diverged": m["diverged"], "reason": m["reason"],
            "settled_error_deg": None if se is None else
            {k: math.degrees(v) for k, v in se.items()},
            "max_surface_deg": m["max_surface_deflection_deg"],
            "rms_surface_rate_deg_s": m["rms_surface_rate_deg_s"],
            "real_time_factor_cpu": m["real_time_factor_cpu"]}


def _md(rows: list[dict]) -> str:
    head = ("| scenario | case | controller | success | settled error (deg) | max surface - "
            "trim (deg) | RMS surface rate (deg/s) |\n|---|---|---|---|---|---|---|\n")
    lines = []
    for r in rows:
        se = "left the envelope: " + r["reason"] if r["diverged"] else ", ".join(
            f"{k.split('/')[-1]} {v:.3g}" for k, v in r["settled_error_deg"].items())
        ms = ", ".join(f"{k} {v:.2f}" for k, v in r["max_surface_deg"].items())
        rr = ", ".join(f"{k} {v:.2f}" for k, v in r["rms_surface_rate_deg_s"].items())
        ok = {True: "yes", False: "no"}[bool(r["success"])]
        lines.append(f"| {r['scenario']} | {r['case']} | {r['controller']} | {ok} | {se} | "
                     f"{ms} | {rr} |")
    return head + "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Run the table (module docstring)."""
    ap = argparse.ArgumentParser(prog="python -m vfa.sim.jsbsim.evidence")
    ap.add_argument("--out", required=True)
    ap.add_argument("--scenarios", default=",".join(jsbsim_scenario_names()))
    ap.add_argument("--build-dir", default="build/codegen")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in args.scenarios.split(","):
        base = load_jsbsim_scenario(name)
        for case, sc in case_scenarios(base).items():
            for kind in controllers_for(base):
                if kind == CLAIRVOYANT and (case in ("nominal", "turbulence") or
                                            sc.actuator_order and sc.failures):
                    continue                      # the design plant / not modelled
                run = run_jsbsim(sc, kind, backend="compiled", build_dir=args.build_dir)
                m = jsbsim_metrics(run)
                rows.append(_row(name, case, kind, m))
                plot_jsbsim_run(run, out)
                print(_md([rows[-1]]).splitlines()[-1], flush=True)
    doc = {"meta": {"config": {"scenarios": args.scenarios, "controllers": {
                        n: list(controllers_for(load_jsbsim_scenario(n)))
                        for n in args.scenarios.split(",")}},
                    "code_version": dict(code_version("vfa.sim")),
                    "content_hash": content_hash(rows)}, "rows": rows}
    write_json_atomic(out / "evidence.json", doc)
    (out / "evidence.md").write_text(_md(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
