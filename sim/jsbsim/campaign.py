"""The f16 campaign: elevator effectiveness x CG shift aft, on Dask worker processes.

A campaign spec (TOML, ``[campaign]`` table, :func:`load_campaign_spec`; shipped:
``campaigns/f16-effectiveness-cg.toml``) names a JSBSim scenario, the controllers, the
elevator effectiveness ``scales`` (from t = 0) and the CG shifts aft in % of the mean
aerodynamic chord (``cg_percent_mac``: an added mass of ``added_mass_fraction`` of the
weight placed to move the CG, from t = 0). Every (scale, CG, controller) is one run on a
``LocalCluster`` of single-threaded worker *processes* (an ``FGFDMExec`` is not
thread-safe: every run opens its own, one run at a time per process). The nominal designs
are made once in the parent (the nominal plant is the same for every sample; the
clairvoyant designs on each sample's true plant in its worker) and the compiled libraries
are built there before the tasks start.

``python -m vfa.sim.jsbsim.campaign SPEC --out DIR [--workers N] [--t-final S]`` writes one
record per run as it finishes, ``DIR/runs/<run>.json`` (the run's config, code version and
content hash), then ``DIR/campaign.json``, ``DIR/campaign.md`` and ``DIR/campaign.png``. The
same command resumes: a record whose config equals the run's is kept, every other run is
(re)done.

Examples
--------
>>> grid(scales=[1.0, 0.5], cg_percent=[0.0])  # doctest: +NORMALIZE_WHITESPACE
[(1.0, 0.0), (0.5, 0.0)]
>>> run_id(0.5, 2.0, "rd1")
's0.5-cg2-rd1'
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from vfa.controller.design.designs import DESIGNS
from vfa.controller.runtime import KINDS
from vfa.model.provenance import code_version, content_hash, write_json_atomic
from vfa.sim.loop.clairvoyant import CLAIRVOYANT

from .fdm import open_fdm
from .loop import BACKENDS, run_jsbsim, scenario_linearization
from .output import jsbsim_metrics
from .scenario import Failure, JSBSimScenario, jsbsim_scenario_names, load_jsbsim_scenario

__all__ = ["CampaignSpec", "load_campaign_spec", "grid", "run_id", "sample_scenario",
           "run_campaign", "main", "CAMPAIGNS"]

#: The shipped campaign specs.
CAMPAIGNS = Path(__file__).with_name("campaigns")
_KEYS = {"name", "scenario", "controllers", "backend", "workers", "scales", "cg_percent_mac",
         "added_mass_fraction", "t_final"}


@dataclass(frozen=True)
class CampaignSpec:
    """A JSBSim effectiveness x CG campaign (module docstring)."""

    name: str
    scenario: str
    controllers: tuple[str, ...]
    scales: tuple[float, ...]
    cg_percent_mac: tuple[float, ...]
    backend: str = "compiled"
    workers: int = 2
    added_mass_fraction: float = 0.05
    t_final: float | None = None

    def to_dict(self) -> dict:
        """JSON-ready form (provenance)."""
        return {"name": self.name, "scenario": self.scenario,
                "controllers": list(self.controllers), "scales": list(self.scales),
                "cg_percent_mac": list(self.cg_percent_mac), "backend": self.backend,
                "workers": self.workers, "added_mass_fraction": self.added_mass_fraction,
                "t_final": self.t_final}


def load_campaign_spec(path: str | Path) -> CampaignSpec:
    """Read and check a campaign spec (a path, or the name of a shipped one)."""
    p = Path(path)
    if not p.is_file() and (CAMPAIGNS / f"{path}.toml").is_file():
        p = CAMPAIGNS / f"{path}.toml"
    if not p.is_file():
        shipped = sorted(q.stem for q in CAMPAIGNS.glob("*.toml"))
        raise ValueError(f"campaign spec {str(path)!r} not found (shipped: {shipped})")
    try:
        doc = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{p}: not TOML ({exc})") from None
    if set(doc) != {"campaign"}:
        raise ValueError(f"{p}: a campaign spec has one [campaign] table, got {sorted(doc)}")
    c = doc["campaign"]
    unknown = sorted(set(c) - _KEYS)
    if unknown:
        raise ValueError(f"{p}: unknown [campaign] keys {unknown} (known: {sorted(_KEYS)})")
    missing = sorted({"name", "scenario", "controllers", "scales", "cg_percent_mac"} - set(c))
    if missing:
        raise ValueError(f"{p}: [campaign] needs {missing}")
    if c["scenario"] not in jsbsim_scenario_names():
        raise ValueError(f"{p}: scenario {c['scenario']!r} is no JSBSim scenario "
                         f"({list(jsbsim_scenario_names())})")
    bad = [k for k in c["controllers"] if k not in KINDS]
    if bad or not c["controllers"]:
        raise ValueError(f"{p}: controllers {bad or '[]'} unknown (choose from {list(KINDS)})")
    scales = tuple(float(v) for v in c["scales"])
    if not scales or any(not 0.0 < s <= 1.0 for s in scales):
        raise ValueError(f"{p}: scales must lie in (0, 1], got {list(scales)}")
    cgs = tuple(float(v) for v in c["cg_percent_mac"])
    if not cgs or any(not math.isfinite(v) for v in cgs):
        raise ValueError(f"{p}: cg_percent_mac must be finite numbers, got {list(cgs)}")
    backend = c.get("backend", "compiled")
    if backend not in BACKENDS:
        raise ValueError(f"{p}: backend must be one of {BACKENDS}, got {backend!r}")
    workers = c.get("workers", 2)
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"{p}: workers must be an integer >= 1, got {workers!r}")
    frac = float(c.get("added_mass_fraction", 0.05))
    if not 0.0 < frac <= 0.5:
        raise ValueError(f"{p}: added_mass_fraction must lie in (0, 0.5], got {frac}")
    t_final = c.get("t_final")
    if t_final is not None and not float(t_final) > 0:
        raise ValueError(f"{p}: t_final must be > 0, got {t_final}")
    return CampaignSpec(str(c["name"]), c["scenario"], tuple(c["controllers"]), scales, cgs,
                        backend, workers, frac, None if t_final is None else float(t_final))


def grid(scales, cg_percent) -> list[tuple[float, float]]:
    """The (scale, CG shift %MAC) pairs, scale-major."""
    return [(float(s), float(c)) for s in scales for c in cg_percent]


def run_id(scale: float, cg_percent: float, kind: str) -> str:
    """The record name of one run."""
    return f"s{scale:g}-cg{cg_percent:g}-{kind}"


def sample_scenario(sc: JSBSimScenario, scale: float, cg_percent: float, weight: float,
                    mac_in: float, mass_fraction: float = 0.05) -> JSBSimScenario:
    """``sc`` with the sample's elevator effectiveness and CG shift (both from t = 0)."""
    fail = () if scale == 1.0 else (Failure("effectiveness", "elevator", scale, 0.0),)
    mass = {"mass_lb": mass_fraction * weight, "mass_shift_in": cg_percent / 100.0 * mac_in,
            "mass_start": 0.0} if cg_percent else {}
    return sc.replace(name=f"{sc.name}-s{scale:g}-cg{cg_percent:g}", failures=fail, **mass)


def _one(sc: JSBSimScenario, kind: str, design: Any, backend: str, build_dir: str) -> dict:
    run = run_jsbsim(sc, kind, backend=backend, design=design, build_dir=build_dir)
    m = jsbsim_metrics(run)
    se = m["settled_error"]
    return {"scenario": sc.name, "controller": kind, "success": m["success"],
            "diverged": m["diverged"], "reason": m["reason"],
            "settled_error_deg": None if se is None else math.degrees(next(iter(se.values()))),
            "iae": None if m["integral_abs_error"] is None else
            next(iter(m["integral_abs_error"].values())),
            "max_elevator_deg": m["max_surface_deflection_deg"]["elevator"],
            "cpu_time_s": m["cpu_time_s"]}


def _plot(rows: list[dict], spec: CampaignSpec, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = spec.controllers
    fig, axes = plt.subplots(1, len(kinds), figsize=(4.2 * len(kinds), 3.6), squeeze=False)
    for ax, kind in zip(axes[0], kinds, strict=True):
        for r in (r for r in rows if r["controller"] == kind):
            color = "tab:green" if r["success"] else ("tab:red" if r["diverged"] else
                                                      "tab:orange")
            ax.scatter(r["cg"], r["scale"], s=180, c=color, marker="s")
        ax.set_xlabel("CG shift aft (% MAC)")
        ax.set_ylabel("elevator effectiveness")
        ax.set_title(f"{kind}: green success, orange bounded, red left envelope", fontsize=8)
        ax.set_xticks(list(spec.cg_percent_mac))
        ax.set_yticks(list(spec.scales))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _table(rows: list[dict], spec: CampaignSpec) -> str:
    lines = ["| effectiveness | CG aft (% MAC) | " + " | ".join(spec.controllers) + " |",
             "|---|---|" + "---|" * len(spec.controllers)]
    for s, c in grid(spec.scales, spec.cg_percent_mac):
        cells = []
        for k in spec.controllers:
            r = next(r for r in rows if r["scale"] == s and r["cg"] == c and r["controller"] == k)
            cells.append("left envelope" if r["diverged"] else
                         f"{'ok' if r['success'] else 'fails'} {r['settled_error_deg']:.3f} deg")
        lines.append(f"| {s:g} | {c:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _kept(path: Path, config: dict) -> dict | None:
    """The row of the record at ``path`` if it was made with ``config`` (else None)."""
    try:
        doc = json.loads(path.read_text())
        if doc["meta"]["config"] == config and doc["meta"]["content_hash"] == \
                content_hash(doc["row"]):
            return doc["row"]
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def run_campaign(spec: CampaignSpec, out: str | Path, *, workers: int | None = None,
                 build_dir: str | Path = "build/codegen") -> dict:
    """Run (or resume) ``spec`` into ``out`` (module docstring); returns the summary
    (``rows``, ``ran``, ``kept``, ``wall_time_s``)."""
    from dask.distributed import Client, LocalCluster, as_completed

    out = Path(out)
    workers = spec.workers if workers is None else int(workers)
    sc = load_jsbsim_scenario(spec.scenario)
    if spec.t_final is not None:
        sc = sc.replace(t_final=spec.t_final)
    fdm = open_fdm(sc.aircraft, sc.rate_hz)
    fdm.exec.run_ic()
    weight, mac_in = fdm["inertia/weight-lbs"], 12.0 * fdm["metrics/cbarw-ft"]
    runs, rows, todo = {}, {}, []
    for s, c in grid(spec.scales, spec.cg_percent_mac):
        sample = sample_scenario(sc, s, c, weight, mac_in, spec.added_mass_fraction)
        for k in spec.controllers:
            rid = run_id(s, c, k)
            config = json.loads(json.dumps(   # as a record holds it (lists, not tuples)
                {"campaign": spec.name, "scenario": sample.to_dict(), "controller": k,
                 "backend": spec.backend, "scale": s, "cg_percent_mac": c}))
            runs[rid] = (s, c, k, sample, config)
            row = _kept(out / "runs" / f"{rid}.json", config)
            if row is None:
                todo.append(rid)
            else:
                rows[rid] = row
    t0 = time.perf_counter()
    if todo:            # a fresh model, as every run's (a re-trimmed one lands ~1e-9 off)
        lin = scenario_linearization(sc, open_fdm(sc.aircraft, sc.rate_hz))
        designs = {}
        for k in {runs[r][2] for r in todo} - {CLAIRVOYANT}:
            r = KINDS[k].relative_degree
            dname = f"rd{r}" if r is not None else f"rd{sc.actuator_order + 1}"
            designs[k] = DESIGNS[dname](lin.plant, **dict(dict(sc.design).get(dname, {})))
            if spec.backend == "compiled":   # the library, built once in the parent
                run_jsbsim(sc.replace(t_final=sc.dt), k, backend="compiled",
                           design=designs[k], build_dir=build_dir)
        # the scheduler's HTTP server always starts; a random port avoids clashes on 8787
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=":0", scheduler_kwargs={"dashboard": False},
                          silence_logs=logging.CRITICAL) as cluster, \
                Client(cluster) as client:
            futures = {client.submit(_one, runs[r][3], runs[r][2], designs.get(runs[r][2]),
                                     spec.backend, str(build_dir), pure=False): r
                       for r in todo}
            for fut in as_completed(futures):
                rid = futures[fut]
                s, c, _, _, config = runs[rid]
                row = {"run": rid, "scale": s, "cg": c, **fut.result()}
                write_json_atomic(out / "runs" / f"{rid}.json", {
                    "meta": {"config": config, "code_version": dict(code_version("vfa.sim")),
                             "content_hash": content_hash(row)}, "row": row})
                rows[rid] = row
    wall = time.perf_counter() - t0
    ordered = [rows[r] for r in runs]
    config = {"spec": spec.to_dict(), "scenario": sc.to_dict(),
              "added_mass_lb": spec.added_mass_fraction * weight, "workers": workers}
    write_json_atomic(out / "campaign.json", {
        "meta": {"config": config, "code_version": dict(code_version("vfa.sim")),
                 "content_hash": content_hash(ordered)},
        "rows": ordered, "ran": len(todo), "kept": len(runs) - len(todo),
        "wall_time_s": wall})
    (out / "campaign.md").write_text(_table(ordered, spec))
    _plot(ordered, spec, out / "campaign.png")
    return {"rows": ordered, "ran": len(todo), "kept": len(runs) - len(todo),
            "wall_time_s": wall}


def main(argv: list[str] | None = None) -> int:
    """Run the campaign (module docstring)."""
    ap = argparse.ArgumentParser(prog="python -m vfa.sim.jsbsim.campaign")
    ap.add_argument("spec", nargs="?", default=str(CAMPAIGNS / "f16-effectiveness-cg.toml"),
                    help="campaign spec (TOML) or the name of a shipped one")
    ap.add_argument("--out", required=True)
    ap.add_argument("--workers", type=int, default=None, help="default: the spec's")
    ap.add_argument("--t-final", type=float, default=None, help="default: the spec's, else "
                    "the scenario's")
    ap.add_argument("--build-dir", default="build/codegen")
    args = ap.parse_args(argv)
    try:
        spec = load_campaign_spec(args.spec)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.t_final is not None:
        spec = replace(spec, t_final=args.t_final)
    res = run_campaign(spec, args.out, workers=args.workers, build_dir=args.build_dir)
    print(_table(res["rows"], spec), end="")
    print(f"{res['ran']} runs in {res['wall_time_s']:.1f} s wall, {res['kept']} kept from "
          f"the records in {args.out}/runs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
