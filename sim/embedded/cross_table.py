"""The flight-processor table of codegen/README.md (target x precision), measured.

One idea: ``python -m vfa.sim.embedded.cross_table [--kind rd1]`` records 1,000 steps of a compiled
fig6-1b run (commands from 5 s, 1,000 steps from 5 s on, at the law's sampled-data step
:func:`vfa.codegen.held_step.sampled_step`: 5 ms, rd3 2 ms), cross-compiles the law's controller
unit for every target and precision (:func:`vfa.codegen.cross.cross_build`), runs the
recorded inputs on the emulated CPU (:func:`vfa.codegen.emulate.run_emulated`; x86-64
natively) and writes sizes, stack (static bound / measured), instructions per step and the
error against the x86-64 double build between the ``<!-- cross-table-<kind> -->`` markers
of codegen/README.md, under a header naming command, machine, date and code version.
Cortex-M4 double (soft-float, ~50x the instructions) runs the first 50 steps.

Examples
--------
>>> ROWS[0], ROWS[-1]
(('x86-64', 'double'), ('cortex-m4', 'single'))
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
from vfa.codegen.cross import cross_build
from vfa.codegen.emulate import build_harness, run_emulated, run_native
from vfa.codegen.held_step import sampled_step
from vfa.sim.embedded.precision_table import README
from vfa.sim.generated_header import code_label, header, machine, today
from vfa.sim.loop.controllers import build_controller, build_design
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario

__all__ = ["ROWS", "measure", "table", "main"]

ROWS: tuple[tuple[str, str], ...] = tuple((t, p) for t in ("x86-64", "aarch64", "cortex-m7",
                                                            "cortex-m4")
                                          for p in ("double", "single"))
N_STEPS, N_SOFT = 1000, 50


def _early(sc, first: float = 5.0):
    t0 = min(t for _, ch in sc.commands.channels for t, _ in ch.steps)
    chans = tuple((n, dataclasses.replace(ch, steps=tuple((t - t0 + first, v)
                                                           for t, v in ch.steps)))
                  for n, ch in sc.commands.channels)
    return sc.replace(commands=dataclasses.replace(sc.commands, channels=chans))


def measure(kind: str, build_dir: str | None = None, soft_float: bool = True) -> list[dict]:
    """One record per :data:`ROWS` entry for ``kind`` on fig6-1b (without Cortex-M4 double
    unless ``soft_float``: its harness links musl, which a cold zig cache builds first)."""
    sc = _early(load_scenario("fig6-1b"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        law = build_controller(sc, kind, design=build_design(sc, kind))
        h = sampled_step(law, sc.dt)
        sc = sc.replace(dt=h, log_dt=h)
        res = simulate(sc, law, backend="compiled", t_final=11.0, build_dir=build_dir)
    k0 = round(5.0 / sc.dt)
    U = np.column_stack([res.y, res.z_cmd, res.extra["sched"]])[k0:k0 + N_STEPS]
    nu = len(law.u_names)
    out, ref = [], None
    with tempfile.TemporaryDirectory() as d:
        for target, prec in ROWS:
            soft = target == "cortex-m4" and prec == "double"
            if soft and not soft_float:
                continue
            rep = cross_build(law, target, d, prec, allow_unvalidated=True)
            hz = build_harness(rep, U[:N_SOFT] if soft else U, d, sc.dt)
            if target == "x86-64":
                u, st = run_native(hz, nu)
                ips, stack = None, None
                if prec == "double":
                    ref = u
            else:
                run = run_emulated(hz, nu)
                u, st, stack = run.u, run.status, run.stack_bytes
                ips = float(run.instructions_per_step.mean())
            err = float(np.abs(u - ref[:u.shape[0]]).max() / np.abs(ref[:u.shape[0]]).max())
            out.append({"kind": kind, "target": target, "precision": prec,
                        "bytes": rep["bytes"], "stack_static": rep["stack_bytes"],
                        "stack_measured": stack, "instructions_per_step": ips,
                        "steps": int(u.shape[0]), "status_ok": bool((st == 0).all()),
                        "error": err, "libc": hz["libc"], "measured": today(),
                        "machine": machine(), "code": code_label()})
    return out


def table(rows: list[dict]) -> str:
    """The markdown block of one kind's measured ``rows``."""
    kind = rows[0]["kind"]
    head = "##" + header(f"Flight processors, {kind}", f"python -m vfa.sim.embedded.cross_table "
                         f"--kind {kind}", measured=[r["measured"] for r in rows],
                         machines=[rows[0]["machine"]], code=rows[0]["code"])
    lines = [head, "", f"| {kind} | precision | .text | .rodata | .data/.bss | stack static "
             "/ measured (B) | instructions per step | error vs x86-64 double | C library |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        b = r["bytes"]
        ips = "-" if r["instructions_per_step"] is None else f"{r['instructions_per_step']:,.0f}"
        stack = f"{r['stack_static']:,} / " + ("-" if r["stack_measured"] is None
                                                 else f"{r['stack_measured']:,}")
        err = "0 (reference)" if r["target"] == "x86-64" and r["precision"] == "double" \
            else f"{r['error']:.2g}"
        steps = "" if r["steps"] == N_STEPS else f" ({r['steps']} steps)"
        lines.append(f"| {r['target']} | {r['precision']} | {b['.text']:,} | {b['.rodata']:,} "
                     f"| {b['.data']} / {b['.bss']} | {stack} | {ips}{steps} | {err} | "
                     f"{r['libc']} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Measure ``--kind`` and rewrite its README block."""
    ap = argparse.ArgumentParser(prog="python -m vfa.sim.embedded.cross_table")
    ap.add_argument("--kind", default="rd1", choices=("baseline", "rd1", "rd2", "rd3"))
    ap.add_argument("--readme", default=str(README))
    ap.add_argument("--no-soft-float", action="store_true",
                    help="skip Cortex-M4 double (soft-float: its harness needs musl)")
    args = ap.parse_args(argv)
    block = table(measure(args.kind, soft_float=not args.no_soft_float))
    readme = Path(args.readme)
    text = readme.read_text()
    begin, end = f"<!-- cross-table-{args.kind} -->", f"<!-- /cross-table-{args.kind} -->"
    a, b = text.index(begin), text.index(end)
    readme.write_text(text[:a + len(begin)] + "\n" + block + "\n" + text[b:])
    print(block)
    return 0


if __name__ == "__main__":
    sys.exit(main())
