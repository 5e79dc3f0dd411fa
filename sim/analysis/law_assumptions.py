"""Which structural assumption of an adaptive law fails on a scenario's true plant.

A law of relative degree ``r`` (``KINDS[kind].relative_degree``) is designed for a plant of
relative degree ``r``: rd1 for the airframe alone, rd2 with first-order actuators, rd3 with
second-order ones (the sensor lag adds one). The scenario's truth has relative degree
``r* = actuator order + 1 + sensor order``. :func:`failed_assumption` names the assumption
that fails, or returns None:

* ``r* == r``: holds. (On the actuator families the true actuator constants then enter the
  design plant's actuator rows only, which lie in the range of its ``B``: the mismatch is
  matched. Whether the SPR condition of the true error model holds is not checked here.)
* ``r* > r`` and the law models no actuator at all (rd1 on actuators): the actuator-free
  assumption "nearly holds" when the unmodelled lag - ``tau`` (first order), ``2 zeta /
  omega_n`` (second order: the ``s`` coefficient of its denominator over ``omega_n^2``),
  their sum (third order) - is at most :data:`FAST_LAG_S` (our rule, the issue's "fast
  first-order actuators, tau <= 0.2 s"); else it fails.
* any other ``r* != r``: fails.

The baseline and the clairvoyant make no such assumption (None).

Examples
--------
>>> from vfa.sim.scenarios.scenario import load_scenario
>>> failed_assumption(load_scenario("fig5-1b"), "rd2") is None
True
>>> failed_assumption(load_scenario("fig5-1b"), "rd1")
'relative degree 1 (no actuator model): true relative degree 2, unmodelled lag 2 s > 0.2 s'
"""

from __future__ import annotations

from vfa.controller.runtime import KINDS
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["FAST_LAG_S", "failed_assumption", "true_relative_degree", "unmodelled_lag"]

#: Largest unmodelled actuator lag [s] under which an actuator-free design's assumption
#: counts as nearly holding (module docstring).
FAST_LAG_S = 0.2


def true_relative_degree(sc: Scenario) -> int:
    """``actuator order + 1 + sensor order`` of the scenario's truth."""
    return sc.actuators.order + 1 + sc.sensors.order


def unmodelled_lag(sc: Scenario) -> float:
    """The lag [s] of the true actuators (module docstring; 0 without actuators)."""
    a = sc.actuators
    second = 2.0 * a.zeta / a.omega_n
    return {0: 0.0, 1: a.tau, 2: second, 3: a.tau + second}[a.order]


def failed_assumption(sc: Scenario, kind: str) -> str | None:
    """The assumption of law ``kind`` that fails on ``sc`` (module docstring), or None."""
    r = KINDS[kind].relative_degree
    if r is None:
        return None
    rt = true_relative_degree(sc)
    if rt == r:
        return None
    if rt > r and r == 1 + sc.sensors.order:
        lag = unmodelled_lag(sc)
        if lag <= FAST_LAG_S:
            return None
        return (f"relative degree {r} (no actuator model): true relative degree {rt}, "
                f"unmodelled lag {lag:.3g} s > {FAST_LAG_S:g} s")
    return f"relative degree {r} != true relative degree {rt}"
