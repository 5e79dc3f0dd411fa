"""The random plant of a ``[plant] kind = "random"`` scenario: one draw of
:func:`vfa.controller.plants.plant_families.random_class_plant` from the scenario's seed, sizes and
true actuators (relative degree ``[actuators].order + 1``), and what the simulator and the
designs take from it.

* :func:`random_plant`: the draw (cached per process and spec);
* :func:`true_uncertainty`: ``(Lambda*, Theta*)`` of a scenario - the ``[uncertainty]``
  table's when it gives them, else the draw's;
* :func:`random_design_plant`: the design plant (4.5) of controller design ``rdN``: the
  airframe with the true (known) actuators for ``N = r``, the bare airframe for ``N = 1``
  (rd1 "pretends the actuator dynamics is not present", as on the VFA);
* :func:`vfa.sim.loop.random_step.random_plant_step`: the RK4 step of each run (its own designs,
  its own stiffest closed-loop mode), with the floor of a usable design.

Examples
--------
>>> from vfa.sim.scenarios.scenario import parse_scenario
>>> sc = parse_scenario({"name": "r", "t_final": 5.0, "plant": {"kind": "random", "seed": 3},
...     "actuators": {"order": 1, "tau": 0.2}, "commands": {"z0": {}, "z1": {}}})
>>> random_plant(sc).relative_degree, random_design_plant(sc, "rd2").n
(2, 8)
"""

from __future__ import annotations

from functools import cache

import numpy as np
from vfa.controller.errors import DesignError
from vfa.controller.plants.actuated import ACTUATOR_KINDS
from vfa.controller.plants.plant import Plant
from vfa.controller.plants.plant_families import RandomClassPlant, random_class_plant
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["random_plant", "random_design_plant", "true_uncertainty"]


def _actuator_constants(sc: Scenario) -> dict[str, float]:
    a = sc.actuators
    return {p: float(getattr(a, p)) for p in ACTUATOR_KINDS[a.order].params}


def random_plant(sc: Scenario) -> RandomClassPlant:
    """The scenario's random plant (module docstring)."""
    pl = sc.plant
    return _draw(sc.actuators.order, pl.seed, pl.states, pl.inputs, pl.outputs,
                 tuple(sorted(_actuator_constants(sc).items())))


@cache
def _draw(order: int, seed: int, states: int, inputs: int, outputs: int,
          actuator: tuple) -> RandomClassPlant:
    return random_class_plant(order, seed, states=states, inputs=inputs, outputs=outputs,
                              **dict(actuator))


def true_uncertainty(sc: Scenario) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(Lambda*, Theta*)`` of the scenario as matrices (``None``: not given, a plant other
    than a random one then uses ``I`` / zero)."""
    u = sc.uncertainty
    lam = None if u.Lambda is None else np.array(u.Lambda, dtype=float)
    theta = None if u.Theta is None else np.array(u.Theta, dtype=float)
    if sc.plant.kind == "random":
        rp = random_plant(sc)
        lam = rp.Lambda if lam is None else lam
        theta = rp.Theta if theta is None else theta
    return lam, theta


def random_design_plant(sc: Scenario, design: str) -> Plant:
    """The design plant of ``design`` (``"rdN"``) on the scenario's random plant (module
    docstring); any other ``N`` is refused with a :class:`DesignError`."""
    rp = random_plant(sc)
    n = int(design[2:]) if design.startswith("rd") and design[2:].isdigit() else None
    if n == rp.relative_degree:
        return rp.design_plant()
    if n == 1:
        return rp.design_plant(order=0)
    raise DesignError(f"design {design!r} on a random plant of relative degree "
                      f"{rp.relative_degree}: its design plant is the airframe with the true "
                      f"actuators (rd{rp.relative_degree}) or without them (rd1)")

