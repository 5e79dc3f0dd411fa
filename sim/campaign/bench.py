"""Campaign benchmark: throughput with 1 and 2 workers (and 2 workers with ``--batch``, the
lane-batched loop), the 1000 x 600 s rd3 campaign (batched), the
40-run determinism check (1 vs 2 workers, interrupted + resumed) and threaded workers on an
external scheduler (1, 2, 4 threads and 2 x 2, each twice, against the LocalCluster).

``run()`` returns ``(label, value, unit)`` rows for ``make bench`` (``sim/bench.py``).
Environment knobs: ``VFA_BENCH_CAMPAIGN_RUNS`` (default 1000) for the big campaign,
``VFA_BENCH_BACKEND`` (default ``compiled``; the python backend falls back with a note and
the big campaign is then *estimated* from the measured per-run time, labelled as such).

Examples
--------
>>> rows = run()  # doctest: +SKIP
"""

from __future__ import annotations

import io
import os
import tempfile
import time
from pathlib import Path

from .batching import DEFAULT_BATCH, LANES
from .execute import run_campaign
from .external import dask_processes
from .journal import read_journal
from .spec import load_spec

__all__ = ["determinism_check", "run", "threaded_workers", "throughput"]

_VOLATILE = {"wall_time", "worker", "run_wall_time", "wall_time_s", "wall_per_sim_second"}


def _stable(records: dict) -> dict:
    out = {}
    for k, r in records.items():
        r = {a: b for a, b in r.items() if a not in _VOLATILE}
        r["metrics"] = {a: b for a, b in r.get("metrics", {}).items() if a not in _VOLATILE}
        out[k] = r
    return out


def _spec(runs: int, t_final: float, controllers: tuple[str, ...] | None = None,
          backend: str | None = None):
    from dataclasses import replace

    spec = load_spec("campaigns/actuators.toml").with_overrides(
        runs=runs, t_final=t_final, backend=backend or os.environ.get("VFA_BENCH_BACKEND"))
    if controllers:
        spec = replace(spec, controllers=tuple(controllers))
    return spec


def determinism_check(out_dir: str | Path, runs: int = 40, t_final: float = 60.0,
                      backend: str | None = None) -> dict:
    """Run the default campaign (``runs`` samples, ``t_final``) with 1 worker, with 2 workers,
    and with 2 workers interrupted half-way and resumed; compare every per-run record
    (wall times and worker names excluded)."""
    out_dir = Path(out_dir)
    spec = _spec(runs, t_final, backend=backend)
    n = runs * len(spec.controllers)
    quiet = io.StringIO()
    a = run_campaign(spec, out_dir / "w1", workers=1, progress=False, write_plots=False,
                     stream=quiet)
    b = run_campaign(spec, out_dir / "w2", workers=2, progress=False, write_plots=False,
                     stream=quiet)
    c1 = run_campaign(spec, out_dir / "ir", workers=2, progress=False, write_plots=False,
                      stop_after=n // 2, stream=quiet)
    c2 = run_campaign(spec, out_dir / "ir", workers=2, progress=False, write_plots=False,
                      stream=quiet)
    ja, jb, jc = (_stable(read_journal(p / "journal.jsonl"))
                  for p in (a.out_dir, b.out_dir, c2.out_dir))
    statuses: dict[str, int] = {}
    for r in ja.values():
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    return {
        "runs": n, "backend": a.backend, "note": a.backend_note,
        "identical_1_vs_2_workers": ja == jb and len(ja) == n,
        "identical_after_resume": ja == jc and c1.interrupted and c2.n_skipped >= n // 2
        and c2.n_new + c2.n_skipped == n,
        "skipped_on_resume": c2.n_skipped, "statuses": statuses,
        "wall_1_worker": a.wall_time, "wall_2_workers": b.wall_time,
    }


def throughput(runs: int, t_final: float, workers: int, controllers=("rd3",),
               backend: str | None = None, batch: int = 1) -> dict:
    """Fresh campaign of ``runs`` runs (``batch`` runs per task): total and steady-state
    rates, wall time, backend, status counts and the median simulated time per run."""
    spec = _spec(runs, t_final, controllers, backend)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        out = run_campaign(spec, Path(d) / "c", workers=workers, progress=False,
                           write_plots=False, stream=io.StringIO(), batch=batch)
        wall = time.perf_counter() - t0
    statuses: dict[str, int] = {}
    t_end = []
    for r in out.records:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        t_end.append(float(r.get("metrics", {}).get("t_end") or 0.0))
    t_end.sort()
    return {"rate": out.n_new / wall, "steady": out.steady_runs_per_second, "wall": wall,
            "backend": out.backend, "note": out.backend_note, "statuses": statuses,
            "median_t_end": t_end[len(t_end) // 2] if t_end else 0.0}


#: Threads per worker process of the external-scheduler configurations.
THREAD_CONFIGS = ((1,), (2,), (4,), (2, 2))


def threaded_workers(runs: int = 60, t_final: float = 60.0,
                     configs: tuple[tuple[int, ...], ...] = THREAD_CONFIGS
                     ) -> list[tuple[str, float, str]]:
    """The default campaign (``runs`` samples x its controllers) on the process LocalCluster
    (2 single-threaded workers), then twice on ``dask scheduler`` + ``dask worker`` processes
    with each thread configuration: wall times and whether every per-run record equals the
    LocalCluster's."""
    spec = _spec(runs, t_final)
    tag = f"campaign {runs} x {len(spec.controllers)} controllers x {t_final:g} s"
    rows: list[tuple[str, float, str]] = []
    with tempfile.TemporaryDirectory() as d:
        ref = run_campaign(spec, Path(d) / "local", workers=2, progress=False,
                           write_plots=False, stream=io.StringIO())
        want = _stable(read_journal(ref.out_dir / "journal.jsonl"))
        rows.append((f"{tag}: LocalCluster 2 processes, wall", ref.wall_time, "s"))
        for threads in configs:
            name = " + ".join(f"{n} thr" for n in threads)
            with dask_processes(Path(d) / f"dask-{len(rows)}", list(threads)) as (addr, _):
                for attempt in (1, 2):
                    out = run_campaign(spec, Path(d) / f"t{len(rows)}", scheduler=addr,
                                       progress=False, write_plots=False, stream=io.StringIO())
                    same = _stable(read_journal(out.out_dir / "journal.jsonl")) == want
                    rows.append((f"{tag}: scheduler, workers {name}, run {attempt}: wall",
                                 out.wall_time, "s"))
                    rows.append((f"{tag}: scheduler, workers {name}, run {attempt}: records "
                                 "equal to LocalCluster", float(same and not out.stalled), "bool"))
    return rows


def run() -> list[tuple[str, float, str]]:
    """Benchmark rows (see the module docstring)."""
    rows: list[tuple[str, float, str]] = []
    n_big = int(os.environ.get("VFA_BENCH_CAMPAIGN_RUNS", "1000"))
    probe_runs, probe_t = 40, 600.0
    a = throughput(probe_runs, probe_t, workers=1)
    backend = a["backend"]
    if backend != "compiled":  # python backend: probe with shorter runs, extrapolate
        probe_t = 60.0
        a = throughput(probe_runs, probe_t, workers=1, backend="python")
    b = throughput(probe_runs, probe_t, workers=2, backend=backend)
    tag = f"{probe_runs} rd3 runs x {probe_t:g} s ({backend}"
    for n, r in (("1 worker", a), ("2 workers", b)):
        rows.append((f"campaign {tag}), {n}: runs/s incl. cluster start", r["rate"], "runs/s"))
        rows.append((f"campaign {tag}), {n}: steady-state runs/s", r["steady"], "runs/s"))
    rows.append(("campaign scaling efficiency 2 workers (steady rate2 / 2 rate1)",
                 b["steady"] / (2 * a["steady"]), "-"))
    if backend == "compiled":  # the same probe in batches (vfa campaign's default --batch)
        bb = throughput(probe_runs, probe_t, workers=2, backend=backend, batch=DEFAULT_BATCH)
        rows.append((f"campaign {tag}), 2 workers, --batch {DEFAULT_BATCH} ({LANES} lanes): "
                     "runs/s incl. cluster start", bb["rate"], "runs/s"))
        rows.append((f"campaign {tag}), 2 workers, --batch {DEFAULT_BATCH}: wall / --batch 1 "
                     "wall (same run)", bb["wall"] / b["wall"], "x"))
    rows.append((f"campaign probe: median simulated time per run (of {probe_t:g} s)",
                 b["median_t_end"], "s"))
    rows.append(("campaign probe: runs that diverged", float(b["statuses"].get("diverged", 0)),
                 "runs"))
    if backend == "compiled":
        big = throughput(n_big, 600.0, workers=2, backend="compiled", batch=DEFAULT_BATCH)
        rows.append((f"campaign {n_big} rd3 runs x 600 s, 2 workers (compiled, --batch "
                     f"{DEFAULT_BATCH}, {LANES} lanes): wall (goal <= 120 s)", big["wall"], "s"))
        rows.append((f"campaign {n_big} rd3 runs: median simulated time per run",
                     big["median_t_end"], "s"))
        rows.append((f"campaign {n_big} rd3 runs: diverged",
                     float(big["statuses"].get("diverged", 0)), "runs"))
    else:
        est = n_big * (600.0 / probe_t) / b["steady"]
        rows.append((f"campaign {n_big} rd3 runs x 600 s, 2 workers ESTIMATED (python "
                     "backend, compiled unavailable)", est, "s"))
    with tempfile.TemporaryDirectory() as d:
        det = determinism_check(d, runs=40, t_final=60.0, backend=backend)
    rows.append((f"campaign 40 samples x {len(_spec(1, 1.0).controllers)} controllers, 60 s: "
                 "identical 1 vs 2 workers", float(det["identical_1_vs_2_workers"]), "bool"))
    rows.append(("campaign 40-sample check: identical after interrupt + resume",
                 float(det["identical_after_resume"]), "bool"))
    rows += threaded_workers()
    if a["note"]:
        rows.append((f"campaign backend note: {a['note'][:60]}", 0.0, "-"))
    return rows


if __name__ == "__main__":
    import sys

    rows = threaded_workers() if sys.argv[1:] == ["--threads"] else run()
    for label, value, unit in rows:
        print(f"  {label:<70s} {value:12.4g} {unit}")
