"""Actuators (defined once, in CasADi) and design plants with actuators in front (ch. 5-6).

:class:`ActuatorModel` is the one definition of the actuator dynamics: the simulator's true
actuators (with magnitude and rate limits, time constants as run parameters) and, through its
exact Jacobian (:func:`actuator_chain`), the linear actuators of the design plants.

The relative degree of a plant of the class (2.2) grows with the actuator model in front of
its input: none (relative degree one, chapter 4), first order ((5.2): ``delta' = (u -
delta)/tau``, relative degree two), second order ((6.45): ``delta'' = omega_n^2 (u - delta)
- 2 zeta omega_n delta'``, relative degree three), third order (relative degree four,
chapter 7's "higher order actuator dynamics", (7.1)): the first-order lag (5.2) in series
with the second-order actuator (6.45),

.. math::

    \\dot\\delta_c = (u - \\delta_c)/\\tau,\\qquad
    \\ddot\\delta = \\omega_n^2(\\delta_c - \\delta) - 2\\zeta\\omega_n\\dot\\delta,\\qquad
    \\frac{\\delta}{u}(s) = \\frac{\\omega_n^2}{(\\tau s + 1)(s^2 + 2\\zeta\\omega_n s +
    \\omega_n^2)},

states ``[delta; delta_dot; delta_c]`` (``delta_c``: the lagged command, e.g. a servo valve
or command filter in front of the surface actuator). The thesis gives no third-order model
(Section 7.1 names the class, Appendices D/E build the relative-degree-3 variants "with some
slight modifications"); the series connection is our choice: it is the (5.2) and (6.45)
actuators of chapters 5 and 6 chained, reduces to (6.45) as ``tau -> 0``, keeps the rate
limit on the surface rate ``delta_dot`` and the magnitude limit on the command, and puts
``B`` in the ``delta_c`` rows, ``AB`` in ``delta_dot``, ``A^2 B`` in ``delta`` and ``A^3 B``
in the airframe (the structure (7.1) / Assumption 7.5 asks for). The orders, their names and
run parameters are one registry, :data:`ACTUATOR_KINDS`. :func:`with_actuators` puts ``m`` identical
actuators in front of ``B_p``; the tracked output's direct term ``D_pz delta`` becomes a
state term; the uncertainty path ``B_1`` (through which ``Lambda*, Theta*`` enter) stays the
plant input. :func:`actuated_plant` adds the integral errors of Step 4.2 and returns the
augmented design plant (4.5) of the design functions (the VFA's (5.31)/(6.89) are built the
same way, :mod:`.vfa_plant`).

Examples
--------
>>> import numpy as np
>>> P = actuated_plant([[-1.0]], [[1.0]], [[1.0]], [[1.0]], order=1, tau=0.5)
>>> P.state_names, P.B.ravel().tolist()
(('x0', 'delta_0', 'w_z0'), [0.0, 2.0, 0.0])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from vfa.controller.errors import PlantError
from vfa.controller.plants.plant import Plant, as_matrix, augment_integral_error

__all__ = ["ActuatorKind", "ActuatorModel", "actuator_chain", "with_actuators",
           "actuated_plant", "actuator_params", "ACTUATOR_KINDS", "ACTUATOR_ORDERS", "ORDERS",
           "ORDER_OF_NAME", "NOMINAL_PARAMS"]


@dataclass(frozen=True)
class ActuatorKind:
    """One actuator order of the registry :data:`ACTUATOR_KINDS`.

    Attributes
    ----------
    order : int
        Number of states per channel; the plant's relative degree is ``order + 1``.
    name : str
        ``"none"``, ``"first"``, ... (the design plants' ``actuator=`` values).
    params : tuple of str
        Run parameters of the dynamics, in the order of the simulator's parameter blocks.
    equation : str
        The model (module docstring), for messages and docs.
    """

    order: int
    name: str
    params: tuple[str, ...]
    equation: str


#: The one registry of actuator orders (order -> kind); every list of orders derives from it.
ACTUATOR_KINDS: dict[int, ActuatorKind] = {k.order: k for k in (
    ActuatorKind(0, "none", (), "delta = u"),
    ActuatorKind(1, "first", ("tau",), "(5.2): delta' = (u - delta)/tau"),
    ActuatorKind(2, "second", ("omega_n", "zeta"),
                 "(6.45): delta'' = omega_n^2 (u - delta) - 2 zeta omega_n delta'"),
    ActuatorKind(3, "third", ("tau", "omega_n", "zeta"),
                 "(5.2) in series with (6.45): delta_c' = (u - delta_c)/tau, "
                 "delta'' = omega_n^2 (delta_c - delta) - 2 zeta omega_n delta'"),
)}
#: Actuator models (order -> name).
ACTUATOR_ORDERS = {o: k.name for o, k in ACTUATOR_KINDS.items()}
#: Supported actuator orders.
ORDERS = tuple(ACTUATOR_KINDS)
#: Order of each name (``"second"`` -> 2).
ORDER_OF_NAME = {k.name: o for o, k in ACTUATOR_KINDS.items()}
#: Nominal (design) actuator constants of the VFA: (5.31) tau = 1 s, (6.89) omega_n = 1 rad/s,
#: zeta = 0.7; the third-order model uses all three.
NOMINAL_PARAMS = {"tau": 1.0, "omega_n": 1.0, "zeta": 0.7}


def actuator_params(order: int, **values: float) -> dict[str, float]:
    """The run parameters of actuator ``order``, from ``values`` (the rest nominal).

    Raises :class:`~vfa.controller.errors.PlantError` for an unknown order, an unknown
    parameter name or a constant that is not positive.

    Examples
    --------
    >>> actuator_params(3, tau=0.5)
    {'tau': 0.5, 'omega_n': 1.0, 'zeta': 0.7}
    >>> actuator_params(2, omega_n=2.0, zeta=0.5)
    {'omega_n': 2.0, 'zeta': 0.5}
    """
    return kind_params("actuator", order, values, ACTUATOR_KINDS, NOMINAL_PARAMS)


def kind_params(what: str, order: int, values: dict, kinds: dict, nominal: dict
                ) -> dict[str, float]:
    """The parameters of ``kinds[order]`` from ``values``, the rest ``nominal``; refuses an
    unknown order, an unknown name and a constant that is not positive and finite (the one
    check of :func:`actuator_params` and :func:`~.sensors.sensor_params`)."""
    if order not in kinds:
        raise PlantError(f"{what} order must be one of {tuple(kinds)}, got {order}")
    unknown = sorted(set(values) - set(nominal))
    if unknown:
        raise PlantError(f"unknown {what} parameter(s) {unknown} (known: {list(nominal)})")
    out = {p: float(values.get(p, nominal[p])) for p in kinds[order].params}
    bad = {p: v for p, v in out.items() if not (v > 0 and math.isfinite(v))}
    if bad:
        raise PlantError(f"{what} constants must be positive and finite, got {bad}")
    return out


@dataclass(frozen=True)
class ActuatorModel:
    """``m`` identical actuators: the structure compiled into the expression graph.

    Attributes
    ----------
    m : int
        Number of channels.
    order : {0, 1, 2, 3}
        A key of :data:`ACTUATOR_KINDS`.
    max_deflection : float
        Magnitude limit on the absolute deflection (rad); ``inf`` = none.
    max_rate : float
        Rate limit (rad/s); ``inf`` = none (order >= 1).
    """

    m: int
    order: int = 1
    max_deflection: float = math.inf
    max_rate: float = math.inf

    def __post_init__(self) -> None:
        if self.order not in ORDERS:
            raise PlantError(f"actuator order must be one of {ORDERS}, got {self.order}")

    @property
    def n_states(self) -> int:
        """Number of actuator states (``order * m``)."""
        return self.m * self.order

    def state_names(self) -> tuple[str, ...]:
        """``delta_i`` (order >= 1), ``delta_dot_i`` (order >= 2), ``delta_c_i`` (order 3)."""
        blocks = ("delta", "delta_dot", "delta_c")[: self.order]
        return tuple(f"{b}_{i}" for b in blocks for i in range(self.m))

    def param_blocks(self) -> list[tuple[str, int]]:
        """Run-parameter blocks of the dynamics (:attr:`ActuatorKind.params`)."""
        return [(p, 1) for p in ACTUATOR_KINDS[self.order].params]

    def structure(self) -> dict:
        """JSON-ready structure (codegen cache key)."""
        return {"order": self.order, "m": self.m, "max_deflection": _num(self.max_deflection),
                "max_rate": _num(self.max_rate)}

    def _sat_command(self, u_c, trim):
        if not math.isfinite(self.max_deflection):
            return u_c
        lim = self.max_deflection
        return ca.fmin(ca.fmax(u_c + trim, -lim), lim) - trim

    def _sat_rate(self, r):
        if not math.isfinite(self.max_rate):
            return r
        return ca.fmin(ca.fmax(r, -self.max_rate), self.max_rate)

    def deflection(self, xa, u_c, trim):
        """The deflection deviation ``delta`` reaching the surfaces."""
        return self._sat_command(u_c, trim) if self.order == 0 else xa[: self.m]

    def rhs(self, xa, u_c, trim, par):
        """``d xa / dt`` for the command deviation ``u_c`` (empty for order 0)."""
        if self.order == 0:
            return ca.SX(0, 1)
        uc = self._sat_command(u_c, trim)
        d = xa[: self.m]
        if self.order == 1:
            return self._sat_rate((uc - d) / par["tau"])
        v = xa[self.m: 2 * self.m]
        w = par["omega_n"]
        if self.order == 2:
            return ca.vertcat(self._sat_rate(v), w * w * (uc - d) - 2.0 * par["zeta"] * w * v)
        c = xa[2 * self.m:]          # order 3: the lagged command in front of (6.45)
        return ca.vertcat(self._sat_rate(v), w * w * (c - d) - 2.0 * par["zeta"] * w * v,
                          (uc - c) / par["tau"])

    def rate(self, xa, u_c, trim, par):
        """The deflection rate ``delta_dot`` (zero for order 0)."""
        if self.order == 0:
            return ca.SX.zeros(self.m, 1)
        return self.rhs(xa, u_c, trim, par)[: self.m]


def _num(v: float):
    return v if math.isfinite(v) else None


def actuator_chain(m: int, order: int, tau: float = 1.0, omega_n: float = 1.0,
                   zeta: float = 0.7) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A_a, B_a, C_a)`` of ``m`` identical unlimited actuators (``delta = C_a x_a``):
    the exact Jacobians of :class:`ActuatorModel`, states ``[delta]`` (order 1),
    ``[delta; delta']`` (order 2) or ``[delta; delta'; delta_c]`` (order 3).

    Examples
    --------
    >>> Aa, Ba, Ca = actuator_chain(1, 2, omega_n=2.0, zeta=0.5)
    >>> Aa.tolist(), Ba.ravel().tolist()
    ([[0.0, 1.0], [-4.0, -2.0]], [0.0, 4.0])
    >>> Aa, Ba, Ca = actuator_chain(1, 3, tau=0.5, omega_n=2.0, zeta=0.5)
    >>> Aa.tolist(), Ba.ravel().tolist()
    ([[0.0, 1.0, 0.0], [-4.0, -2.0, 4.0], [0.0, 0.0, -2.0]], [0.0, 0.0, 2.0])
    """
    if order not in ORDERS or order == 0:
        raise PlantError(f"actuator order must be one of {ORDERS[1:]} (0 = none), got {order}")
    if not (tau > 0 and omega_n > 0 and zeta > 0):
        raise PlantError(f"actuator constants must be positive, got tau={tau}, "
                         f"omega_n={omega_n}, zeta={zeta}")
    act = ActuatorModel(m=m, order=order)
    xa, u = ca.SX.sym("xa", act.n_states), ca.SX.sym("u", m)
    par = {"tau": tau, "omega_n": omega_n, "zeta": zeta}
    f = act.rhs(xa, u, ca.DM.zeros(m, 1), par)
    delta = act.deflection(xa, u, ca.DM.zeros(m, 1))
    J = ca.Function("J", [xa, u], [ca.jacobian(f, xa), ca.jacobian(f, u),
                                   ca.jacobian(delta, xa)])
    return tuple(np.array(v) for v in J(np.zeros(act.n_states), np.zeros(m)))


def with_actuators(Ap: Any, Bp: Any, Cpz: Any, Dpz: Any, order: int, **params: float):
    """Actuators in front of ``(A_p, B_p)``: ``(A, B, C_z, D_z, B_1)`` of the state
    ``[x_p; x_a]`` ((5.2)-(5.3), (6.45)-(6.46), order 3: module docstring); ``order = 0``
    returns the plant unchanged.

    ``B_1`` is the uncertainty path (the plant input rows), ``D_z = 0`` (the direct term
    ``D_pz delta`` is a state term now).
    """
    Ap = as_matrix(Ap, "Ap")
    n = Ap.shape[0]
    Bp = as_matrix(Bp, "Bp", (n, None))
    m = Bp.shape[1]
    Cpz = as_matrix(Cpz, "Cpz", (None, n))
    Dpz = as_matrix(Dpz, "Dpz", (Cpz.shape[0], m))
    if order == 0:
        return np.array(Ap), np.array(Bp), np.array(Cpz), np.array(Dpz), np.array(Bp)
    Aa, Ba, Ca = actuator_chain(m, order, **params)
    na = Aa.shape[0]
    A = np.block([[Ap, Bp @ Ca], [np.zeros((na, n)), Aa]])
    B = np.vstack([np.zeros((n, m)), Ba])
    Cz = np.hstack([Cpz, Dpz @ Ca])
    B1 = np.vstack([Bp, np.zeros((na, m))])
    return A, B, Cz, np.zeros_like(Dpz), B1


def actuated_plant(Ap: Any, Bp: Any, Cp: Any, Cpz: Any, Dpz: Any | None = None, *,
                   order: int = 0, state_names=None, input_names=None, output_names=None,
                   tracked_names=None, name: str = "", **params: float) -> Plant:
    """The augmented design plant (4.5) of ``x_p' = A_p x_p + B_p delta``, ``y_p = C_p x_p``,
    ``z = C_pz x_p + D_pz delta`` with actuators of ``order`` in front and the integral
    errors ``w_z`` last.

    Names: ``state_names``/``output_names`` of the plant part (default ``x0..``, ``y0..``),
    ``tracked_names`` of ``z`` (default ``z0..``; the integral-error states and outputs are
    ``w_<z>``), ``input_names`` (default ``u0..``).
    """
    Ap = as_matrix(Ap, "Ap")
    n, m = Ap.shape[0], np.shape(Bp)[1]
    d = np.shape(Cpz)[0]
    Dpz = np.zeros((d, m)) if Dpz is None else Dpz
    A, B, Cz, Dz, B1 = with_actuators(Ap, Bp, Cpz, Dpz, order, **params)
    Cp = as_matrix(Cp, "Cp", (None, n))
    na = A.shape[0] - n
    Cy = np.hstack([Cp, np.zeros((Cp.shape[0], na))])
    xs = tuple(state_names or (f"x{i}" for i in range(n)))
    xa = ActuatorModel(m=m, order=order).state_names()
    zs = tuple(tracked_names or (f"z{i}" for i in range(d)))
    ys = tuple(output_names or (f"y{i}" for i in range(Cp.shape[0])))
    P = augment_integral_error(A, B, Cy, Cz, Dz, state_names=xs + xa + tuple(f"w_{z}" for z in zs),
                               input_names=tuple(input_names or (f"u{i}" for i in range(m))),
                               output_names=ys + tuple(f"w_{z}" for z in zs),
                               name=name or f"plant with {ACTUATOR_ORDERS[order]} actuators")
    if order:  # the uncertainty enters through the plant input and the tracked output's D
        return Plant(**{**P.__dict__, "B1": np.vstack([B1, as_matrix(Dpz, "Dpz")])})
    return P
