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
import math
import os
import sys

# The designs and simulations work on matrices of size ~10: multithreaded BLAS only adds
# synchronisation cost (measured: `vfa tables` 7 s single-threaded vs 28 s with 2 threads).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

#: Modules that contribute sub-commands, in data-path order, with the sub-commands each
#: registers (``tests/sim/test_sim_cli.py`` checks the names against ``register``): ``vfa
#: COMMAND ...`` imports only the module of COMMAND, so ``vfa sim`` does not load
#: python-control through the design commands (issue 17, start-up).
COMMANDS: dict[str, tuple[str, ...]] = {
    "vfa.model.cli": ("trim-grid", "plot-trim"),
    "vfa.controller.cli": ("design", "tables"),
    "vfa.codegen.cli": (),
    "vfa.sim.commands": ("sim", "demo", "sweep", "codegen"),
    "vfa.sim.analysis.analyze": ("analyze",),
    "vfa.sim.scenario_cli": ("scenario",),
    "vfa.sim.campaign.cli": ("campaign",),
    "vfa.sim.flex.cli": ("flex",),
    "vfa.sim.jsbsim.cli": ("jsbsim",),
}
COMMAND_MODULES = tuple(COMMANDS)

#: Exceptions that are user-facing failures (bad input, infeasible trim, violated assumption).
USER_ERRORS: tuple[type[BaseException], ...] = (ValueError, RuntimeError, OSError, KeyError)


#: Time options (``args`` attribute, flag) every sub-command that has them gets checked
#: before it runs: a finite number of seconds > 0 (``--dt`` may also be ``auto``).
TIME_OPTIONS: tuple[tuple[str, str], ...] = (("dt", "--dt"), ("t_final", "--t-final"),
                                             ("log_dt", "--log-dt"))


def check_time_options(args: argparse.Namespace) -> None:
    """Refuse a zero, negative, non-finite or non-numeric ``--dt``/``--t-final``/``--log-dt``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments; options a sub-command does not have are skipped.

    Raises
    ------
    ValueError
        Naming the option and the value (the dispatcher prints it and exits 2).

    Examples
    --------
    >>> check_time_options(argparse.Namespace(dt="auto", t_final=20.0))
    >>> check_time_options(argparse.Namespace(dt="0"))
    Traceback (most recent call last):
    ...
    ValueError: --dt must be a positive finite number of seconds or 'auto', got '0'
    """
    for attr, flag in TIME_OPTIONS:
        value = getattr(args, attr, None)
        if value is None or (attr == "dt" and value == "auto"):
            continue
        what = "a positive finite number of seconds" + (" or 'auto'" if attr == "dt" else "")
        try:
            x = float(value)
        except (TypeError, ValueError):
            kind = "a number or 'auto'" if attr == "dt" else "a number"
            raise ValueError(f"{flag} must be {kind}, got {value!r}") from None
        if not (math.isfinite(x) and x > 0):
            shown = value if isinstance(value, str) else f"{x:g}"
            raise ValueError(f"{flag} must be {what}, got {shown!r}")


def _modules_for(argv: list[str] | None) -> tuple[str, ...]:
    """The command modules to load for ``argv``: the one owning its first word when that is
    a known sub-command, every module otherwise (``--help``, a typo: argparse then lists or
    refuses the choices as usual)."""
    owners = tuple(m for m, names in COMMANDS.items() if argv and argv[0] in names)
    return owners or COMMAND_MODULES


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """Return the top-level parser with the sub-commands ``argv`` needs registered (all of
    them without ``argv``)."""
    parser = argparse.ArgumentParser(
        prog="vfa",
        description="Adaptive output-feedback control of very flexible aircraft (Qu 2016).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in (_modules_for(argv) if argv is not None else COMMAND_MODULES):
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
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    try:
        check_time_options(args)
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
