"""Sensors (defined once, in CasADi): the measured outputs seen through first-order lags.

:class:`SensorModel` is the one definition of the sensor dynamics: the simulator's true
sensors (time constant as a run parameter) and, through its exact Jacobian
(:func:`sensor_chain`), the sensor states of the design plants (:mod:`.vfa_plant`).

Order 0 is no sensor dynamics (``y_s = y``, the thesis' chapters 4-6). Order 1 is the
first-order sensor of Appendices D/E ((D.1) with ``D_s = 1/tau_s`` and no uncertainty)
on every measured output,

.. math::

    \\dot y_{s,i} = (y_i - y_{s,i})/\\tau_s,\\qquad \\frac{y_{s,i}}{y_i}(s) =
    \\frac{1}{\\tau_s s + 1},

and the law sees ``y_s``. **Which outputs are lagged (decision).** On the VFA the measured
outputs are ``y = [q, eta, A_z]``; the tracked ``z = [eta, A_z]`` is part of them and the
integral errors of (4.4) are formed by the controller from what it measures, ``w_z =
int(z_s - z_cmd)`` for a lagged ``z``. Appendix D's (D.2) lags ``y_p`` and integrates the
*unlagged* ``z``: there (no actuator dynamics) the integral adds the one degree the sensor
adds to ``y_p``. With the second-order actuators (6.45) ``q`` and ``w_{A_z}`` have relative
degree 3 (``A_z`` has the surface as a direct term) and ``w_eta`` 5, so the lag must be on
``q`` (the ``y_p`` of (D.1)) and on ``A_z``: then ``C B = C A B = C A^2 B = 0`` and
``C A^3 B`` has rank 2 (rows ``q_s``, ``w_{A_z}``), relative degree four. ``eta`` stays
unlagged by default (:data:`DEFAULT_SENSOR_OUTPUTS`) for a structural reason: ``k`` identical
lags give the eigenvalue ``-1/tau_s`` with ``k`` independent left eigenvectors, and with
``m < k`` inputs the PBH rank ``[A + I/tau_s, B] <= n - k + m < n``: the plant is not
controllable (measured: lagging all three VFA outputs makes ``-10`` an uncontrollable mode of
multiplicity 1). :func:`check_sensor_outputs` refuses more than ``m`` lagged outputs. The
tracking metrics stay on the true ``z`` (the lag has unit DC gain).

The orders, their names and run parameters are one registry, :data:`SENSOR_KINDS`.

Examples
--------
>>> As, Bs, Cs = sensor_chain(2, 1, tau=0.5)
>>> As.tolist(), Bs.tolist()
([[-2.0, 0.0], [0.0, -2.0]], [[2.0, 0.0], [0.0, 2.0]])
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from vfa.controller.errors import PlantError
from vfa.controller.plants.actuated import kind_params

__all__ = ["SensorKind", "SensorModel", "SENSOR_KINDS", "SENSOR_ORDERS",
           "NOMINAL_SENSOR_PARAMS", "DEFAULT_SENSOR_OUTPUTS", "sensor_params",
           "check_sensor_outputs", "sensor_chain", "with_sensors"]


@dataclass(frozen=True)
class SensorKind:
    """One sensor order of the registry :data:`SENSOR_KINDS`.

    Attributes
    ----------
    order : int
        Number of states per measured output; it adds ``order`` to the relative degree.
    name : str
        ``"none"``, ``"first"``.
    params : tuple of str
        Run parameters (scenario keys ``[sensors]``), in the order of the parameter blocks.
    equation : str
        The model, for messages and docs.
    """

    order: int
    name: str
    params: tuple[str, ...]
    equation: str


#: The one registry of sensor orders (order -> kind); every list of orders derives from it.
SENSOR_KINDS: dict[int, SensorKind] = {k.order: k for k in (
    SensorKind(0, "none", (), "y_s = y"),
    SensorKind(1, "first", ("tau",), "(D.1): y_s' = (y - y_s)/tau"),
)}
#: Supported sensor orders.
SENSOR_ORDERS = tuple(SENSOR_KINDS)
#: Nominal (design) sensor time constant (s). The thesis gives no sensor constants for the
#: VFA; 0.1 s (10 rad/s) is our choice, ten times faster than the nominal actuators.
NOMINAL_SENSOR_PARAMS = {"tau": 0.1}
#: The VFA outputs a sensor lags by default (module docstring: ``q`` and ``A_z``).
DEFAULT_SENSOR_OUTPUTS = ("q", "Az")


def check_sensor_outputs(outputs, names, m: int) -> tuple[str, ...]:
    """``outputs`` as a tuple, checked: distinct names among ``names`` and at most ``m`` of
    them (identical lags on more outputs than inputs are not controllable: module
    docstring). Raises :class:`~vfa.controller.errors.PlantError`.

    Examples
    --------
    >>> check_sensor_outputs(["q", "Az"], ("q", "eta", "Az"), 2)
    ('q', 'Az')
    """
    out = tuple(outputs)
    unknown = [y for y in out if y not in names]
    if unknown or len(set(out)) != len(out) or not out:
        raise PlantError(f"sensor outputs must be distinct names among {list(names)}, "
                         f"got {list(out)}")
    if len(out) > m:
        raise PlantError(f"{len(out)} identical sensor lags with m = {m} inputs: the mode "
                         "-1/tau is not controllable (PBH); lag at most m outputs")
    return out


def sensor_params(order: int, **values: float) -> dict[str, float]:
    """The run parameters of sensor ``order`` from ``values`` (the rest nominal).

    Raises :class:`~vfa.controller.errors.PlantError` for an unknown order, an unknown
    parameter name or a constant that is not positive and finite.

    Examples
    --------
    >>> sensor_params(1, tau=0.2)
    {'tau': 0.2}
    >>> sensor_params(0)
    {}
    """
    return kind_params("sensor", order, values, SENSOR_KINDS, NOMINAL_SENSOR_PARAMS)


@dataclass(frozen=True)
class SensorModel:
    """Identical sensors on the measured outputs ``outputs`` (module docstring).

    Attributes
    ----------
    order : {0, 1}
        A key of :data:`SENSOR_KINDS`.
    outputs : tuple of str
        Names of the measured outputs (state names ``<name>_s``).

    Examples
    --------
    >>> SensorModel(1, ("q", "eta")).state_names()
    ('q_s', 'eta_s')
    >>> SensorModel().n_states
    0
    """

    order: int = 0
    outputs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.order not in SENSOR_KINDS:
            raise PlantError(f"sensor order must be one of {SENSOR_ORDERS}, got {self.order}")

    @property
    def n_states(self) -> int:
        """Number of sensor states (``order * len(outputs)``)."""
        return self.order * len(self.outputs)

    def state_names(self) -> tuple[str, ...]:
        """``<output>_s`` per output (order 1), none for order 0."""
        return tuple(f"{y}_s" for y in self.outputs) if self.order else ()

    def param_blocks(self) -> list[tuple[str, int]]:
        """Run-parameter blocks ``sensor_<param>`` (the actuators own ``tau``)."""
        return [(f"sensor_{p}", 1) for p in SENSOR_KINDS[self.order].params]

    def structure(self) -> dict:
        """JSON-ready structure (codegen cache key)."""
        return {"order": self.order, "outputs": list(self.outputs)}

    def rhs(self, xs, y, par):
        """``d xs / dt`` for the true measured outputs ``y`` (empty for order 0)."""
        if self.order == 0:
            return ca.SX(0, 1)
        return (y - xs) / par["sensor_tau"]

    def output(self, xs, y):
        """What the sensors deliver: ``y`` (order 0) or the sensor states ``y_s``."""
        return y if self.order == 0 else xs


def sensor_chain(p: int, order: int, tau: float = NOMINAL_SENSOR_PARAMS["tau"]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A_s, B_s, C_s)`` of ``p`` identical sensors, ``xs' = A_s xs + B_s y``, ``y_s = C_s
    xs``: the exact Jacobians of :class:`SensorModel` (order >= 1).

    Examples
    --------
    >>> As, Bs, Cs = sensor_chain(1, 1, tau=0.25)
    >>> As.tolist(), Bs.tolist(), Cs.tolist()
    ([[-4.0]], [[4.0]], [[1.0]])
    """
    if order not in SENSOR_KINDS or order == 0:
        raise PlantError(f"sensor order must be one of {SENSOR_ORDERS[1:]} (0 = none), "
                         f"got {order}")
    par = {f"sensor_{k}": v for k, v in sensor_params(order, tau=tau).items()}
    sen = SensorModel(order, tuple(f"y{i}" for i in range(p)))
    xs, y = ca.SX.sym("xs", sen.n_states), ca.SX.sym("y", p)
    f, out = sen.rhs(xs, y, par), sen.output(xs, y)
    J = ca.Function("J", [xs, y], [ca.jacobian(f, xs), ca.jacobian(f, y), ca.jacobian(out, xs)])
    return tuple(np.array(v) for v in J(np.zeros(sen.n_states), np.zeros(p)))


def with_sensors(A: np.ndarray, B: np.ndarray, Cm: np.ndarray, Dm: np.ndarray, order: int,
                 tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sensors of ``order`` on the measured outputs ``y = C_m x + D_m u``: ``(A', B', C_s)``
    of the state ``[x; x_s]`` with ``y_s = C_s [x; x_s]`` (strictly proper: the direct
    term ``D_m`` now drives the sensor states).

    Examples
    --------
    >>> A2, B2, Cs = with_sensors(np.array([[-1.0]]), np.array([[1.0]]), np.array([[2.0]]),
    ...                           np.array([[0.0]]), 1, tau=0.5)
    >>> A2.tolist(), B2.ravel().tolist(), Cs.tolist()
    ([[-1.0, 0.0], [4.0, -2.0]], [1.0, 0.0], [[0.0, 1.0]])
    """
    A, B, Cm, Dm = (np.asarray(v, dtype=float) for v in (A, B, Cm, Dm))
    As, Bs, Cs = sensor_chain(Cm.shape[0], order, tau=tau)
    n, ns = A.shape[0], As.shape[0]
    A2 = np.block([[A, np.zeros((n, ns))], [Bs @ Cm, As]])
    B2 = np.vstack([B, Bs @ Dm])
    return A2, B2, np.hstack([np.zeros((Cs.shape[0], n)), Cs])
