"""Compiled runs from several threads at once equal sequential runs bit for bit: through the
direct API (``run_compiled`` from a thread pool) and on a Dask worker with two threads (the
usual ``dask worker --nthreads 2`` setup of an existing scheduler)."""

from __future__ import annotations

import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from vfa.codegen.run import run_compiled

ARRAYS = ("t", "x", "u", "y", "z", "params", "delta", "delta_rate", "surf", "x_final",
          "xc_final")


def _same(a, b) -> bool:
    return all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ARRAYS) and \
        (a.diverged, a.n_steps) == (b.diverged, b.n_steps)


def _noisy(sc, seed: int):
    from vfa.sim.scenario import NoiseSpec

    return sc.replace(t_final=6.0, seed=seed, noise=NoiseSpec(input_std=0.01, output_std=0.01))


@pytest.mark.parametrize("kind", ["rd2", "rd3"])
def test_cg_thread_pool_runs_equal_sequential(fig6, controllers, libraries, build_dir, kind):
    """Eight noisy runs (different seeds) on 4 threads: each equals its sequential run."""
    sc, plant = fig6
    ctrl = controllers[kind]
    scs = [_noisy(sc, seed) for seed in range(8)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        seq = [run_compiled(s, ctrl, plant=plant, build_dir=build_dir) for s in scs]
        with ThreadPoolExecutor(max_workers=4) as pool:
            par = list(pool.map(lambda s: run_compiled(s, ctrl, plant=plant,
                                                       build_dir=build_dir), scs))
    assert len({r.x[-1, 0] for r in seq}) > 1  # the seeds give different runs
    for i, (a, b) in enumerate(zip(seq, par, strict=True)):
        assert _same(a, b), f"run {i} differs between a thread and the sequential run"


def test_cg_dask_worker_two_threads_equals_sequential(fig6, libraries, build_dir):
    """A Dask worker with ``nthreads = 2`` runs compiled simulations concurrently (the
    campaign's remote-scheduler path): every result equals the same run done in this process
    one after the other."""
    distributed = pytest.importorskip("distributed")
    from vfa.codegen import cache
    from vfa.sim.campaign.adapter import trajectory

    kinds = ("rd2", "rd3")
    context = {"build_dir": str(build_dir), "source_hash": cache.source_hash(),
               "libraries": {k: str(libraries[k].shared) for k in kinds}}
    jobs = [({"t_final": 6.0, "seed": s, "noise.input_std": 0.01, "noise.output_std": 0.01},
             k) for s in range(4) for k in kinds]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        seq = [trajectory("fig6-1b", p, k, "compiled", context) for p, k in jobs]
        with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True,
                                      dashboard_address=":0") as cluster, \
                distributed.Client(cluster) as client:
            futs = [client.submit(trajectory, "fig6-1b", p, k, "compiled", context,
                                  pure=False) for p, k in jobs]
            par = client.gather(futs)
    for (p, k), a, b in zip(jobs, seq, par, strict=True):
        assert _same(a, b), f"{k} seed {p['seed']}: Dask 2-thread worker != sequential"
