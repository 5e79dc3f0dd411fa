"""Controller-layer benchmark: wall time of ``vfa tables`` on the default grid.

:func:`run` uses ``out/trim_grid.json`` when it exists, else computes the default 25-point
grid with ``vfa.model`` (not timed), then times :func:`~vfa.controller.tables.build_tables`
(rd1, rd2, rd3 at every point = 75 certified designs; target < 10 s) and reports the
per-design share and how many designs certified (the build fails if any is not).

Examples
--------
>>> rows = run()  # doctest: +SKIP
>>> rows[1][1]
75.0
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from vfa.model import build_model, trim_grid
from vfa.model.grid import write_trim_grid

__all__ = ["run"]


def _grid_file(tmp: Path) -> Path:
    p = Path("out/trim_grid.json")
    if p.exists():
        return p
    m = build_model("thesis")
    return write_trim_grid(tmp / "trim_grid.json", m, trim_grid(m))


def _vfa_cmd() -> list[str]:
    exe = Path(sys.executable).with_name("vfa")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "vfa.sim.cli"]


def run() -> list[tuple[str, float, str]]:
    """``[(label, value, unit), ...]`` for ``make bench``."""
    rows: list[tuple[str, float, str]] = []
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        grid = _grid_file(tmp)
        for label, extra in (("default BLAS threads", {}),
                             ("OPENBLAS_NUM_THREADS=1", {"OPENBLAS_NUM_THREADS": "1",
                                                         "OMP_NUM_THREADS": "1"})):
            out = tmp / label.replace(" ", "_").replace("=", "")
            env = {**os.environ, **extra}
            t0 = time.perf_counter()
            res = subprocess.run([*_vfa_cmd(), "tables", "--grid", str(grid), "--out",
                                  str(out), "--quiet"], env=env, capture_output=True,
                                 text=True)
            wall = time.perf_counter() - t0
            if res.returncode != 0:
                rows.append((f"vfa tables ({label}) FAILED: {res.stderr.strip()[:80]}",
                             wall, "s"))
                continue
            doc = json.loads((out / "tables.json").read_text())
            n = sum(len(p["designs"]) for p in doc["points"])
            ok = sum(1 for p in doc["points"] for d in p["designs"].values()
                     if d["spr"]["certified"])
            rows.append((f"vfa tables, default grid, wall time ({label})", wall, "s"))
            rows.append((f"vfa tables ({label}): certified designs", float(ok), f"of {n}"))
    return rows


if __name__ == "__main__":  # pragma: no cover
    for label, value, unit in run():
        print(f"{label:<60s} {value:12.4g} {unit}")
