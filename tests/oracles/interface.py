"""The one continuous-time controller interface shared by all run-time controllers.

Every run-time controller (baseline observer-based (4.7)-(4.8), adaptive relative degree one
(4.6)-(4.11), two (5.5)-(5.11), three (6.50)-(6.66)) is a *pure* continuous-time dynamical
system

.. math::

    \\dot x_c = f(t, x_c, y, z_{cmd}, \\eta_{meas}), \\qquad u = h(t, x_c, y, z_{cmd}, \\eta_{meas})

with **no hidden state outside** ``xc``: ``derivative`` and ``output`` are pure functions of their
arguments (needed for joint fixed-step RK4 of ``[x_plant; xc]`` and for the CasADi/C re-expression
that must match to 1e-9).

Signal conventions (all deviations from the simulator's reference trim unless stated)
-------------------------------------------------------------------------------------
``y`` : measured plant outputs, ``y = [y_p; z]`` (``y_names``), i.e. the *physical* measurements:
    the strictly proper measurements ``y_p = C_p x_p`` (VFA: pitch rate ``q``) followed by the
    measured tracking outputs ``z`` (VFA: dihedral ``eta`` and vertical acceleration ``Az``).
    The integral tracking errors ``w_z = int (z - z_cmd) dt`` of (4.4)/(5.3)/(6.46) are
    implemented in the flight computer and are therefore **controller states** (component
    ``"w_z"`` of ``layout``); the thesis' augmented measurement ``y = C x = [y_p; w_z]`` is
    rebuilt inside the controller from ``y_p`` and ``w_z``.
``z_cmd`` : commands for the tracking outputs (``z_names``), same units/deviations as ``z``.
    Assumed piecewise constant where a law needs its derivative (rd3 (6.64): ``dz_cmd/dt = 0``).
``sched`` : scheduling variable = measured *absolute* dihedral ``eta`` in rad. Fixed-gain
    controllers ignore it; gain-scheduled ones interpolate their design matrices in it.
``u`` : actuator commands (``u_names``), deviations from the reference trim input.

Evaluation order for a simulator: compute the plant measurements ``y`` from the plant state
(and, when ``feedthrough`` is False, also from ``u = output(...)`` if the plant has a D-term, e.g.
``Az`` of (4.2)), then ``u = output(t, xc, y, z_cmd, sched)`` and ``xc_dot = derivative(...)``.
``feedthrough`` tells whether ``output`` depends on ``y`` (rd2/rd3 do: the zero-adding operators
``(a s + 1)`` act on signals whose derivative contains ``L e_y``). A controller with
``feedthrough=True`` must only be connected to measurements without direct dependence on ``u``
(true for the actuator-augmented plants (5.31)/(6.89)); this avoids algebraic loops.

Example
-------
>>> import numpy as np
>>> from vfa.controller.runtime.interface import component_sizes
>>> component_sizes({"x_m": slice(0, 5), "w_z": slice(5, 7)})
{'x_m': 5, 'w_z': 2}
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = [
    "Controller",
    "component_sizes",
    "integrator_counts",
    "check_layout",
    "closed_loop_rhs",
]


@runtime_checkable
class Controller(Protocol):
    """Continuous-time run-time controller (see the module docstring for the conventions).

    Attributes
    ----------
    name : str
        e.g. ``"baseline"``, ``"rd1"``, ``"rd2"``, ``"rd3"`` (``"+sched"`` when gain scheduled).
    n_xc : int
        Controller state dimension (= number of integrators in the flight computer).
    layout : Mapping[str, slice]
        Named, contiguous, non-overlapping components of ``xc`` covering ``0..n_xc``
        (e.g. ``"w_z"`` integral errors, ``"x_m"`` observer/CRM state, ``"Theta"``,
        ``"Lambda"`` adaptive parameters, filter and tuner states). Matrix-valued components
        are stored row-major (``np.reshape(xc[sl], shape)``, shapes in ``shapes``).
    shapes : Mapping[str, tuple[int, ...]]
        Shape of each layout component.
    y_names, z_names, u_names : tuple[str, ...]
        Names of measurements ``y = [y_p; z]``, commands (same names as ``z``), inputs ``u``.
    feedthrough : bool
        Whether ``output`` depends on ``y`` (and ``z_cmd``) directly.
    """

    name: str
    n_xc: int
    layout: Mapping[str, slice]
    shapes: Mapping[str, tuple[int, ...]]
    y_names: tuple[str, ...]
    z_names: tuple[str, ...]
    u_names: tuple[str, ...]
    feedthrough: bool

    def initial_state(self) -> np.ndarray:
        """Initial controller state ``xc(0)`` (observer at trim, parameters at their
        configured initial values)."""
        ...

    def derivative(
        self, t: float, xc: np.ndarray, y: np.ndarray, z_cmd: np.ndarray, sched: float
    ) -> np.ndarray:
        """``d xc / dt``; pure function of the arguments."""
        ...

    def output(
        self, t: float, xc: np.ndarray, y: np.ndarray, z_cmd: np.ndarray, sched: float
    ) -> np.ndarray:
        """Control command ``u``; pure function of the arguments."""
        ...

    def adaptive_parameters(self, xc: np.ndarray) -> np.ndarray:
        """Flattened adaptive parameters (empty for the baseline), for logging/metrics."""
        ...


def component_sizes(layout: Mapping[str, slice]) -> dict[str, int]:
    """Number of scalar states of each named component of a layout.

    Parameters
    ----------
    layout : Mapping[str, slice]
        Component name -> slice into ``xc``.

    Returns
    -------
    dict[str, int]

    Examples
    --------
    >>> component_sizes({"a": slice(0, 3)})
    {'a': 3}
    """
    return {k: int(s.stop - s.start) for k, s in layout.items()}


def integrator_counts(controller: Controller) -> dict[str, int]:
    """Integrator count per controller component plus ``"total"`` (compare Table 6.1).

    Every component of ``xc`` is one integrator of the flight computer (the controller is
    realised as ``xc_dot = f(...)``), so the counts are the component sizes.

    Examples
    --------
    >>> class _C:
    ...     layout = {"w_z": slice(0, 2), "x_m": slice(2, 7)}
    >>> integrator_counts(_C())
    {'w_z': 2, 'x_m': 5, 'total': 7}
    """
    counts = component_sizes(controller.layout)
    counts["total"] = sum(counts.values())
    return counts


def check_layout(layout: Mapping[str, slice], n_xc: int) -> None:
    """Raise ValueError unless ``layout`` tiles ``0..n_xc`` contiguously without overlap.

    Examples
    --------
    >>> check_layout({"a": slice(0, 2), "b": slice(2, 5)}, 5)
    """
    pos = 0
    for name, sl in layout.items():
        if sl.start != pos or sl.stop < sl.start or (sl.step not in (None, 1)):
            raise ValueError(f"controller layout component {name!r} is not contiguous at {pos}")
        pos = sl.stop
    if pos != n_xc:
        raise ValueError(f"controller layout covers {pos} states, n_xc = {n_xc}")


def closed_loop_rhs(plant_rhs, plant_out, controller: Controller, n_x: int):
    """Build ``f(t, [x; xc], z_cmd, sched)`` of the joint plant/controller system.

    A convenience for tests and simple simulators; ``plant_rhs(t, x, u)`` and
    ``plant_out(t, x, u)`` (-> measurements ``y``) describe the plant. ``u`` is evaluated
    with ``y`` computed at ``u = 0`` when the controller has feedthrough (the plant must
    then have no direct feedthrough in the measurements), otherwise ``y`` uses ``u``.

    Examples
    --------
    >>> import numpy as np
    >>> class _Zero:
    ...     n_xc = 0; feedthrough = False
    ...     def output(self, t, xc, y, z, s): return np.zeros(1)
    ...     def derivative(self, t, xc, y, z, s): return np.zeros(0)
    >>> f = closed_loop_rhs(lambda t, x, u: -x + u, lambda t, x, u: x, _Zero(), 1)
    >>> f(0.0, np.array([2.0]), np.zeros(1), 0.0)
    array([-2.])
    """

    def rhs(t: float, s: np.ndarray, z_cmd: np.ndarray, sched: float) -> np.ndarray:
        x, xc = s[:n_x], s[n_x:]
        if controller.feedthrough:
            y = plant_out(t, x, None)
            u = controller.output(t, xc, y, z_cmd, sched)
        else:
            u = controller.output(t, xc, None, z_cmd, sched)
            y = plant_out(t, x, u)
        return np.concatenate([plant_rhs(t, x, u), controller.derivative(t, xc, y, z_cmd, sched)])

    return rhs
