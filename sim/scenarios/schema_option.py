"""The ``--schema`` option of the commands that read a declared file format.

It imports no pydantic: the schema text is built by a callable only when the option is given.

Examples
--------
>>> import argparse
>>> p = argparse.ArgumentParser(prog="x")
>>> _ = p.add_argument("--schema", action=SchemaAction, schema=lambda: "{}")
>>> p.parse_args(["--schema"])
Traceback (most recent call last):
...
SystemExit: 0
"""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["SchemaAction"]


class SchemaAction(argparse.Action):
    """``--schema``: print the JSON schema of a file format and exit 0 (like ``--help``, it
    needs none of the command's required arguments). ``schema`` is a zero-argument callable
    returning the text, so the models are only built when the option is given."""

    def __init__(self, option_strings: list[str], dest: str, schema: Any = None,
                 **kwargs: Any) -> None:
        kwargs.setdefault("nargs", 0)
        kwargs.setdefault("default", argparse.SUPPRESS)
        super().__init__(option_strings, dest, **kwargs)
        self.schema = schema

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        print(self.schema())
        parser.exit(0)
