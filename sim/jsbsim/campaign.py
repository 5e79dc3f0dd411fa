"""The f16 campaign: elevator effectiveness x CG shift aft, baseline and rd1, on Dask.

Grid: effectiveness ``scale`` of the elevator (from t = 0) x CG shift aft in % of the mean
aerodynamic chord (an added mass of 5 % of the weight placed to move the CG, from t = 0) on
``jsbsim-f16-pitch``. Each run is one task on a ``LocalCluster`` of single-threaded worker
*processes* (an ``FGFDMExec`` is not thread-safe: every run opens its own, one run at a time
per process). The designs are made once in the parent (the nominal plant is the same for
every sample) and the compiled library is built there before the tasks start.

``python -m vfa.sim.jsbsim.campaign --out DIR [--workers 2] [--scales ...] [--cg ...]``
writes ``DIR/campaign.json`` (with meta), ``DIR/campaign.md`` and ``DIR/campaign.png``.

Examples
--------
>>> grid(scales=[1.0, 0.5], cg_percent=[0.0])  # doctest: +NORMALIZE_WHITESPACE
[(1.0, 0.0), (0.5, 0.0)]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

from vfa.controller.designs import DESIGNS
from vfa.model.provenance import code_version, content_hash, write_json_atomic

from .fdm import open_fdm
from .loop import run_jsbsim, scenario_linearization
from .output import jsbsim_metrics
from .scenario import Failure, JSBSimScenario, load_jsbsim_scenario

__all__ = ["grid", "sample_scenario", "main"]

KINDS = ("baseline", "rd1")


def grid(scales, cg_percent) -> list[tuple[float, float]]:
    """The (scale, CG shift %MAC) pairs, scale-major."""
    return [(float(s), float(c)) for s in scales for c in cg_percent]


def sample_scenario(sc: JSBSimScenario, scale: float, cg_percent: float, weight: float,
                    mac_in: float) -> JSBSimScenario:
    """``sc`` with the sample's elevator effectiveness and CG shift (both from t = 0)."""
    fail = () if scale == 1.0 else (Failure("effectiveness", "elevator", scale, 0.0),)
    mass = {"mass_lb": 0.05 * weight, "mass_shift_in": cg_percent / 100.0 * mac_in,
            "mass_start": 0.0} if cg_percent else {}
    return sc.replace(name=f"{sc.name}-s{scale:g}-cg{cg_percent:g}", failures=fail, **mass)


def _one(sc: JSBSimScenario, kind: str, design: Any, build_dir: str) -> dict:
    run = run_jsbsim(sc, kind, backend="compiled", design=design, build_dir=build_dir)
    m = jsbsim_metrics(run)
    se = m["settled_error"]
    return {"scenario": sc.name, "controller": kind, "success": m["success"],
            "diverged": m["diverged"], "reason": m["reason"],
            "settled_error_deg": None if se is None else math.degrees(next(iter(se.values()))),
            "iae": None if m["integral_abs_error"] is None else
            next(iter(m["integral_abs_error"].values())),
            "max_elevator_deg": m["max_surface_deflection_deg"]["elevator"]}


def _plot(rows: list[dict], scales, cgs, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(KINDS), figsize=(4.2 * len(KINDS), 3.6))
    for ax, kind in zip(axes, KINDS, strict=True):
        for r in (r for r in rows if r["controller"] == kind):
            color = "tab:green" if r["success"] else ("tab:red" if r["diverged"] else
                                                      "tab:orange")
            ax.scatter(r["cg"], r["scale"], s=180, c=color, marker="s")
        ax.set_xlabel("CG shift aft (% MAC)")
        ax.set_ylabel("elevator effectiveness")
        ax.set_title(f"{kind}: green success, orange bounded, red left envelope", fontsize=8)
        ax.set_xticks(list(cgs))
        ax.set_yticks(list(scales))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Run the campaign (module docstring)."""
    from dask.distributed import Client, LocalCluster

    ap = argparse.ArgumentParser(prog="python -m vfa.sim.jsbsim.campaign")
    ap.add_argument("--out", required=True)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scales", default="1,0.75,0.5,0.35,0.25")
    ap.add_argument("--cg", default="0,2,4,6,8", help="CG shifts aft, % MAC")
    ap.add_argument("--build-dir", default="build/codegen")
    args = ap.parse_args(argv)
    scales = [float(v) for v in args.scales.split(",")]
    cgs = [float(v) for v in args.cg.split(",")]
    sc = load_jsbsim_scenario("jsbsim-f16-pitch")
    fdm = open_fdm(sc.aircraft, sc.rate_hz)
    fdm.exec.run_ic()
    weight, mac_in = fdm["inertia/weight-lbs"], 12.0 * fdm["metrics/cbarw-ft"]
    lin = scenario_linearization(sc, fdm)
    designs = {k: DESIGNS["rd1"](lin.plant, **dict(dict(sc.design).get("rd1", {})))
               for k in KINDS}
    for kind in KINDS:                     # the libraries, built once in the parent
        run_jsbsim(sc.replace(t_final=0.1), kind, backend="compiled", design=designs[kind],
                   build_dir=args.build_dir)
    pairs = grid(scales, cgs)
    t0 = time.perf_counter()
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        futures = {(s, c, k): client.submit(_one, sample_scenario(sc, s, c, weight, mac_in),
                                            k, designs[k], args.build_dir, pure=False)
                   for s, c in pairs for k in KINDS}
        rows = []
        for (s, c, _k), fut in futures.items():
            rows.append({"scale": s, "cg": c, **fut.result()})
    wall = time.perf_counter() - t0
    out = Path(args.out)
    config = {"scenario": sc.to_dict(), "scales": scales, "cg_percent_mac": cgs,
              "added_mass_lb": 0.05 * weight, "workers": args.workers}
    write_json_atomic(out / "campaign.json", {
        "meta": {"config": config, "code_version": dict(code_version("vfa.sim")),
                 "content_hash": content_hash(rows)}, "rows": rows, "wall_time_s": wall})
    lines = ["| effectiveness | CG aft (% MAC) | " + " | ".join(KINDS) + " |",
             "|---|---|" + "---|" * len(KINDS)]
    for s, c in pairs:
        cells = []
        for k in KINDS:
            r = next(r for r in rows if r["scale"] == s and r["cg"] == c and r["controller"] == k)
            cells.append("left envelope" if r["diverged"] else
                         f"{'ok' if r['success'] else 'fails'} {r['settled_error_deg']:.3f} deg")
        lines.append(f"| {s:g} | {c:g} | " + " | ".join(cells) + " |")
    (out / "campaign.md").write_text("\n".join(lines) + "\n")
    _plot(rows, scales, cgs, out / "campaign.png")
    print("\n".join(lines))
    print(f"{len(rows)} runs in {wall:.1f} s on {args.workers} workers")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
