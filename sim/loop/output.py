"""Writing a run: ``metrics.json`` (metrics + meta) and ``trajectory.npz``, atomically.

Files are written to temporary names in the output directory and renamed at the end, so a
failing command leaves no partial output. ``meta`` carries the scenario configuration, the
seed, the code version (``vfa`` version and ``git describe``), the sha256 of the trajectory
arrays and the content hash (sha256 of the canonical JSON of the payload, i.e. everything
but ``meta``; timing fields are excluded from the hash so identical runs hash identically).
``trajectory.npz`` is stored uncompressed (``np.savez``): deflating the logged doubles saves
~22 % of the file and cost 2.1 s of the 9.4 s default fig6-1b rd3 command (12 ms stored;
issue 17).

Examples
--------
>>> h1 = trajectory_hash({"t": np.arange(3.0)}); h2 = trajectory_hash({"t": np.arange(3.0)})
>>> h1 == h2
True
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from vfa.controller.plants.plant import to_jsonable
from vfa.model.provenance import code_version, content_hash
from vfa.sim.loop.simulate import SimResult

__all__ = ["trajectory_arrays", "trajectory_hash", "write_run", "make_meta", "atomic_write"]

TIMING_KEYS = ("wall_time_s", "wall_per_sim_second")


def trajectory_arrays(res: SimResult) -> dict[str, np.ndarray]:
    """Arrays of ``trajectory.npz``: t, x, u, z, z_cmd, y, params (+ names and extras)."""
    p = res.plant
    return {
        "t": res.t, "x": res.x, "u": res.u, "z": res.z, "z_cmd": res.z_cmd, "y": res.y,
        "params": res.params, "z_cmd_raw": res.z_cmd_raw, "delta": res.delta,
        "delta_rate": res.delta_rate, "surf": res.surf,
        "state_names": np.array(p.state_names), "y_names": np.array(p.y_names),
        "z_names": np.array(p.z_names), "u_names": np.array(p.u_names),
    }


def trajectory_hash(arrays: dict[str, np.ndarray]) -> str:
    """``sha256:`` over names, dtypes, shapes and bytes of the arrays (sorted by name)."""
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return "sha256:" + h.hexdigest()


def _code_version() -> dict[str, str]:
    try:
        return dict(code_version("vfa.sim"))
    except Exception:  # pragma: no cover - provenance is best effort
        return {"vfa": "unknown"}


def make_meta(res: SimResult, payload: dict[str, Any], arrays: dict[str, np.ndarray],
              extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """``meta`` block: scenario config, seed, code version, hashes."""
    hashed = {k: v for k, v in payload.items() if k not in TIMING_KEYS}
    meta = {
        "scenario": res.scenario.to_dict(),
        "seed": int(res.seed),
        "dt": res.dt,
        "controller": res.controller_name,
        "plant": res.plant.meta,
        "code_version": _code_version(),
        "trajectory_sha256": trajectory_hash(arrays),
        "content_hash": content_hash(hashed),
    }
    if extra:
        meta.update(extra)
    return meta


def atomic_write(path: Path, write) -> None:
    """Call ``write(tmp_path)`` and rename the temporary file to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _save_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def write_run(res: SimResult, metrics: dict[str, Any], out_dir: Path,
              extra_meta: dict[str, Any] | None = None) -> dict[str, Path]:
    """Write ``metrics.json`` and ``trajectory.npz`` into ``out_dir``; returns the paths."""
    out_dir = Path(out_dir)
    arrays = trajectory_arrays(res)

    payload = to_jsonable(metrics)
    doc = dict(payload)
    doc["meta"] = to_jsonable(make_meta(res, payload, arrays, extra_meta))
    mpath, tpath = out_dir / "metrics.json", out_dir / "trajectory.npz"
    atomic_write(tpath, lambda p: _save_npz(p, arrays))
    atomic_write(mpath, lambda p: p.write_text(json.dumps(doc, indent=2, sort_keys=True)))
    return {"metrics": mpath, "trajectory": tpath}
