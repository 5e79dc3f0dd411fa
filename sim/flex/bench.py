"""Scaling benchmark of the flex workflow (``make bench``; ``python -m vfa.sim.flex.bench``).

For a range of panel counts: the number of states and the wall time of every stage -
model build, trim, exact linearization, reduction, output selection, design, certificate
check, code generation + compilation of the full-order rd1 closed loop - and the C time
per simulated second of that loop (the uncertain bank-to-turn case, ``--sim-seconds`` s);
then the growth exponent ``k`` of every stage, ``t ~ n^k``, fitted by least squares on
``log t`` against ``log n`` (states). Speed is reported, never asserted: the figures are
those of the machine and its load at the time.

Sizes: :data:`DEFAULT_PANELS` (24 to 72 states; measured 5.6 min wall on the 2-core machine
at load 11, 1.7 min of CPU incl. the compiler, so ~2 min unloaded); ``--full`` adds
:data:`FULL_PANELS` (up to 1000 states, the Vulture's 707 among them; the compilation of
each closed loop with the 82-state observer takes 10-30 min there, so expect an hour or
more); ``--panels 19,45`` (or ``VFA_FLEX_BENCH_PANELS``) chooses them.

Examples
--------
>>> fit_exponent([100, 200, 400], [1.0, 4.0, 16.0])
2.0
>>> parse_args(["--full"]).full
True
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Sequence

import numpy as np
from vfa.sim.loop.compiled import loop_library

from .closed_loop import prepare_case
from .workflow import WorkflowConfig, run_workflow

__all__ = ["run", "main", "parse_args", "fit_exponent", "measure", "format_table",
           "DEFAULT_PANELS", "FULL_PANELS", "STAGES_TIMED"]

DEFAULT_PANELS = (7, 15, 23, 31)
FULL_PANELS = (45, 97, 195, 345, 495)
#: Timed stages, in table order (``c_per_sim_s``: CPU seconds per simulated second).
STAGES_TIMED = ("build", "trim", "linearize", "reduction", "selection", "design",
                "certificate", "codegen_compile", "c_per_sim_s")


def fit_exponent(n: Sequence[float], t: Sequence[float]) -> float:
    """Slope of ``log t`` against ``log n`` (least squares; nan with fewer than 2 points).

    Parameters
    ----------
    n, t : sequence of float
        Sizes and times (non-positive times are left out).

    Returns
    -------
    float
    """
    n, t = np.asarray(n, dtype=float), np.asarray(t, dtype=float)
    ok = t > 0
    if ok.sum() < 2:
        return float("nan")
    return float(round(np.polyfit(np.log(n[ok]), np.log(t[ok]), 1)[0], 10))


def measure(n_panels: int, build_dir, sim_seconds: float = 20.0, dt: float = 0.01) -> dict:
    """The stage times of one size (module docstring).

    Parameters
    ----------
    n_panels : int
        Panels of :func:`vfa.model.flex.vulture_parameters`.
    build_dir : path
        Where the compiled closed-loop library is built.
    sim_seconds, dt : float
        Simulated time and step of the compiled run.

    Returns
    -------
    dict
        ``states``, ``reduced``, every :data:`STAGES_TIMED` entry (s), ``diverged``.
    """
    res = run_workflow(WorkflowConfig(n_panels=n_panels, closed_loop=False))
    tm = res.timing
    row = {"panels": n_panels, "states": res.model.n_x, "reduced": res.reduction.reduced.n,
           "design_plant": res.selection.plant.n, "build": tm["model_build"],
           "trim": tm["model_trim"], "linearize": tm["model_linearize"],
           "reduction": tm["reduction"], "selection": tm["selection"],
           "design": tm["design"], "certificate": tm["certificate"]}
    t0 = time.perf_counter()
    case = prepare_case(res, "rd1", "uncertain", sim_seconds, dt)
    row["loop_setup"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    loop_library(case.loop, build_dir)
    row["codegen_compile"] = time.perf_counter() - t0
    r = case.run("compiled", build_dir)
    row["c_per_sim_s"] = r.extra["cpu_time"] / max(r.t_end, 1e-12)
    row["sim_seconds"] = float(r.t_end)
    row["diverged"] = bool(r.diverged)
    return row


def _panels(args: argparse.Namespace) -> tuple[int, ...]:
    env = os.environ.get("VFA_FLEX_BENCH_PANELS")
    text = args.panels or env
    if text:
        return tuple(int(v) for v in text.split(","))
    return DEFAULT_PANELS + (FULL_PANELS if args.full else ())


def format_table(table: list[dict]) -> list[str]:
    """The printed lines: one row per size, then the fitted exponents."""
    head = ("N", "states", "red.", *STAGES_TIMED)
    lines = ["  " + " ".join(f"{h:>10s}" for h in head)]
    for m in table:
        vals = [f"{m['panels']:>10d}", f"{m['states']:>10d}", f"{m['reduced']:>10d}"]
        vals += [f"{m[k]:>10.3g}" for k in STAGES_TIMED]
        lines.append("  " + " ".join(vals) + ("  (diverged)" if m["diverged"] else ""))
    ns = [m["states"] for m in table]
    ex = [fit_exponent(ns, [m[k] for m in table]) for k in STAGES_TIMED]
    lines.append("  " + " ".join(f"{v:>10s}" for v in ("k", "", "")) + " "
                 + " ".join(f"{v:>10.2f}" for v in ex))
    return lines


def run(panels: Sequence[int] | None = None, build_dir=None,
        sim_seconds: float = 20.0) -> list[tuple[str, float, str]]:
    """``(label, value, unit)`` rows (the ``make bench`` convention of :mod:`vfa.sim.bench`):
    every size's stage times and real-time factor, then the exponents (default sizes:
    :data:`DEFAULT_PANELS`, or ``VFA_FLEX_BENCH_PANELS`` when set)."""
    panels = tuple(panels or _panels(parse_args([])))
    build_dir = build_dir or tempfile.mkdtemp(prefix="vfa-flex-bench-")
    table = [measure(N, build_dir, sim_seconds) for N in panels]
    return _rows(table)


def _rows(table: list[dict]) -> list[tuple[str, float, str]]:
    rows = []
    for m in table:
        rows += [(f"flex N={m['panels']} ({m['states']} states, reduced {m['reduced']}): {k}",
                  m[k], "s/s" if k == "c_per_sim_s" else "s") for k in STAGES_TIMED]
        rows.append((f"flex N={m['panels']}: compiled real-time factor",
                     1.0 / m["c_per_sim_s"], "x"))
    ns = [m["states"] for m in table]
    rows += [(f"flex growth exponent of {k} (t ~ n^k)", fit_exponent(ns, [m[k] for m in table]),
              "-") for k in STAGES_TIMED]
    return rows


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Options of :func:`main`."""
    p = argparse.ArgumentParser(prog="python -m vfa.sim.flex.bench",
                                description="scaling benchmark of the flex workflow")
    p.add_argument("--full", action="store_true",
                   help=f"add N = {', '.join(map(str, FULL_PANELS))} (up to 1000 states)")
    p.add_argument("--panels", default=None, help="comma-separated odd panel counts >= 7")
    p.add_argument("--sim-seconds", type=float, default=20.0,
                   help="simulated seconds of the compiled run (default 20)")
    p.add_argument("--build-dir", default=None, help="where the libraries are compiled")
    return p.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Measure the sizes of the options and print the scaling table (module docstring).

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0.
    """
    args = parse_args(argv)
    build_dir = args.build_dir or tempfile.mkdtemp(prefix="vfa-flex-bench-")
    print("[bench] vfa.sim.flex: stage wall times (s), c_per_sim_s = C CPU s per simulated s")
    table = []
    for N in _panels(args):
        table.append(measure(N, build_dir, args.sim_seconds))
        m = table[-1]
        print(f"  N={N}: {m['states']} states done (real-time factor "
              f"{1.0 / m['c_per_sim_s']:.0f}x)", flush=True)
    for line in format_table(table):
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
