"""True actuator dynamics of the simulated plant (first or second order, optional limits).

The design models assume nominal actuators ((5.2)/(5.31): first order with time constant
1 s; (6.89), corrected reading: second order with omega_n = 1 rad/s, zeta = 0.7); the
simulated plant uses the scenario's *true* values, e.g. tau = 2, 4 s (Fig. 5-1) or
(2 rad/s, 0.5), (0.5 rad/s, 2) (Fig. 6-1). The actuator states are deviations ``delta``
from the trim deflection; magnitude limits apply to the absolute command ``delta0 + u``.

First order:  ``delta_dot = sat_r((sat_m(u) - delta) / tau)``.
Second order: ``delta_dot = sat_r(v)``, ``v_dot = omega_n^2 (sat_m(u) - delta) - 2 zeta omega_n v``.

Examples
--------
>>> import casadi as ca, numpy as np
>>> act = Actuators(m=1, order=1, tau=0.1)
>>> xa, u = ca.SX.sym("xa", act.n_states), ca.SX.sym("u", 1)
>>> f = ca.Function("f", [xa, u], [act.derivative(xa, u)])
>>> float(f([0.0], [1.0]))
10.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .scenario import ActuatorSpec

__all__ = ["Actuators", "actuators_from_spec"]


@dataclass(frozen=True)
class Actuators:
    """``m`` identical actuators.

    Attributes
    ----------
    m : int
        Number of channels.
    order : {1, 2}
    tau : float
        Time constant (s), first order.
    omega_n, zeta : float
        Natural frequency (rad/s) and damping ratio, second order.
    max_deflection : float
        Magnitude limit on the absolute deflection (rad); ``inf`` = none.
    max_rate : float
        Rate limit (rad/s); ``inf`` = none.
    trim : tuple of float
        Absolute trim deflections (rad), for the magnitude limit.
    """

    m: int
    order: int = 1
    tau: float = 1.0
    omega_n: float = 1.0
    zeta: float = 0.7
    max_deflection: float = math.inf
    max_rate: float = math.inf
    trim: tuple[float, ...] = field(default=())

    @property
    def n_states(self) -> int:
        """Number of actuator states (``m`` or ``2 m``)."""
        return self.m * self.order

    @property
    def state_names(self) -> tuple[str, ...]:
        """``delta_i`` (and ``delta_dot_i`` for second order)."""
        names = tuple(f"delta_{i}" for i in range(self.m))
        if self.order == 2:
            names += tuple(f"delta_dot_{i}" for i in range(self.m))
        return names

    def deflection(self, xa):
        """Deviation deflection ``delta`` (first ``m`` states)."""
        return xa[: self.m]

    def _sat_command(self, u):
        if not math.isfinite(self.max_deflection):
            return u
        trim = ca.DM(list(self.trim) if self.trim else [0.0] * self.m)
        lim = self.max_deflection
        return ca.fmin(ca.fmax(u + trim, -lim), lim) - trim

    def _sat_rate(self, r):
        if not math.isfinite(self.max_rate):
            return r
        return ca.fmin(ca.fmax(r, -self.max_rate), self.max_rate)

    def derivative(self, xa, u):
        """CasADi expression of ``d xa / dt`` for command ``u`` (deviation)."""
        uc = self._sat_command(u)
        d = xa[: self.m]
        if self.order == 1:
            return self._sat_rate((uc - d) / self.tau)
        v = xa[self.m :]
        w = self.omega_n
        return ca.vertcat(self._sat_rate(v), w * w * (uc - d) - 2.0 * self.zeta * w * v)

    def rate(self, xa, u):
        """CasADi expression of the deflection rate ``delta_dot``."""
        return self.derivative(xa, u)[: self.m]

    def transfer_poles(self) -> np.ndarray:
        """Poles of one channel (for the step-size argument)."""
        if self.order == 1:
            return np.array([-1.0 / self.tau])
        return np.roots([1.0, 2 * self.zeta * self.omega_n, self.omega_n**2])


def actuators_from_spec(spec: ActuatorSpec, m: int, trim: tuple[float, ...] = ()) -> Actuators:
    """Build :class:`Actuators` from a scenario's ``[actuators]`` table (limits in deg).

    Examples
    --------
    >>> actuators_from_spec(ActuatorSpec(order=2, omega_n=2.0, zeta=0.5), 2).n_states
    4
    """
    return Actuators(
        m=m,
        order=spec.order,
        tau=spec.tau,
        omega_n=spec.omega_n,
        zeta=spec.zeta,
        max_deflection=math.radians(spec.max_deflection_deg)
        if spec.max_deflection_deg is not None else math.inf,
        max_rate=math.radians(spec.max_rate_deg_s) if spec.max_rate_deg_s is not None
        else math.inf,
        trim=tuple(trim),
    )
