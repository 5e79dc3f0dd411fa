"""Run-time control laws: one symbolic definition of each (CasADi), every backend uses it.

Public API:

- :func:`~.factory.make_controller` - ``make_controller(kind, design_or_tables, **options)``
  returns a :class:`~.law.Law`;
- :data:`~.registry.KINDS` - the registry of controller kinds;
- :class:`~.law.Law` - ``rhs(xc, y, zcmd, sched) -> (xc_dot, u)`` and how to read ``xc``;
- :class:`~.gains.LawMatrices` (one design point), :class:`~.schedule.GainSchedule` (design
  points interpolated in the measured dihedral);
- :mod:`~.adaptation` (projection (4.56), sigma-modification (6.92)), :mod:`~.filters`,
  :mod:`~.tuner` (6.80)-(6.86), :mod:`~.config` (frozen law configurations).

See ``controller/runtime/README.md`` for the equations and the choices made where the thesis
is ambiguous.
"""

from .factory import make_controller
from .gains import LawMatrices
from .law import Law
from .registry import KINDS
from .schedule import GainSchedule

__all__ = ["GainSchedule", "KINDS", "Law", "LawMatrices", "make_controller"]
