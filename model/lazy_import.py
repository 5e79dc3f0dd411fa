"""A module imported on first use: ``scipy.linalg`` for the modules that compute designs.

``import scipy.linalg`` costs 0.2-0.3 s of CPU (its array-API layer parses ~200 docstrings),
more than numpy and CasADi together, and a run that loads its designs from the schedule
cache (:mod:`vfa.sim.loop.schedule_cache`) calls none of it. The design modules bind
``sla = lazy_module("scipy.linalg")`` at their top instead of ``import scipy.linalg as
sla``: the name is bound where the imports are, and scipy is imported on the first
attribute read (``sla.schur``), by the normal import machinery (``sys.modules`` is not
touched until then).

Examples
--------
>>> import sys
>>> m = lazy_module("json")
>>> m.dumps([1, 2])
'[1, 2]'
>>> m.loads is sys.modules["json"].loads
True
"""

from __future__ import annotations

import importlib
import types
from typing import Any

__all__ = ["lazy_module"]


class _LazyModule(types.ModuleType):
    """Stand-in for the module of its name: the first attribute read imports it and copies
    its namespace in (later reads are plain attribute reads)."""

    def __getattr__(self, attr: str) -> Any:
        module = importlib.import_module(self.__name__)
        self.__dict__.update(module.__dict__)
        return getattr(module, attr)

    def __dir__(self) -> list[str]:
        return dir(importlib.import_module(self.__name__))


def lazy_module(name: str) -> types.ModuleType:
    """The module ``name``, imported when one of its attributes is first read (module
    docstring).

    Examples
    --------
    >>> lazy_module("math").sqrt(4.0)
    2.0
    """
    return _LazyModule(name)
