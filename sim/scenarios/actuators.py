"""The scenario's true actuators: structure and run parameters of the one actuator model
(:class:`vfa.controller.plants.actuated.ActuatorModel`, order 0, 1, 2 or 3, optional limits).

The design models assume nominal actuators ((5.2)/(5.31): first order, 1 s; (6.89), corrected
reading: second order, 1 rad/s, 0.7); the simulated plant uses the scenario's *true* values,
e.g. tau = 2, 4 s (Fig. 5-1) or (2 rad/s, 0.5), (0.5 rad/s, 2) (Fig. 6-1). The actuator
states are deviations ``delta`` from the trim deflection ``delta_0``; the magnitude limit
applies to the absolute command ``delta_0 + u_c``:

* order 0 (no actuator dynamics, e.g. a linear plant whose file already models them):
  ``delta = sat_m(u_c)``, no states, logged rate 0;
* order 1: ``delta_dot = sat_r((sat_m(u_c) - delta) / tau)``;
* order 2: ``delta_dot = sat_r(v)``, ``v_dot = omega_n^2 (sat_m(u_c) - delta) - 2 zeta omega_n v``;
* order 3: ``delta_dot = sat_r(v)``, ``v_dot = omega_n^2 (c - delta) - 2 zeta omega_n v``,
  ``c_dot = (sat_m(u_c) - c) / tau`` (the lagged command ``c`` in front of order 2).

The time constants are run parameters (the blocks ``ACTUATOR_KINDS[order].params`` of ``p``:
``tau``; ``omega_n, zeta``; ``tau, omega_n, zeta``), so one compiled library serves every
actuator of the same order and limits.

Examples
--------
>>> actuator_model(ActuatorSpec(order=2, max_rate_deg_s=40.0), 2).n_states
4
"""

from __future__ import annotations

import math

from vfa.controller.plants.actuated import ACTUATOR_KINDS, ActuatorModel
from vfa.sim.scenarios.scenario import ActuatorSpec

__all__ = ["actuator_model", "actuator_parameters", "actuator_record"]


def _limit(plain: float | None, deg: float | None) -> float:
    """A limit in the input's units: ``plain`` as given, ``deg`` (angle inputs in rad only,
    checked by the scenario) converted; none: infinite."""
    if plain is not None:
        return float(plain)
    return math.radians(deg) if deg is not None else math.inf


def actuator_model(spec: ActuatorSpec, m: int) -> ActuatorModel:
    """The structure of a scenario's ``[actuators]`` table (limits ``max_deflection``,
    ``max_rate`` in the inputs' units, or ``max_deflection_deg``, ``max_rate_deg_s`` for
    inputs that are angles in rad).

    Examples
    --------
    >>> actuator_model(ActuatorSpec(order=1, max_deflection=2.5), 1).max_deflection
    2.5
    >>> round(actuator_model(ActuatorSpec(order=1, max_deflection_deg=10.0), 1).max_deflection, 6)
    0.174533
    """
    return ActuatorModel(m=m, order=spec.order,
                         max_deflection=_limit(spec.max_deflection, spec.max_deflection_deg),
                         max_rate=_limit(spec.max_rate, spec.max_rate_deg_s))


def actuator_record(spec: ActuatorSpec) -> dict:
    """What ``metrics.json`` records of the simulated actuators: order, kind, dynamics
    parameters and limits as the scenario gave them.

    Examples
    --------
    >>> actuator_record(ActuatorSpec(order=0))
    {'order': 0, 'kind': 'none', 'params': {}, 'limits': {}}
    """
    limits = {k: getattr(spec, k) for k in ("max_deflection", "max_rate", "max_deflection_deg",
                                            "max_rate_deg_s") if getattr(spec, k) is not None}
    return {"order": spec.order, "kind": ACTUATOR_KINDS[spec.order].name,
            "params": actuator_parameters(spec), "limits": limits}


def actuator_parameters(spec: ActuatorSpec) -> dict[str, float]:
    """Run-parameter values of a scenario's ``[actuators]`` table.

    Examples
    --------
    >>> actuator_parameters(ActuatorSpec(order=2, omega_n=2.0, zeta=0.5))
    {'omega_n': 2.0, 'zeta': 0.5}
    >>> actuator_parameters(ActuatorSpec(order=3, tau=0.5))
    {'tau': 0.5, 'omega_n': 1.0, 'zeta': 0.7}
    """
    return {p: float(getattr(spec, p)) for p in ACTUATOR_KINDS[spec.order].params}
