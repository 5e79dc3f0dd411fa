"""The divergence term of the Gamma rule (issue 25, sim/README.md "Rules for the adaptive
laws' parameters"): how fast the loop an adaptive law *starts* with diverges on the
uncertainty set its design is declared for, and the gain that makes the adaptation outrun it.

An adaptive law starts at its nominal parameters. On a plant of the declared set where that
loop is unstable at rate ``lambda_u`` (the largest real part of its closed-loop eigenvalues),
the tracking error grows like ``e^{lambda_u t}`` until the parameters have moved; the
adaptation must act within ``~1 / lambda_u``. With the adaptation rate per unit gamma
``rho`` of the time-scale rule (:func:`vfa.sim.loop.law_rules.reduced_rate`: the parameter
loop reduced by singular perturbation at the commanded equilibrium), the divergence rule asks
the adaptation rate ``gamma rho`` to be :data:`DIVERGENCE_SEPARATION` (= 1) times the fastest
divergence: the adaptation time is the e-folding time of the divergence.

    gamma_div = DIVERGENCE_SEPARATION lambda_u / rho,                                  (3)
    lambda_u = max_c max_k max Re lambda(A_cl(c, k))

over the corner plants ``c`` of the declared set (:func:`corners`) and the commanded dihedrals
``k`` of the scenario (:func:`command_levels`), the law frozen at its initial parameters
(:func:`vfa.sim.analysis.snapshot.snapshot_loop`, the plant linearised at its trim at ``eta_k``).
``lambda_u <= 0`` (the initial loop is stable on every corner): no divergence term.

The declared set is what the designer states, never a run's sampled truth:
``[controller] uncertainty_set = {"actuator.omega_n" = [lo, hi], ...}`` (names as a campaign's
parameters: ``actuator.tau``, ``actuator.omega_n``, ``actuator.zeta``, ``lambda_scale``), or,
without it, the chapter's own set, the hull of the thesis' cases (:data:`THESIS_SETS`: Fig. 5-1a-c
for first-order actuators, Fig. 6-1a-c for second-order ones). A campaign's base scenario
declares its family's range.

The cap (:func:`stiffness_cap`): the adaptation mode ``gamma rho`` stays within the RK4
step's stability limit on the real axis, ``gamma rho dt <= 0.8 x 2.785``.

Examples
--------
>>> # two corner loops, one unstable at 0.2 1/s; adaptation rate 0.02 1/s per unit gamma
>>> fastest_divergence({"slow": [-0.1, -1.0], "fast": [0.2 + 1j, 0.2 - 1j, -3.0]})
(0.2, 'fast')
>>> gamma_for_divergence(0.2, 0.02)
10.0
>>> gamma_for_divergence(-0.1, 0.02)
0.0
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from vfa.model.integrate import rk4_stability_limit
from vfa.sim.analysis.snapshot import snapshot_loop
from vfa.sim.loop.plant import build_plant
from vfa.sim.scenarios.scenario import Scenario, UncertaintySpec

__all__ = ["DIVERGENCE_SEPARATION", "THESIS_SETS", "SET_NAMES", "RK4_SAFETY", "declared_set",
           "corners", "corner_scenario", "command_levels", "fastest_divergence", "divergence_rate",
           "gamma_for_divergence", "stiffness_cap"]

#: Adaptation rate / fastest divergence rate of the initial loop: 1, the adaptation acts
#: within the divergence's e-folding time (3, the time-scale rule's separation, gives rd3
#: gamma 37.7 on the Fig. 6-1 set, which diverges on fig6-1b itself: sim/README.md "Rules").
DIVERGENCE_SEPARATION = 1.0
#: Fraction of the RK4 real-axis stability limit the adaptation mode may use.
RK4_SAFETY = 0.8
#: Names of the declared set (a campaign's parameter names).
SET_NAMES = ("actuator.tau", "actuator.omega_n", "actuator.zeta", "lambda_scale")
#: The chapter's declared set per (plant kind, actuator order): the hull of the thesis' cases.
THESIS_SETS: dict[tuple[str, int], dict[str, tuple[float, float]]] = {
    ("nonlinear", 1): {"actuator.tau": (1.0, 4.0)},                  # Fig. 5-1a, b, c
    ("nonlinear", 2): {"actuator.omega_n": (0.5, 2.0),               # Fig. 6-1a, b, c
                       "actuator.zeta": (0.5, 2.0)},
}


def declared_set(sc: Scenario) -> dict[str, tuple[float, float]]:
    """The uncertainty set the design of ``sc`` is declared for (module docstring): the
    scenario's ``[controller] uncertainty_set``, else :data:`THESIS_SETS`, else ``{}`` (the
    design plant only). It reads the base scenario's declaration, never its actuators or
    Lambda*.

    Examples
    --------
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> declared_set(load_scenario("fig6-1b"))
    {'actuator.omega_n': (0.5, 2.0), 'actuator.zeta': (0.5, 2.0)}
    """
    given = sc.controller_options.get("uncertainty_set")
    if given is None:
        return dict(THESIS_SETS.get((sc.plant.kind, sc.actuators.order), {}))
    out: dict[str, tuple[float, float]] = {}
    for name, rng in dict(given).items():
        if name not in SET_NAMES:
            raise ValueError(f"[controller] uncertainty_set: unknown name {name!r} "
                             f"(known: {', '.join(SET_NAMES)})")
        lo, hi = (float(v) for v in rng)
        if not 0 < lo <= hi:
            raise ValueError(f"[controller] uncertainty_set.{name}: need 0 < low <= high, "
                             f"got [{lo}, {hi}]")
        out[name] = (lo, hi)
    return out


def corners(dset: Mapping[str, tuple[float, float]]) -> list[dict[str, float]]:
    """Every corner of the box ``dset`` (one point per distinct combination of ends).

    Examples
    --------
    >>> corners({"actuator.tau": (1.0, 4.0), "lambda_scale": (0.5, 0.5)})
    [{'actuator.tau': 1.0, 'lambda_scale': 0.5}, {'actuator.tau': 4.0, 'lambda_scale': 0.5}]
    >>> corners({})
    [{}]
    """
    names = sorted(dset)
    ends = [sorted({dset[n][0], dset[n][1]}) for n in names]
    return [dict(zip(names, c, strict=True)) for c in itertools.product(*ends)]


def corner_scenario(nom: Scenario, corner: Mapping[str, float]) -> Scenario:
    """The design scenario ``nom`` with the corner's actuator constants and ``Lambda* =
    lambda_scale I``."""
    act = {k.split(".", 1)[1]: float(v) for k, v in corner.items() if k.startswith("actuator.")}
    out = nom.replace(actuators=dataclasses.replace(nom.actuators, **act)) if act else nom
    if "lambda_scale" in corner:
        if nom.plant.kind != "nonlinear":
            raise ValueError("uncertainty_set.lambda_scale: only for the VFA (its surfaces "
                             "are the channels)")
        s = float(corner["lambda_scale"])
        m = len(nom.plant.surfaces)
        lam = tuple(tuple(s if i == j else 0.0 for j in range(m)) for i in range(m))
        out = out.replace(uncertainty=UncertaintySpec(Lambda=lam,
                                                      states=nom.uncertainty.states))
    return out


def command_levels(sc: Scenario) -> list[float | None]:
    """The commanded dihedrals [deg] of ``sc`` (initial and every step of ``eta_deg``,
    sorted) on the VFA; ``[None]`` (the reference trim only) elsewhere.

    Examples
    --------
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> command_levels(load_scenario("fig6-1b"))
    [10.0, 11.0, 12.0]
    """
    if sc.plant.kind != "nonlinear":
        return [None]
    for name, ch in sc.commands.channels:
        if name == "eta_deg":
            return sorted({float(ch.initial), *(float(v) for _, v in ch.steps)})
    return [float(sc.plant.eta0_deg)]


def fastest_divergence(eigs: Mapping[str, Sequence[complex]]) -> tuple[float, str]:
    """``(lambda_u, label)``: the largest real part over the loops ``{label: eigenvalues}``
    and the loop it belongs to (module docstring)."""
    best = max(eigs, key=lambda k: float(np.max(np.real(eigs[k]))))
    return float(np.max(np.real(eigs[best]))), best


def divergence_rate(nom: Scenario, law: Any,
                    dset: Mapping[str, tuple[float, float]]) -> dict[str, Any]:
    """(3)'s ``lambda_u`` of ``law`` at its initial parameters over the corners of ``dset``
    and the commanded dihedrals of the design scenario ``nom``: ``{"lambda_u_1_s", "at",
    "loops"}`` (``loops``: the largest real part per corner / dihedral)."""
    xc0 = np.asarray(law.initial_state(), dtype=float)
    eigs: dict[str, np.ndarray] = {}
    for corner in corners(dset):
        sc_c = corner_scenario(nom, corner)
        for eta in command_levels(nom):
            sc_k = sc_c if eta is None else sc_c.replace(
                plant=dataclasses.replace(sc_c.plant, eta0_deg=eta))
            label = ", ".join([f"{k}={v:g}" for k, v in corner.items()]
                              + ([] if eta is None else [f"eta={eta:g} deg"])) or "design plant"
            eigs[label] = snapshot_loop(build_plant(sc_k), law, xc0, label,
                                        margins=False).closed_loop_eigs
    lam, at = fastest_divergence(eigs)
    return {"lambda_u_1_s": lam, "at": at,
            "loops": {k: float(np.max(v.real)) for k, v in eigs.items()}}


def gamma_for_divergence(lambda_u: float, rate_per_gamma: float,
                         separation: float = DIVERGENCE_SEPARATION) -> float:
    """(3): ``separation lambda_u / rate_per_gamma`` (3 significant digits), 0 when the
    initial loop does not diverge (``lambda_u <= 0``)."""
    if lambda_u <= 0:
        return 0.0
    if not rate_per_gamma > 0:
        raise ValueError(f"adaptation rate per gamma must be > 0, got {rate_per_gamma}")
    return float(f"{separation * lambda_u / rate_per_gamma:.3g}")


def stiffness_cap(rate_per_gamma: float, dt: float, safety: float = RK4_SAFETY) -> float:
    """Largest gamma whose adaptation mode ``-gamma rate_per_gamma`` is within ``safety`` of
    the RK4 limit at step ``dt`` (3 significant digits).

    Examples
    --------
    >>> stiffness_cap(1.0, 0.01)
    223.0
    """
    lim = rk4_stability_limit(np.array([-1.0]))        # 2.785: the real-axis limit of RK4
    return float(f"{safety * lim / (rate_per_gamma * dt):.3g}")

