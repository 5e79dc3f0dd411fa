"""Compiled runs from several threads at once equal sequential runs bit for bit: through the
simulator's entry point (``vfa.sim.loop.simulate.simulate(..., backend="compiled")``) from a thread
pool, and on a Dask worker with two threads (the usual ``dask worker --nthreads 2`` setup of
an existing scheduler), the law shipped to the worker by Dask's serialization (pickle)."""

from __future__ import annotations

import pickle
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from vfa.sim.loop.simulate import simulate

ARRAYS = ("t", "x", "u", "y", "z", "z_cmd", "params", "delta", "delta_rate", "surf", "xc0",
          "x_final", "xc_final")


def _same(a, b) -> bool:
    return all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ARRAYS) and \
        (a.diverged, a.reason, a.n_steps) == (b.diverged, b.reason, b.n_steps)


def _noisy(sc, seed: int):
    from vfa.sim.scenarios.scenario import NoiseSpec

    return sc.replace(t_final=6.0, seed=seed, noise=NoiseSpec(input_std=0.01, output_std=0.01))


@pytest.mark.parametrize("kind", ["rd2", "rd3"])
def test_cg_thread_pool_runs_equal_sequential(fig6, controllers, libraries, build_dir, kind):
    """Eight noisy runs (different seeds) on 4 threads: each equals its sequential run, and
    every run used the session's library."""
    sc, plant = fig6
    law = controllers[kind]
    scs = [_noisy(sc, seed) for seed in range(8)]

    def run(s):
        return simulate(s, law, backend="compiled", plant=plant, build_dir=build_dir)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        seq = [run(s) for s in scs]
        with ThreadPoolExecutor(max_workers=4) as pool:
            par = list(pool.map(run, scs))
    assert len({r.x[-1, 0] for r in seq}) > 1  # the seeds give different runs
    for i, (a, b) in enumerate(zip(seq, par, strict=True)):
        assert b.extra["library"] == str(libraries[kind].shared)
        assert _same(a, b), f"run {i} differs between a thread and the sequential run"


def test_cg_dask_worker_two_threads_equals_sequential(fig6, controllers, libraries,
                                                      build_dir):
    """A Dask worker process with ``nthreads = 2`` runs compiled simulations concurrently
    (``simulate`` is importable on the worker; the law travels through Dask's serialization):
    every result equals the same run done in this process one after the other, with the same
    library (the worker finds the session's build current by its content hash)."""
    distributed = pytest.importorskip("distributed")
    sc, plant = fig6
    kinds = ("rd2", "rd3")
    jobs = [(_noisy(sc, s), k) for s in range(4) for k in kinds]
    kw = {"backend": "compiled", "build_dir": str(build_dir)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        seq = [simulate(s, controllers[k], plant=plant, **kw) for s, k in jobs]
        with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True,
                                      dashboard_address=":0") as cluster, \
                distributed.Client(cluster) as client:
            assert list(client.nthreads().values()) == [2]
            futs = [client.submit(simulate, s, controllers[k], pure=False, **kw)
                    for s, k in jobs]
            par = client.gather(futs)
    for (s, k), a, b in zip(jobs, seq, par, strict=True):
        assert b.extra["library"] == str(libraries[k].shared)
        assert _same(a, b), f"{k} seed {s.seed}: Dask 2-thread worker != sequential"


@pytest.mark.parametrize("kind", ["baseline", "rd1", "rd2", "rd3"])
@pytest.mark.parametrize("serializer", ["pickle", "cloudpickle"])
def test_cg_law_round_trips_for_workers(controllers, serializer, kind):
    """What a worker receives: ``Law`` supports pickling (``__getstate__`` drops the
    per-thread evaluators; the configurations' read-only projection maps travel as dicts).
    After a standard-pickle (multiprocessing, Dask's first choice) or cloudpickle (Dask's
    fallback) round trip the law evaluates bit-identically, has the same configuration and
    hashes to the same library (same serialized Function)."""
    from vfa.codegen.build import build_inputs

    mod = pickle if serializer == "pickle" else pytest.importorskip("cloudpickle")
    law = controllers[kind]
    back = mod.loads(mod.dumps(law))
    args = (law.xc0 + 1e-3, np.full(len(law.y_names), 1e-3), np.full(len(law.z_names), 1e-3),
            0.17)
    assert all(np.array_equal(a, b) for a, b in zip(law.evaluate(*args), back.evaluate(*args),
                                                    strict=True))
    assert back.config == law.config
    assert build_inputs(back, None) == build_inputs(law, None)


def test_cg_symbolic_construction_from_threads_is_safe(fig6, designs):
    """Laws and closed loops built on 4 threads at once (what a Dask worker with 2 threads
    does per run) are the same expression graphs as sequentially built ones, so their
    compiled-library keys agree. (Construction holds vfa.model.sxlock.SX_LOCK because
    CasADi's SX reference counts are not atomic; on this machine the test also passed with the
    lock removed - the GIL serialises the SWIG calls - so it guards the result, not the lock.)"""
    from vfa.controller.runtime import make_controller
    from vfa.sim.loop.closed_loop import _CACHE, closed_loop

    _, plant = fig6
    kinds = ("rd1", "rd2", "rd3", "baseline") * 2

    def opts(kind):
        return {} if kind == "baseline" else {"sigma": 1e-3}

    def build(kind):
        law = make_controller(kind, designs[kind], **opts(kind))
        _CACHE.clear()  # force the closed-loop construction as well
        return law.digest, closed_loop(plant.model, law).digests["step"]

    with ThreadPoolExecutor(max_workers=4) as pool:
        out = list(pool.map(build, kinds))
    for kind, (law_digest, step_digest) in zip(kinds, out, strict=True):
        ref = make_controller(kind, designs[kind], **opts(kind))
        _CACHE.clear()
        assert (law_digest, step_digest) == (ref.digest,
                                             closed_loop(plant.model, ref).digests["step"]), kind
