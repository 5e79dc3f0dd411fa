"""The design plant of one trim point of the 3-wing VFA, as built in (5.31) / (6.89).

Starting from the h-less linearization ``A6`` (6x6), ``B6`` of a trim point (states
``V, alpha, theta, q, eta, etadot``), this module builds the augmented design plant
of Section 5.4 / 6.4:

* inputs ``u_e`` (outer aileron command, ``d_ao``) and ``u_a`` (centre elevator command,
  ``d_ec``) - the thesis' (2.12) column "delta_e" is ``d_ao``, "delta_a" is ``d_ec``;
* tracked outputs :math:`z = [\\eta, A_z]` with the thesis' *linear* vertical
  acceleration :math:`A_z = V_0 (A_{\\alpha\\alpha}\\,\\delta\\alpha + B_{\\alpha,:}\\,\\delta u)`
  (e.g. ``30 * -4.104 = -123.12`` in (5.31));
* integral errors :math:`w_\\eta = \\int (\\eta - \\eta_{cmd})`,
  :math:`w_{A_z} = \\int (A_z - A_{z,cmd})` (Step 5.2 / 6.2, form (4.4));
* measured :math:`y = [q, w_\\eta, w_{A_z}]`;
* actuators: none (relative degree one, chapter 4), first order
  :math:`\\dot\\delta = -\\delta/\\tau + u/\\tau` (5.2)-(5.3), ``tau = 1 s`` (relative degree
  two), second order :math:`\\ddot\\delta = -\\omega_n^2 \\delta - 2\\zeta\\omega_n
  \\dot\\delta + \\omega_n^2 u` (6.45)-(6.46), ``omega_n = 1 rad/s``, ``zeta = 0.7``
  (relative degree three), or third order: the lag (5.2) in series with (6.45) (our model,
  :mod:`.actuated`; nominal ``tau = 1 s``, ``1 rad/s``, ``0.7``; relative degree four,
  chapter 7). The models are the registry :data:`~.actuated.ACTUATOR_KINDS`.

Corrections to the printed (5.31) / (6.89) (see ``controller/NOTES.md``):

1. the ``w_eta`` row integrates ``eta`` (printed: ``q``, which makes ``theta - w_eta`` an
   uncontrollable mode at 0 and the squaring-up impossible);
2. ``Bz = [0; -I_2]`` on the two integral-error rows (printed with one row too few);
3. (6.89) rows 7-10: ``d/dt delta = delta_dot``, ``d/dt delta_dot = -omega_n^2 delta -
   2 zeta omega_n delta_dot + omega_n^2 u``, and the plant is driven by ``delta`` (printed:
   the deltas integrate themselves and the plant coupling sits in the rate columns,
   which gives relative degree two, not three).

Examples
--------
>>> P = vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="first")
>>> P.state_names[-4:]
('d_ao', 'd_ec', 'w_eta', 'w_Az')
>>> float(P.A[P.state_names.index("w_Az"), P.state_names.index("alpha")])
-123.12
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from vfa.controller.errors import PlantError
from vfa.controller.plants.actuated import (
    ACTUATOR_KINDS,
    ORDER_OF_NAME,
    actuator_params,
    with_actuators,
)
from vfa.controller.plants.plant import Plant, as_matrix, augment_integral_error
from vfa.controller.plants.sensors import (
    DEFAULT_SENSOR_OUTPUTS,
    NOMINAL_SENSOR_PARAMS,
    SENSOR_KINDS,
    SENSOR_ORDERS,
    SensorModel,
    check_sensor_outputs,
    sensor_chain,
    sensor_params,
    with_sensors,
)

__all__ = [
    "PLANT_STATES",
    "TRIM_INPUTS",
    "DESIGN_INPUTS",
    "ACTUATORS",
    "thesis_2_12",
    "linear_az",
    "vfa_design_plant",
    "plant_from_trim_point",
    "corrected_5_31",
    "corrected_6_89",
    "PRINTED_5_31_A",
    "PRINTED_6_89_A",
]

Actuator = Literal["none", "first", "second", "third"]

#: States of the h-less linearization (rows/cols of ``A6``).
PLANT_STATES = ("V", "alpha", "theta", "q", "eta", "etadot")
#: Inputs of the model layer's linearization (columns of ``B6`` in ``trim_grid.json``).
TRIM_INPUTS = ("T", "d_ac", "d_ao", "d_ec", "d_eo")
#: Design inputs: (command name, surface it drives).
DESIGN_INPUTS = (("u_e", "d_ao"), ("u_a", "d_ec"))
#: Actuator model per relative degree (``order + 1`` -> name, from the registry).
ACTUATORS = {o + 1: k.name for o, k in ACTUATOR_KINDS.items()}

# (2.12) as printed: states V, alpha, theta, q, eta, etadot; inputs (delta_e, delta_a)
# = (d_ao, d_ec). The V row of B is shifted by one column in the thesis (it holds the
# d_ac, d_ao entries); we keep it as printed since (5.31)/(6.89) print the same numbers.
_A_2_12 = [
    [-0.279, 3.476, -32.2, -0.015, 0.514, 0.525],
    [-0.070, -4.104, 0.0, 1.013, 0.193, 0.100],
    [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
    [0.0, -54.04, 0.0, 0.255, 1.845, 21.41],
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    [0.002, 0.044, 0.0, 0.819, -0.075, -6.518],
]
_B_2_12 = [
    [-2.57, -6.47],
    [-0.795, -0.079],
    [0.0, 0.0],
    [5.991, -6.363],
    [0.0, 0.0],
    [0.195, -0.034],
]

#: (5.31) A exactly as printed (10 x 10; w_eta row integrates q: thesis typo).
PRINTED_5_31_A = (
    (-0.279, 3.476, -32.2, -0.015, 0.514, 0.525, -2.57, -6.47, 0, 0),
    (-0.070, -4.104, 0, 1.013, 0.193, 0.100, -0.795, -0.079, 0, 0),
    (0, 0, 0, 1, 0, 0, 0, 0, 0, 0),
    (0, -54.04, 0, 0.255, 1.845, 21.41, 5.991, -6.363, 0, 0),
    (0, 0, 0, 0, 0, 1, 0, 0, 0, 0),
    (0.002, 0.044, 0, 0.819, -0.075, -6.518, 0.195, -0.034, 0, 0),
    (0, 0, 0, 0, 0, 0, -1, 0, 0, 0),
    (0, 0, 0, 0, 0, 0, 0, -1, 0, 0),
    (0, 0, 0, 1, 0, 0, 0, 0, 0, 0),
    (0, -123.12, 0, 0, 0, 0, -23.84, -2.376, 0, 0),
)

#: (6.89) A exactly as printed (12 x 12; rows 7-10 and the plant columns are inconsistent).
PRINTED_6_89_A = (
    (-0.279, 3.476, -32.2, -0.015, 0.514, 0.525, 0, 0, -2.57, -6.47, 0, 0),
    (-0.070, -4.104, 0, 1.013, 0.193, 0.100, 0, 0, -0.795, -0.079, 0, 0),
    (0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0),
    (0, -54.04, 0, 0.255, 1.845, 21.41, 0, 0, 5.991, -6.363, 0, 0),
    (0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0),
    (0.002, 0.044, 0, 0.819, -0.075, -6.518, 0, 0, 0.195, -0.034, 0, 0),
    (0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0),
    (0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0),
    (0, 0, 0, 0, 0, 0, -1, 0, -1.4, 0, 0, 0),
    (0, 0, 0, 0, 0, 0, 0, -1, 0, -1.4, 0, 0),
    (0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0),
    (0, -123.12, 0, 0, 0, 0, 0, 0, -23.84, -2.376, 0, 0),
)


def thesis_2_12() -> tuple[np.ndarray, np.ndarray]:
    """The printed linearization (2.12) at eta0 = 10 deg: ``(A6, B6)`` with B6 columns
    ``(d_ao, d_ec)``.

    Examples
    --------
    >>> A6, B6 = thesis_2_12()
    >>> A6.shape, B6.shape
    ((6, 6), (6, 2))
    """
    return np.array(_A_2_12), np.array(_B_2_12)


def linear_az(A6: Any, B6: Any, V0: float) -> tuple[np.ndarray, np.ndarray]:
    """The thesis' linear vertical acceleration ``A_z = Cz_Az x_p + Dz_Az u``.

    :math:`A_z = V_0 (A_{\\alpha\\alpha}\\,\\delta\\alpha + B_{\\alpha,:}\\,\\delta u)`
    (only the alpha-alpha element of ``A``; the last row of (4.43) / (5.31)).

    Parameters
    ----------
    A6, B6 : array_like
        h-less linearization (``PLANT_STATES`` order) and its input matrix.
    V0 : float
        Trim airspeed (ft/s).

    Returns
    -------
    Cz_Az : ndarray, shape (1, 6)
    Dz_Az : ndarray, shape (1, B6.shape[1])

    Examples
    --------
    >>> c, d = linear_az(*thesis_2_12(), V0=30.0)
    >>> round(float(c[0, 1]), 3), [round(float(v), 3) for v in d[0]]
    (-123.12, [-23.85, -2.37])
    """
    A6 = as_matrix(A6, "A6", (6, 6))
    B6 = as_matrix(B6, "B6", (6, None))
    ia = PLANT_STATES.index("alpha")
    cz = np.zeros((1, 6))
    cz[0, ia] = V0 * A6[ia, ia]
    dz = V0 * B6[ia : ia + 1, :]
    return cz, dz


def vfa_design_plant(A6: Any, B6: Any, V0: float, actuator: Actuator = "none", tau: float = 1.0,
                     omega_n: float = 1.0, zeta: float = 0.7, name: str = "",
                     az: tuple[Any, Any] | None = None, sensor: int = 0,
                     tau_s: float = NOMINAL_SENSOR_PARAMS["tau"],
                     sensor_outputs: Sequence[str] = DEFAULT_SENSOR_OUTPUTS) -> Plant:
    """Augmented design plant (4.43)-form / (5.31) / (6.89), corrected (module docstring).

    Parameters
    ----------
    A6 : array_like, shape (6, 6)
        h-less linearization, states ``PLANT_STATES``.
    B6 : array_like, shape (6, 2)
        Input columns ``(d_ao, d_ec)``.
    V0 : float
        Trim airspeed, scales the linear ``A_z``.
    actuator : {"none", "first", "second", "third"}
        Actuator model (:data:`~.actuated.ACTUATOR_KINDS`): relative degree 1, 2, 3 or 4.
    tau : float
        First-order actuator time constant (s), (5.2) with ``c = 1/tau``; the lag of the
        third-order model.
    omega_n, zeta : float
        Second-order actuator natural frequency (rad/s) and damping (6.45).
    name : str
        Label.
    az : (Cz_Az, Dz_Az), optional
        The linear ``A_z`` row (1 x 6, 1 x 2); default :func:`linear_az`.
    sensor : int
        Sensor order (:data:`~.sensors.SENSOR_KINDS`): 0 none (the thesis' plants, built
        exactly as before), 1 a first-order lag ``tau_s`` on each measured ``q, eta, A_z``
        (states ``<y>_s`` after the actuators; ``w_z`` integrates the sensed ``z``,
        :mod:`.sensors`): with second-order actuators relative degree 4.
    tau_s : float
        Sensor time constant (s).
    sensor_outputs : sequence of str
        The lagged outputs among ``q, eta, A_z`` (default ``q, A_z``: the rows whose
        relative degree the lag must raise; at most ``m`` identical lags, see
        :func:`~.sensors.check_sensor_outputs`).

    Returns
    -------
    Plant
        ``B`` is the control input path (``B``, ``B_2`` or ``B_3``), ``B1`` the
        relative-degree-one uncertainty path ``[B_p; 0; D_z]`` of (5.3)/(6.46),
        ``Bz``, ``Cz``, ``Dz`` as in (4.4).

    Examples
    --------
    >>> P = vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="second")
    >>> P.n, P.m, P.p
    (12, 2, 3)
    >>> vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="third").state_names[6:12]
    ('d_ao', 'd_ec', 'd_ao_dot', 'd_ec_dot', 'd_ao_c', 'd_ec_c')
    >>> vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="second", sensor=1).state_names[10:]
    ('q_s', 'Az_s', 'w_eta', 'w_Az')
    """
    A6 = as_matrix(A6, "A6", (6, 6))
    B6 = as_matrix(B6, "B6", (6, 2))
    if actuator not in ORDER_OF_NAME:
        raise PlantError(f"unknown actuator model {actuator!r} ({', '.join(ORDER_OF_NAME)})")
    if tau <= 0 or omega_n <= 0 or zeta <= 0:
        raise PlantError("actuator parameters tau, omega_n, zeta must be positive")
    m = 2
    Cz_p, Dz_p = _tracked_outputs(A6, B6, V0, az)
    iq = PLANT_STATES.index("q")
    Cp = np.eye(6)[iq : iq + 1]                                        # y_p = q
    order = ORDER_OF_NAME[actuator]
    Ap, Bp, Cpz, Dpz, names, B1_p = _actuators(
        A6, B6, Cz_p, Dz_p, order,
        **actuator_params(order, tau=tau, omega_n=omega_n, zeta=zeta))
    Cp_full = np.hstack([Cp, np.zeros((1, Ap.shape[0] - 6))])
    if sensor:
        return _with_sensor_states(Ap, Bp, Cp_full, Cpz, Dpz, names, B1_p, Dz_p, sensor,
                                   tau_s, tuple(sensor_outputs),
                                   name or f"3-wing VFA design plant, actuator={actuator}, "
                                   f"sensor order {sensor}")
    base = augment_integral_error(Ap, Bp, Cp_full, Cpz, Dpz)           # (4.4), Step 5.2 / 6.2
    B1 = np.vstack([B1_p, Dz_p])
    return Plant(
        A=base.A,
        B=base.B,
        C=base.C,
        B1=B1,
        Bz=base.Bz,
        Cz=base.Cz,
        Dz=Dz_p if actuator == "none" else np.zeros((2, m)),
        state_names=names + ("w_eta", "w_Az"),
        input_names=tuple(u for u, _ in DESIGN_INPUTS),
        output_names=("q", "w_eta", "w_Az"),
        name=name or f"3-wing VFA design plant, actuator={actuator}",
    )


def _with_sensor_states(Ap, Bp, Cp_full, Cpz, Dpz, names, B1_p, Dz_p, sensor: int,
                        tau_s: float, outputs: tuple[str, ...], name: str) -> Plant:
    """The design plant with sensors (:func:`~.sensors.with_sensors`) on the measured
    ``outputs`` of ``y = [q; eta; A_z]``: states ``[x_p; x_a; <y>_s; w_z]``, the law sees
    ``y_s`` where a sensor is (``w_z`` integrates the sensed ``z``), the uncertainty path
    ``B1`` is the airframe input and, through ``A_z``'s surface term, its sensor row."""
    if sensor not in SENSOR_KINDS or sensor == 0:
        raise PlantError(f"sensor order must be one of {SENSOR_ORDERS[1:]}, got {sensor}")
    ys = ("q", "eta", "Az")
    check_sensor_outputs(outputs, ys, Bp.shape[1])
    m, n1 = Bp.shape[1], Ap.shape[0]
    Cy, Dy = np.vstack([Cp_full, Cpz]), np.vstack([np.zeros((1, m)), Dpz])
    D1 = np.vstack([np.zeros((1, m)), Dz_p])                  # direct term of the uncertainty
    rows = [ys.index(y) for y in outputs]
    par = sensor_params(sensor, tau=tau_s)
    A2, B2, Cs = with_sensors(Ap, Bp, Cy[rows], Dy[rows], sensor, **par)
    ns = A2.shape[0] - n1
    seen = np.hstack([Cy, np.zeros((3, ns))])                 # what the law measures
    Dseen, D1seen = Dy.copy(), D1.copy()
    for k, i in enumerate(rows):
        seen[i], Dseen[i], D1seen[i] = Cs[k], 0.0, 0.0
    base = augment_integral_error(A2, B2, seen[:1], seen[1:], Dseen[1:])
    _, Bs, _ = sensor_chain(len(rows), sensor, **par)
    B1 = np.vstack([B1_p, Bs @ D1[rows], D1seen[1:]])
    sens = SensorModel(sensor, tuple(outputs)).state_names()
    out_names = tuple(f"{y}_s" if y in outputs else y for y in ys)
    return Plant(A=base.A, B=base.B, C=base.C, B1=B1, Bz=base.Bz, Cz=base.Cz,
                 Dz=Dseen[1:], state_names=names + sens + ("w_eta", "w_Az"),
                 input_names=tuple(u for u, _ in DESIGN_INPUTS),
                 output_names=(out_names[0], "w_eta", "w_Az"), name=name)


def _tracked_outputs(A6: np.ndarray, B6: np.ndarray, V0: float,
                     az: tuple[Any, Any] | None) -> tuple[np.ndarray, np.ndarray]:
    """``z = [eta, A_z] = Cz_p x_p + Dz_p u``: ``eta`` and the linear ``A_z`` row
    (:func:`linear_az`, or ``az`` as given)."""
    m = 2
    ie = PLANT_STATES.index("eta")
    cz_az, dz_az = linear_az(A6, B6, V0) if az is None else (
        as_matrix(az[0], "Cz_Az", (1, 6)), as_matrix(az[1], "Dz_Az", (1, 2)))
    Cz_p = np.vstack([np.eye(6)[ie : ie + 1], cz_az])  # z = [eta, A_z]
    Dz_p = np.vstack([np.zeros((1, m)), dz_az])
    return Cz_p, Dz_p


def _actuators(A6, B6, Cz_p, Dz_p, order: int, **params: float):
    """Actuators of ``order`` in front of ``B6`` (:func:`~.actuated.with_actuators`): order 1
    is (5.2)-(5.3) (relative degree two), order 2 (6.45)-(6.46) (relative degree three; the
    corrected rows 7-10 of (6.89)), order 3 the lag + (6.45) chain (relative degree four);
    the surfaces ``d_ao, d_ec`` become states (then their rates ``*_dot`` and the lagged
    commands ``*_c``), ``A_z``'s feedthrough a state term. Order 0 returns the airframe.

    Returns ``(A, B_r, Cz, Dz, state names, B1 rows)``.

    Examples
    --------
    >>> Ap, Bp, *_ = _actuators(*thesis_2_12(), np.zeros((2, 6)), np.eye(2), 1, tau=2.0)
    >>> Ap.shape, Bp[-2:].tolist()
    ((8, 8), [[0.5, 0.0], [0.0, 0.5]])
    >>> Ap, Bp, *_ = _actuators(*thesis_2_12(), np.zeros((2, 6)), np.eye(2), 2,
    ...                         omega_n=1.0, zeta=0.7)
    >>> Ap.shape, float(Ap[-1, -1])
    ((10, 10), -1.4)
    """
    surf = tuple(s for _, s in DESIGN_INPUTS)
    Ap, Bp, Cpz, Dpz, B1 = with_actuators(A6, B6, Cz_p, Dz_p, order, **params)
    suffixes = ("", "_dot", "_c")[:order]
    return (Ap, Bp, Cpz, Dpz, PLANT_STATES + tuple(s + x for x in suffixes for s in surf), B1)


def plant_from_trim_point(
    point: dict[str, Any], actuator: Actuator = "none", **kwargs: Any
) -> Plant:
    """Design plant of one entry of ``trim_grid.json`` (``vfa trim-grid``).

    Uses the point's h-less ``"A6"``, ``"B6"`` (columns ``TRIM_INPUTS``; the design inputs
    are ``d_ao``, ``d_ec``), ``V0 = x0[0]`` and the model layer's linear A_z row
    (``"Az_C6"``, ``"Az_D"``) when present, else :func:`linear_az` (the same rule).

    Parameters
    ----------
    point : dict
        One trim point: keys ``"A6"``, ``"B6"``, ``"x0"``, ``"eta0_deg"``,
        ``"etadot0_deg_s"``.
    actuator : {"none", "first", "second", "third"}
    **kwargs
        Passed to :func:`vfa_design_plant` (``tau``, ``omega_n``, ``zeta``, ``sensor``,
        ``tau_s``).

    Examples
    --------
    >>> A6, B6 = thesis_2_12()
    >>> B5 = np.zeros((6, 5)); B5[:, 2:4] = B6
    >>> pt = {"A6": A6, "B6": B5, "x0": [30.0, 0, 0, 0, 0, 0, 0], "eta0_deg": 10.0,
    ...       "etadot0_deg_s": 0.0}
    >>> plant_from_trim_point(pt, "first").n
    10
    """
    for key in ("A6", "B6", "x0"):
        if key not in point:
            raise PlantError(f"trim point lacks key {key!r}")
    B6 = as_matrix(point["B6"], "B6", (6, None))
    if B6.shape[1] == len(TRIM_INPUTS):
        cols = [TRIM_INPUTS.index(s) for _, s in DESIGN_INPUTS]
        B6 = B6[:, cols]
    elif B6.shape[1] != 2:
        raise PlantError(f"trim point B6 has {B6.shape[1]} columns, expected 5 or 2")
    V0 = float(np.asarray(point["x0"], dtype=float).ravel()[0])
    az = None
    if "Az_C6" in point and "Az_D" in point:   # the model layer's linear A_z row
        dz = as_matrix(point["Az_D"], "Az_D", (1, None))
        if dz.shape[1] == len(TRIM_INPUTS):
            dz = dz[:, [TRIM_INPUTS.index(s) for _, s in DESIGN_INPUTS]]
        az = (as_matrix(point["Az_C6"], "Az_C6", (1, 6)), dz)
    label = (
        f"3-wing VFA eta0={point.get('eta0_deg')} deg, "
        f"etadot0={point.get('etadot0_deg_s')} deg/s, actuator={actuator}"
        + (f", sensor order {kwargs['sensor']}" if kwargs.get("sensor") else "")
    )
    return vfa_design_plant(point["A6"], B6, V0, actuator=actuator, name=label, az=az, **kwargs)


def corrected_5_31() -> Plant:
    """(5.31) corrected: (2.12) with first-order actuators, tau = 1 s.

    Examples
    --------
    >>> P = corrected_5_31()
    >>> float(P.A[P.state_names.index("w_eta"), P.state_names.index("eta")])
    1.0
    """
    return vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="first", tau=1.0,
                            name="(5.31) corrected: w_eta integrates eta, Bz 2 rows")


def corrected_6_89() -> Plant:
    """(6.89) corrected: (2.12) with second-order actuators, 1 rad/s, zeta = 0.7.

    Examples
    --------
    >>> P = corrected_6_89()
    >>> float(P.A[P.state_names.index("d_ao_dot"), P.state_names.index("d_ao_dot")])
    -1.4
    """
    return vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="second", omega_n=1.0,
                            zeta=0.7, name="(6.89) corrected: consistent actuator rows")
