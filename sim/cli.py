"""The ``vfa`` command line: one dispatcher, one sub-command module per layer.

Each layer owns its sub-commands in its own ``cli.py`` with a ``register(subparsers)``
function (``vfa.model.cli``, ``vfa.controller.cli``, ``vfa.codegen.cli``, ``vfa.sim.commands``).
This module only wires them together and turns the layers' typed errors into a one-line
message and a non-zero exit code (set ``VFA_DEBUG=1`` for the traceback).

Examples
--------
>>> main(["--help"])  # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# The designs and simulations work on matrices of size ~10: multithreaded BLAS only adds
# synchronisation cost (measured: `vfa tables` 7 s single-threaded vs 28 s with 2 threads).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

#: Modules that contribute sub-commands, in data-path order.
COMMAND_MODULES = (
    "vfa.model.cli",
    "vfa.controller.cli",
    "vfa.codegen.cli",
    "vfa.sim.commands",
    "vfa.sim.campaign.cli",
)

#: Exceptions that are user-facing failures (bad input, infeasible trim, violated assumption).
USER_ERRORS: tuple[type[BaseException], ...] = (ValueError, RuntimeError, OSError, KeyError)


def build_parser() -> argparse.ArgumentParser:
    """Return the top-level parser with every layer's sub-commands registered."""
    parser = argparse.ArgumentParser(
        prog="vfa",
        description="Adaptive output-feedback control of very flexible aircraft (Qu 2016).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:  # a layer not yet built contributes nothing
            if exc.name != name:
                raise
            continue
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``vfa`` command line and return the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        rc = args.func(args)
    except USER_ERRORS as exc:
        if os.environ.get("VFA_DEBUG"):
            raise
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"vfa {args.command}: error: {msg}", file=sys.stderr)
        return 2
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
