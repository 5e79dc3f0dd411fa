"""Run-time controllers (Python reference backend): baseline, rd1, rd2, rd3 adaptive laws.

Public API:

- :class:`~.interface.Controller` - the continuous-time controller protocol
  (``derivative``/``output``/``evaluate`` pure in ``(t, xc, y, z_cmd, sched)``);
- :func:`~.factory.make_controller` - ``make_controller(kind, design_or_tables, **options)``;
- :func:`~.interface.integrator_counts` - per-component state sizes (Table 6.1);
- :class:`~.gains.LawMatrices`, :class:`~.gains.ScheduledMatrices` - design points and gain
  scheduling in the measured dihedral;
- :mod:`~.projection` (4.56), :mod:`~.sigma` (6.92), :mod:`~.tuner` (6.80)-(6.86),
  :mod:`~.filters`, :mod:`~.config` (frozen law configurations), :mod:`~.linear_loop`
  (closed loop with a linear plant, RK4; tests and cross-checks).

See ``controller/runtime/README.md`` for the equations and the choices made where the thesis
is ambiguous.
"""

from .factory import KINDS, make_controller
from .gains import LawMatrices, ScheduledMatrices
from .interface import Controller, integrator_counts

__all__ = ["Controller", "KINDS", "LawMatrices", "ScheduledMatrices", "integrator_counts",
           "make_controller"]
