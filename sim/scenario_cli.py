"""``vfa scenario``: check a scenario file, or print the JSON schema of the format.

``vfa scenario --schema`` prints the JSON schema of a scenario TOML (for editors: e.g.
taplo / Even Better TOML with ``#:schema scenario.schema.json``); ``vfa scenario NAME|PATH``
loads and validates a scenario and prints it as the JSON the run records carry (exit 2 with
the one-line error naming the key otherwise); ``--list`` names the shipped ones.

Examples
--------
>>> import argparse
>>> sub = argparse.ArgumentParser(prog="vfa").add_subparsers()
>>> register(sub)
"""

from __future__ import annotations

import argparse
import json

from vfa.sim.scenarios.scenario import load_scenario, scenario_json_schema, scenario_names
from vfa.sim.scenarios.schema_option import SchemaAction


def _schema_text() -> str:
    return json.dumps(scenario_json_schema(), indent=2)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vfa scenario`` to the ``vfa`` sub-commands."""
    p = subparsers.add_parser(
        "scenario", help="check a scenario file or print its JSON schema",
        description="Validate a scenario (shipped name or path to a .toml) and print it as "
                    "JSON, or print the JSON schema of the scenario format.")
    p.add_argument("scenario", nargs="?", help="shipped name (e.g. fig6-1b) or path")
    p.add_argument("--schema", action=SchemaAction, schema=_schema_text,
                   help="print the JSON schema of a scenario file and exit")
    p.add_argument("--list", action="store_true", help="list the shipped scenarios")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    """Run ``vfa scenario``."""
    if args.list:
        print("\n".join(scenario_names()))
        return 0
    if not args.scenario:
        raise ValueError("name a scenario (or give --schema or --list)")
    print(json.dumps(load_scenario(args.scenario).to_dict(), indent=2))
    return 0
