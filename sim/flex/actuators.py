"""Actuators of the flex closed loop: second order, per-channel magnitude and rate limits.

Thesis 4.3.2: "second-order actuators with a natural frequency of 50 rad/sec and a damping
ratio of 0.6 were introduced to all control channels. Magnitude saturation of +-10 deg and
rate saturation of +-40 deg/s were imposed on the tail. Magnitude saturation of [-50, 40]
lbs and rate saturation of +-20 lbs/s were imposed on the engine." The project's
:class:`vfa.controller.plants.actuated.ActuatorModel` has one symmetric limit for all channels;
:class:`ChannelActuators` is the same model (same ``rhs``: ``delta' = sat_r(v)``,
``v' = omega_n^2 (sat_m(u_c) - delta) - 2 zeta omega_n v``) with a ``[lo, hi]`` magnitude
range and a rate limit per channel, in the channels' own units (lbf, deg).

Examples
--------
>>> act = thesis_actuators()
>>> act.lo, act.hi, act.rate_limits
((-50.0, -10.0), (40.0, 10.0), (20.0, 40.0))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
from vfa.controller.plants.actuated import ActuatorModel

__all__ = ["ChannelActuators", "thesis_actuators", "THESIS_OMEGA_N", "THESIS_ZETA"]

THESIS_OMEGA_N, THESIS_ZETA = 50.0, 0.6


@dataclass(frozen=True)
class ChannelActuators(ActuatorModel):
    """:class:`ActuatorModel` with per-channel limits (module docstring).

    Attributes
    ----------
    lo, hi : tuple of float
        Magnitude range of each channel's absolute deflection (channel units).
    rate_limits : tuple of float
        Rate limit of each channel (channel units per second).
    """

    lo: tuple[float, ...] = ()
    hi: tuple[float, ...] = ()
    rate_limits: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("lo", "hi", "rate_limits"):
            if len(getattr(self, name)) != self.m:
                raise ValueError(f"ChannelActuators.{name} needs {self.m} values")
        if any(not lo < hi for lo, hi in zip(self.lo, self.hi, strict=True)):
            raise ValueError(f"magnitude limits need lo < hi, got {self.lo}, {self.hi}")

    def structure(self) -> dict:
        return {**super().structure(), "lo": list(self.lo), "hi": list(self.hi),
                "rate_limits": list(self.rate_limits)}

    def _sat_command(self, u_c, trim):
        return ca.vertcat(*[ca.fmin(ca.fmax(u_c[i] + trim[i], self.lo[i]), self.hi[i]) - trim[i]
                            for i in range(self.m)])

    def _sat_rate(self, r):
        out = []
        for i in range(self.m):
            lim = self.rate_limits[i]
            out.append(r[i] if not math.isfinite(lim) else ca.fmin(ca.fmax(r[i], -lim), lim))
        return ca.vertcat(*out)

    def acceleration(self, xa, u_c, trim, par):
        """``delta''``: ``v'`` where the rate limit is not active, 0 where it is."""
        v = xa[self.m:]
        vdot = self.rhs(xa, u_c, trim, par)[self.m:]
        out = []
        for i in range(self.m):
            lim = self.rate_limits[i]
            out.append(vdot[i] if not math.isfinite(lim)
                       else ca.if_else(ca.fabs(v[i]) < lim, vdot[i], 0.0))
        return ca.vertcat(*out)


def thesis_actuators(unlimited: bool = False) -> ChannelActuators:
    """The thesis' actuators on ``(T_diff [lbf], de_diff [deg])`` (``unlimited``: no
    saturation, for the linear analysis)."""
    inf = math.inf
    if unlimited:
        return ChannelActuators(m=2, order=2, lo=(-inf, -inf), hi=(inf, inf),
                                rate_limits=(inf, inf))
    return ChannelActuators(m=2, order=2, lo=(-50.0, -10.0), hi=(40.0, 10.0),
                            rate_limits=(20.0, 40.0))
