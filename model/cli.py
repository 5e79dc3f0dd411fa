"""``vfa trim-grid`` and ``vfa plot-trim`` sub-commands.

Examples
--------
``vfa trim-grid --variant thesis --eta 10:12:0.5 --etadot -0.2:0.2:0.1 --out out``
``vfa trim-grid --hold alpha=8.4426 --hold d_ac=16.923``  (deg / lbf)
``vfa plot-trim out/trim_grid.json --out out/plots``
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .grid import DEFAULT_ETA0_DEG, DEFAULT_ETADOT0_DEG_S, GRID_FILE, trim_grid, write_trim_grid
from .trim import TRIM_VARIABLES
from .variants import VARIANTS


def parse_spec(text: str, what: str = "value") -> list[float]:
    """Parse ``SPEC``: a value, a comma list, or ``START:STOP:STEP`` (STOP included).

    Examples
    --------
    >>> parse_spec("10:12:0.5")
    [10.0, 10.5, 11.0, 11.5, 12.0]
    >>> parse_spec("-0.1,0,0.1")
    [-0.1, 0.0, 0.1]
    """
    text = text.strip()
    try:
        if ":" in text:
            parts = [float(t) for t in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if step == 0.0 or (stop - start) / step < 0:
                raise ValueError
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            vals = [round(start + k * step, 12) + 0.0 for k in range(n)]
        else:
            vals = [float(t) + 0.0 for t in text.split(",") if t.strip()]
    except ValueError:
        raise ValueError(f"bad {what} SPEC {text!r}: use a value, a comma list or "
                         "START:STOP:STEP (STEP non-zero, pointing from START to STOP)") from None
    if not vals or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"bad {what} SPEC {text!r}: no finite values")
    return vals


def parse_holds(items: list[str] | None) -> dict[str, float] | None:
    """Parse ``NAME=VALUE`` holds (deg for angles, lbf for T) into rad / lbf."""
    if not items:
        return None
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in TRIM_VARIABLES:
            raise ValueError(f"bad hold {item!r}: use NAME=VALUE with NAME in {TRIM_VARIABLES}")
        try:
            v = float(value)
        except ValueError:
            raise ValueError(f"bad hold {item!r}: VALUE must be a number") from None
        if not math.isfinite(v):
            raise ValueError(f"bad hold {item!r}: VALUE must be finite")
        out[name] = v if name == "T" else math.radians(v)
    return out


def _flatten(groups):
    return None if groups is None else [x for g in groups for x in g]


def cmd_trim_grid(args: argparse.Namespace) -> int:
    """Run ``vfa trim-grid``."""
    from .dynamics import build_model

    etas = parse_spec(args.eta, "--eta") if args.eta else list(DEFAULT_ETA0_DEG)
    rates = parse_spec(args.etadot, "--etadot") if args.etadot else list(DEFAULT_ETADOT0_DEG_S)
    hold = parse_holds(_flatten(args.hold))
    quasi_hold = parse_holds(_flatten(args.quasi_hold))
    m = build_model(args.variant)

    def progress(k, n, tp):
        print(f"[trim-grid] {k}/{n} eta0={math.degrees(tp.eta0):g} deg "
              f"etadot0={math.degrees(tp.etadot0):g} deg/s residual={tp.residual:.1e}",
              file=sys.stderr)

    grid = trim_grid(m, etas, rates, V0=args.V0, h0=args.h0, hold=hold,
                     quasi_hold=quasi_hold, progress=progress)
    path = write_trim_grid(Path(args.out) / GRID_FILE, m, grid, V0=args.V0, h0=args.h0,
                           hold=hold, quasi_hold=quasi_hold)
    print(path)
    return 0


def cmd_plot_trim(args: argparse.Namespace) -> int:
    """Run ``vfa plot-trim``."""
    from .grid import load_trim_grid
    from .plot import plot_trim_grid

    for p in plot_trim_grid(load_trim_grid(args.grid), args.out):
        print(p)
    return 0


def register(subparsers) -> None:
    """Add ``trim-grid`` and ``plot-trim`` to the ``vfa`` dispatcher."""
    p = subparsers.add_parser(
        "trim-grid", help="trim and linearize the VFA model on an (eta0, etadot0) grid",
        description="Trim and linearize the 3-wing VFA on a grid; writes DIR/trim_grid.json.")
    p.add_argument("--variant", choices=VARIANTS, default="thesis")
    p.add_argument("--V0", type=float, default=30.0, help="airspeed, ft/s (default 30)")
    p.add_argument("--h0", type=float, default=40_000.0, help="altitude, ft (default 40000)")
    p.add_argument("--eta", metavar="SPEC", help="dihedral eta0, deg (default 10:12:0.5)")
    p.add_argument("--etadot", metavar="SPEC",
                   help="dihedral rate etadot0, deg/s (default -0.2:0.2:0.1; write "
                        "--etadot=-0.2:0.2:0.1 when SPEC starts with a minus sign)")
    p.add_argument("--hold", metavar="NAME=VALUE", nargs="+", action="append",
                   help="held trim variables of the etadot0 = 0 trims (deg, lbf); default "
                        "alpha=8.4426 d_ac=16.923")
    p.add_argument("--quasi-hold", metavar="NAME=VALUE", nargs="+", action="append",
                   help="held variables of the etadot0 != 0 quasi-trims (default none)")
    p.add_argument("--out", default="out", metavar="DIR", help="output directory (default out)")
    p.set_defaults(func=cmd_trim_grid)

    q = subparsers.add_parser(
        "plot-trim", help="plot trim values and eigenvalues vs eta from a trim_grid.json",
        description="Trim values and eigenvalues vs dihedral (cf. Gibson et al. Figs. 6-7).")
    q.add_argument("grid", metavar="GRID.json")
    q.add_argument("--out", default="out", metavar="DIR")
    q.set_defaults(func=cmd_plot_trim)
