"""``vfa design`` and ``vfa tables`` (the controller layer's sub-commands).

``vfa design METHOD --plant PLANT.json [--param NAME=VALUE ...] --out OUT.json``
    METHOD in ``lqr, rd1, obltr, rd2, rd3, rd, rd4 ... rd9`` (the design registry
    :data:`~vfa.controller.design.designs.DESIGNS`; ``rd`` needs ``--param r=N``, ``rdN`` fixes it).
    PLANT.json: ``"A", "B"`` (the control path: ``B``, ``B_2`` or ``B_3``), ``"C"`` and
    optionally ``"B1", "Bz", "Cz", "Dz", "Theta", "Lambda"`` (D1's
    :class:`~vfa.controller.plants.plant.Plant` format). Parameters: ``Q`` and ``R`` (diagonal as
    a comma list, or a scalar), ``eps, rho, mu, shift, QI`` (scalar times I), ``a``
    (filter coefficients: one number ``a`` for ``(a s + 1)^(r-1)`` or the ``r``
    coefficients highest power first), ``Lambda_max, Psi_max, v, Qv0, Rv0, r`` and
    ``gamma, eps_margin, mu_xi, mu_nu`` (rd3), ``margins`` (0/1: add the baseline
    input-loop margins to rd2/rd3/rd records), ``Theta_max, l_phi, rho_factor, pshift,
    S_variant, eps_factor`` (rd1), ``eps_rule, output_scaling``. A parameter that METHOD
    does not use is refused (``vfa design: error: design rd2 does not use parameter 'rho'
    (it is an rd1 parameter); rd2 accepts: ...``, exit 2): nothing is silently ignored.
    OUT.json is the design record's ``to_dict()`` plus ``meta`` (config, code version,
    content hash of the record, ``usable``: the assessment of
    :mod:`~vfa.controller.design.usable`, ``defaults``: what the rule chose). Parameters not given
    are chosen by :func:`~vfa.controller.design.usable_defaults.usable_design` (the first usable
    candidate in a stated order; refused with what to change when none is). A design that
    is not certified exits 2 with the failed condition and writes nothing, unless
    ``--allow-uncertified`` (recorded in ``meta.config``). On success it prints a one-screen
    summary (:mod:`~vfa.controller.analysis.design_summary`: certified, eps, margins at the plant
    input, fastest observer pole; then loop-at-a-time margins, RK4 step and "usable";
    ``--quiet`` omits it) and warns on stderr when the design is below the usable floor.

``vfa tables --grid GRID.json --out DIR``
    rd1, rd2, rd3 at every grid point -> ``DIR/tables.json`` (:mod:`~vfa.controller.tables`),
    progress on stderr. Default grid ``out/trim_grid.json``.

A plant that violates an assumption raises
:class:`~vfa.controller.errors.AssumptionError` (a ``ValueError``): the dispatcher prints
``vfa design: error: Assumption 5.3 violated: ...`` and exits 2; no file is written (the
output is written to a temporary file and renamed at the end).

Examples
--------
>>> import argparse
>>> p = argparse.ArgumentParser(); sub = p.add_subparsers(); register(sub)
>>> a = p.parse_args(["design", "rd3", "--plant", "P.json", "--param", "a=1", "--out", "o.json"])
>>> a.method, parse_params(a.param)
('rd3', {'a': 1.0})
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from vfa.controller.analysis.design_summary import design_summary
from vfa.controller.design.designs import DESIGNS, design_from_dict
from vfa.controller.design.usable import Usability, assess, usable_lines
from vfa.controller.design.usable_defaults import usable_design
from vfa.controller.plants.plant import Plant, to_jsonable

from .errors import DesignError, PlantError
from .tables import code_version, content_hash, write_json_atomic, write_tables

__all__ = ["METHODS", "PARAM_NAMES", "parse_params", "run_design", "register"]

#: ``vfa design`` choices: the design registry (``.tables`` has registered rd2, rd3, rd, rd4-rd9).
METHODS = tuple(DESIGNS)
#: name -> kind: "vector" (scalar or comma list), "scalar", "int", "string";
#: ``output_scaling`` takes ``rows`` or a comma list of output weights.
PARAM_NAMES = {
    "Q": "vector", "R": "vector", "eps": "scalar", "rho": "scalar", "mu": "scalar",
    "shift": "scalar", "QI": "scalar", "a": "vector", "Lambda_max": "scalar",
    "Psi_max": "scalar", "v": "scalar", "Qv0": "vector", "Rv0": "vector", "r": "int",
    "gamma": "scalar", "eps_margin": "scalar", "mu_xi": "scalar", "mu_nu": "scalar",
    "margins": "int", "eps_factor": "scalar", "eps_rule": "string", "S_variant": "string",
    "output_scaling": "string_or_vector", "pshift": "scalar", "Theta_max": "scalar",
    "l_phi": "scalar", "rho_factor": "scalar",
}


def parse_params(items: list[str] | None) -> dict[str, Any]:
    """``["Q=1,1,0.01", "eps=10"]`` -> ``{"Q": array([1, 1, .01]), "eps": 10.0}``.

    Raises :class:`DesignError` for unknown names or malformed values.

    Examples
    --------
    >>> parse_params(["Q=1,2", "r=3"])["Q"].tolist(), parse_params(["r=3"])["r"]
    ([1.0, 2.0], 3)
    """
    out: dict[str, Any] = {}
    for item in items or []:
        if "=" not in item:
            raise DesignError(f"--param {item!r}: expected NAME=VALUE")
        name, _, val = item.partition("=")
        name = name.strip()
        if name not in PARAM_NAMES:
            raise DesignError(f"unknown parameter {name!r} (known: {', '.join(PARAM_NAMES)})")
        kind = PARAM_NAMES[name]
        if kind == "string_or_vector":
            try:
                [float(v) for v in val.split(",")]
                kind = "vector"
            except ValueError:
                kind = "string"
        try:
            if kind == "string":
                if not val.strip():
                    raise ValueError(val)
                out[name] = val.strip()
            elif kind == "int":
                f = float(val)
                if f != int(f):
                    raise ValueError(val)
                out[name] = int(f)
            else:
                vals = [float(v) for v in val.split(",") if v.strip()]
                if not vals or not all(np.isfinite(vals)):
                    raise ValueError(val)
                if kind == "scalar" and len(vals) != 1:
                    raise ValueError(val)
                out[name] = vals[0] if len(vals) == 1 else np.array(vals)
        except ValueError:
            raise DesignError(f"--param {name}: bad value {val!r}") from None
    return out


def load_plant(path: str | Path) -> Plant:
    """Read PLANT.json (raises :class:`PlantError` on malformed content)."""
    try:
        with open(path) as fh:
            d = json.load(fh)
    except json.JSONDecodeError as exc:
        raise PlantError(f"{path}: not valid JSON ({exc.msg})") from None
    return Plant.from_dict(d)


def run_design(method: str, plant: Plant, params: dict[str, Any], *,
               allow_uncertified: bool = False, usable_defaults: bool = False
               ) -> dict[str, Any]:
    """Run a registered design and return its OUT.json document (with ``meta``).

    ``usable_defaults``: the parameters the user did not give are chosen by
    :func:`~vfa.controller.design.usable_defaults.usable_design` (what ``vfa design`` does);
    ``meta.defaults`` records what it chose. ``meta.usable`` is the assessment against
    :data:`~vfa.controller.design.usable.FLOOR` either way.

    Raises :class:`DesignError` for an unknown method, for a parameter the method does
    not use (the design names it and lists what it accepts), and for a design that is not
    certified (the failed condition named) unless ``allow_uncertified`` (then recorded in
    ``meta.config.allow_uncertified``)."""
    return _design_doc(method, plant, params, allow_uncertified, usable_defaults)[0]


def _design_doc(method: str, plant: Plant, params: dict[str, Any], allow_uncertified: bool,
                usable_defaults: bool) -> tuple[dict[str, Any], Usability, dict[str, Any]]:
    """:func:`run_design` returning also the assessment and the chosen defaults."""
    if method not in DESIGNS:
        raise DesignError(f"unknown design method {method!r} (known: {', '.join(sorted(DESIGNS))})")
    if method != "rd" and "r" in params:
        raise DesignError("--param r is only for METHOD 'rd'")
    if usable_defaults:
        res = usable_design(method, plant, params)
        rec, usab, chosen = res.record, res.usability, res.chosen
    else:
        rec = DESIGNS[method](plant, **params)
        usab, chosen, res = assess(rec), {}, None
    if usab.certificate_failure and not allow_uncertified:
        raise DesignError(f"design {method} is NOT certified ({usab.certificate_failure}); "
                          "nothing written (--allow-uncertified writes it anyway)")
    body = rec.to_dict()
    config: dict[str, Any] = {"method": method, "params": to_jsonable(params)}
    if allow_uncertified:
        config["allow_uncertified"] = True
    body["meta"] = {"config": config, "code_version": code_version(),
                    "content_hash": content_hash(body), "usable": to_jsonable(usab.to_dict())}
    if res is not None and res.tried:     # the rule searched (some parameter not given)
        body["meta"]["defaults"] = to_jsonable(res.to_dict())
    return body, usab, chosen


def _cmd_design(args: argparse.Namespace) -> int:
    params = parse_params(args.param)
    plant = load_plant(args.plant)
    doc, usab, chosen = _design_doc(args.method, plant, params, args.allow_uncertified, True)
    doc["meta"]["config"]["plant"] = str(args.plant)
    lines = design_summary(design_from_dict(doc))
    if chosen:
        lines.append("  defaults chosen for a usable design: "
                     + ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                                 for k, v in chosen.items())
                     + " (controller/design/usable_defaults.py)")
    lines += usable_lines(usab)
    write_json_atomic(args.out, doc)
    if not args.quiet:
        print("\n".join([*lines, f"wrote {args.out}"]))
    if not usab.usable:
        print(f"vfa design: warning: design below the usable floor: {'; '.join(usab.shortfalls)}",
              file=sys.stderr)
    return 0


def _cmd_tables(args: argparse.Namespace) -> int:
    if not Path(args.grid).exists():
        raise DesignError(f"trim grid {args.grid} not found (run `vfa trim-grid` first)")
    designs = tuple(s.strip() for s in args.designs.split(",") if s.strip())
    write_tables(args.grid, args.out, designs=designs, verbose=not args.quiet)
    return 0


def register(subparsers: Any) -> None:
    """Add ``design`` and ``tables`` to the ``vfa`` dispatcher."""
    p = subparsers.add_parser("design", help="design one controller for a plant (OUT.json)",
                              description=__doc__.split("\n\n")[1])
    p.add_argument("method", choices=METHODS)
    p.add_argument("--plant", required=True, help="PLANT.json")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="design parameter (repeatable): " + ", ".join(PARAM_NAMES))
    p.add_argument("--out", required=True, help="OUT.json")
    p.add_argument("--quiet", action="store_true",
                   help="no summary (certificates, eps, margins, fastest observer pole)")
    p.add_argument("--allow-uncertified", action="store_true",
                   help="write a design whose SPR/KYP certificate fails (recorded in meta)")
    p.set_defaults(func=_cmd_design)
    t = subparsers.add_parser("tables", help="rd1/rd2/rd3 gain tables over the trim grid")
    t.add_argument("--grid", default="out/trim_grid.json", help="trim_grid.json")
    t.add_argument("--out", default="out", help="output directory (writes tables.json)")
    t.add_argument("--designs", default="rd1,rd2,rd3", help="comma list (default rd1,rd2,rd3)")
    t.add_argument("--quiet", action="store_true", help="no progress on stderr")
    t.set_defaults(func=_cmd_tables)
