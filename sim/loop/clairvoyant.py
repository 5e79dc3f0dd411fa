"""The clairvoyant reference: the baseline's design procedure applied to the run's *true* plant.

A run is *recoverable* when the clairvoyant succeeds on it: a controller of the baseline's
structure, designed with knowledge nobody has in flight - the true actuator dynamics, the
true :math:`\\Lambda^*`, :math:`\\Theta_p^*` and the true sensor lag - tracks. The clairvoyant
is the controller kind ``clairvoyant`` (``vfa sim --controller clairvoyant``, campaign
``controllers = [..., "clairvoyant"]``); its law is the baseline's (4.7)-(4.8) with fixed
(or, as the scenario says, scheduled) gains, never adapted.

What is "true" here (the scenario's truth, :mod:`vfa.sim.loop.plant`):

* nonlinear VFA: the design plant of every design point (the reference trim, or each
  dihedral of the gain schedule) is the linearization of the scenario's model variant with
  the columns of the scenario's ``[plant].surfaces``, seen through the uncertainty
  ``U_s = U_s0 + Lambda* (delta + Theta* dx_p)``: ``A6 + B6 Lambda* Theta*``, ``B6 Lambda*``,
  the linear ``A_z`` row likewise; in front of it the true actuators (``[actuators]``
  constants instead of the nominal tau = 1 s / 1 rad/s, 0.7) and the true sensor lag;
* linear plant: the PLANT.json with ``A + B Lambda* Theta*^T``, ``B Lambda*`` (4.44),
  ``Dz Lambda*``, ``Cz + Dz Lambda* Theta*^T`` (:func:`uncertain_plant`). The baseline's
  procedure there (rd1 on the PLANT.json) models no actuator, so neither does the
  clairvoyant's: it knows Lambda*, Theta*, and a scenario's fast actuator (Fig. 4-5:
  10 rad/s) stays unmodelled;
* JSBSim plant (:func:`vfa.sim.jsbsim.loop.true_linearization`): the aircraft trimmed and
  linearized with the failures' added mass in place, the surfaces' effectiveness losses as
  a diagonal Lambda* (:func:`uncertain_plant`); flown from the nominal trim.

The design is the baseline's (:func:`vfa.sim.loop.controllers.design_for` ``"baseline"``: the
design of the true relative degree, with the same table parameters and rules). Designs are
cached per process by :func:`true_plant_key`, the content hash of everything above, so a
campaign designs once per sampled plant. Its law takes the design matrices as run-time gains
(:func:`vfa.controller.runtime.baseline.clairvoyant_law`), so one closed loop - and one
compiled library - per loop structure serves every sampled plant. Its observer is the run's
own, so its RK4 step is :func:`clairvoyant_step` (``vfa sim`` without ``--dt`` and every
campaign run).

Examples
--------
>>> from vfa.sim.scenarios.scenario import load_scenario
>>> d = true_plant_description(load_scenario("fig6-1b"))
>>> d["actuator"], d["Lambda"]
({'omega_n': 2.0, 'zeta': 0.5}, None)
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np
from vfa.controller.plants.plant import Plant
from vfa.controller.plants.vfa_plant import DESIGN_INPUTS, PLANT_STATES, TRIM_INPUTS, linear_az
from vfa.model.provenance import content_hash
from vfa.sim.scenarios.actuators import actuator_parameters
from vfa.sim.scenarios.scenario import Scenario, ScenarioError

__all__ = ["CLAIRVOYANT", "true_plant_description", "true_plant_key", "true_lambda_theta",
           "true_trim_point", "true_linear_plant", "uncertain_plant", "true_sensor",
           "cached_design", "clairvoyant_step", "STEP_FRACTION"]

#: The clairvoyant's RK4 step: at most this fraction of the closed loop's RK4 stability
#: limit at t = 0 (``vfa sim --dt auto``), never above the scenario's ``dt``.
STEP_FRACTION = 0.8

#: The controller kind of the reference.
CLAIRVOYANT = "clairvoyant"


def true_plant_description(sc: Scenario) -> dict[str, Any]:
    """Everything of ``sc`` the clairvoyant design depends on (JSON-ready; hashed by
    :func:`true_plant_key`)."""
    u = sc.uncertainty
    return {"plant": repr(sc.plant), "actuator_order": sc.actuators.order,
            "actuator": actuator_parameters(sc.actuators),
            "sensors": [sc.sensors.order, sc.sensors.tau, list(sc.sensors.outputs)],
            "Lambda": None if u.Lambda is None else [list(r) for r in u.Lambda],
            "Theta": None if u.Theta is None else [list(r) for r in u.Theta],
            "Theta_states": list(u.states), "design": repr(sc.design_params),
            "gains": sc.controller_options.get("gains", "fixed")}


def true_plant_key(sc: Scenario) -> str:
    """Content hash (``sha256:...``) of :func:`true_plant_description`: the cache key of the
    clairvoyant's design of ``sc``."""
    return content_hash(true_plant_description(sc))


def true_lambda_theta(sc: Scenario, m: int, states: tuple[str, ...]
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``(Lambda*, Theta*)`` of ``sc`` as ``m x m`` and ``m x len(states)`` matrices over the
    design plant's ``states`` (a scalar Lambda* is ``lambda I``; Theta* columns on states the
    design plant lacks are refused).

    Examples
    --------
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> lam, th = true_lambda_theta(load_scenario("fig5-1b-injected"), 2, PLANT_STATES)
    >>> lam.shape, th.shape
    ((2, 2), (2, 6))
    """
    u = sc.uncertainty
    lam = np.eye(m) if u.Lambda is None else np.array(u.Lambda, dtype=float)
    if lam.shape == (1, 1) and m > 1:
        lam = lam[0, 0] * np.eye(m)
    theta = np.zeros((m, len(states)))
    if u.Theta is not None:
        th = np.array(u.Theta, dtype=float)
        for j, s in enumerate(u.states or states):  # none named (linear plant): all
            if s not in states:
                if np.any(th[:, j]):
                    raise ScenarioError(
                        f"clairvoyant: Theta* acts on state {s!r}, which the design plant "
                        f"{list(states)} lacks")
                continue
            theta[:, states.index(s)] = th[:, j]
    return lam, theta


def true_trim_point(point: Mapping[str, Any], sc: Scenario) -> dict[str, Any]:
    """The trim point ``point`` (``A6``, ``B6`` of the model's linearization with the
    columns :data:`TRIM_INPUTS`, ``x0``, ...) as the true plant sees it: the scenario's
    surfaces, ``Lambda*``, ``Theta*`` applied to ``B6``, ``A6`` and the linear ``A_z`` row
    (keys ``Az_C6``, ``Az_D``).

    Examples
    --------
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> from vfa.controller.plants.vfa_plant import thesis_2_12
    >>> A6, B2 = thesis_2_12(); B6 = np.zeros((6, 5)); B6[:, 2:4] = B2
    >>> pt = true_trim_point({"A6": A6, "B6": B6, "x0": [30.0] + [0] * 6}, load_scenario(
    ...     "fig6-1a"))
    >>> bool(np.allclose(pt["B6"], B2)), pt["Az_D"].shape
    (True, (1, 2))
    """
    A6 = np.asarray(point["A6"], dtype=float)
    B = np.asarray(point["B6"], dtype=float)
    if B.shape[1] == len(TRIM_INPUTS):
        surfaces = tuple(sc.plant.surfaces) if sc.plant.kind == "nonlinear" else tuple(
            s for _, s in DESIGN_INPUTS)
        B = B[:, [TRIM_INPUTS.index(s) for s in surfaces]]
    V0 = float(np.asarray(point["x0"], dtype=float).ravel()[0])
    cz, dz = linear_az(A6, B, V0)
    lam, theta = true_lambda_theta(sc, B.shape[1], PLANT_STATES)
    return {**dict(point), "A6": A6 + B @ lam @ theta, "B6": B @ lam,
            "Az_C6": cz + dz @ lam @ theta, "Az_D": dz @ lam}


def true_linear_plant(P: Plant, sc: Scenario) -> Plant:
    """The linear-plant scenario's PLANT.json as the truth sees it (module docstring); the
    uncertainty acts on the plant states (:func:`vfa.sim.loop.plant.plant_model`: the scenario's
    ``Theta_states``, else all but the integral errors)."""
    n_p = P.n - (P.Bz.shape[1] if P.Bz is not None else 0)
    names = tuple(P.state_names or [f"x{i}" for i in range(P.n)])
    lam, th = true_lambda_theta(sc, P.m, names[:n_p])
    theta = np.zeros((P.m, P.n))
    theta[:, :n_p] = th
    return uncertain_plant(P, lam, theta)


def uncertain_plant(P: Plant, lam: np.ndarray, theta: np.ndarray) -> Plant:
    """``P`` seen through the input uncertainty (4.44) ``Lambda* (u + Theta*^T x)``:
    ``A + B Lambda* Theta*^T``, ``B Lambda*``, ``Dz Lambda*``, ``Cz + Dz Lambda* Theta*^T``
    (``lam``: m x m, ``theta``: m x n); a JSBSim surface's effectiveness loss is the diagonal
    ``lam`` with ``theta = 0``.

    Examples
    --------
    >>> from vfa.controller.plants.plant import Plant
    >>> P = Plant(A=-np.eye(1), B=np.ones((1, 1)), C=np.ones((1, 1)))
    >>> float(uncertain_plant(P, 0.5 * np.eye(1), np.zeros((1, 1))).B[0, 0])
    0.5
    """
    out = {"A": P.A + P.B @ lam @ theta, "B": P.B @ lam, "Theta": None, "Lambda": None}
    if P.Dz is not None:
        out["Dz"] = P.Dz @ lam
        if P.Cz is not None:
            out["Cz"] = P.Cz + P.Dz @ lam @ theta
    return replace(P, **out)


def true_sensor(sc: Scenario, sensor: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The sensor model of the design (``sensor``, as :func:`~vfa.sim.loop.controllers.
    design_sensor` gives it) with the scenario's true time constant."""
    if sensor is None:
        return None
    return {**dict(sensor), "tau": float(sc.sensors.tau)}


_LOCK = threading.Lock()  # never held while designing (no lock order with the SX lock)
_DESIGNS: OrderedDict[str, Any] = OrderedDict()
#: Designs kept per process (the most recently used).
CACHE_SIZE = 64


def cached_design(sc: Scenario, build: Any) -> Any:
    """``build()`` once per :func:`true_plant_key` of ``sc`` in this process (the
    :data:`CACHE_SIZE` most recently used are kept)."""
    key = true_plant_key(sc)
    with _LOCK:
        if key in _DESIGNS:
            _DESIGNS.move_to_end(key)
            return _DESIGNS[key]
    design = build()
    with _LOCK:
        _DESIGNS[key] = design
        while len(_DESIGNS) > CACHE_SIZE:
            _DESIGNS.popitem(last=False)
    return design


def clairvoyant_step(sc: Scenario, limit: Mapping[str, float]) -> Scenario:
    """``sc`` with the clairvoyant's step: ``dt`` if it is at most ``STEP_FRACTION x
    rk4_dt_max`` of its closed loop (``limit``:
    :func:`vfa.sim.loop.stepsize.closed_loop_step_limit`), else the largest ``log_dt / k``
    (whole ``k``) below that, so that the logging grid stays a multiple of the step
    (re-validated by ``Scenario.replace``). Its observer is designed on each run's true plant,
    so its stiffest mode - and the step the scenario's ``dt`` was checked against for the
    baseline - changes from run to run.

    Examples
    --------
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> clairvoyant_step(load_scenario("fig6-1b"), {"rk4_dt_max": 0.0025}).dt
    0.002
    >>> clairvoyant_step(load_scenario("fig6-1b"), {"rk4_dt_max": 0.00208}).dt  # 0.05 / 31
    0.0016129032258064516
    """
    target = STEP_FRACTION * float(limit["rk4_dt_max"])
    if sc.dt <= target:
        return sc
    return sc.replace(dt=sc.log_dt / math.ceil(sc.log_dt / target - 1e-9))
