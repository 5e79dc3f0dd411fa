"""Apply a run's sampled parameters to the base scenario (``vfa.sim.scenarios.scenario.Scenario``).

Campaign parameter names (the spec's dotted keys) and what they change:

=============================  ===========================================================
``actuator.tau``               first-order time constant [s] (also ``actuators.tau``)
``actuator.omega_n``           second-order natural frequency [rad/s]
``actuator.zeta``              second-order damping ratio [-]
``actuator.order``             1 or 2 (``actuator.max_rate_deg_s`` etc. likewise)
``lambda.<channel>``           diagonal entry of :math:`\\Lambda^*` for channel ``u_e`` /
                               ``u_a`` (nonlinear plant), ``u`` (linear plant) or ``u0``,
                               ``u1``, ... (random plant; the draw's Lambda* otherwise)
``plant.seed``                 the random plant's seed (a ``{dist = "seed"}`` parameter
                               draws a new plant per run)
``lambda_scale.<channel>``     multiplies that channel's row of :math:`\\Lambda^*`
``lambda_scale``               multiplies all of :math:`\\Lambda^*`
``theta_scale``                multiplies :math:`\\Theta_p^*` (all entries)
``eta0``                       initial/reference dihedral [deg] (``plant.eta0_deg``)
``noise.input_std``,           white-noise levels (scenario units)
``noise.output_std``
``noise.seed``                 the scenario seed (set per run unless ``noise_seeds="fixed"``)
``commands.<ch>.steps``        ``[[t, value], ...]`` of channel ``eta_deg`` / ``az``
``commands.<ch>.initial``      initial command of that channel
``commands``                   a whole ``[commands]`` table (e.g. a ``choice`` of sequences)
``t_final``, ``dt``            time horizon and RK4 step [s] (``log_dt`` follows ``dt``)
any other dotted path          a field of the scenario record, e.g. ``sine.amplitude``
=============================  ===========================================================

Every result is re-validated by the scenario layer (``Scenario.replace``); an unknown name
raises :class:`~.errors.CampaignSpecError` listing the valid ones.

Examples
--------
>>> from vfa.sim.scenarios.scenario import load_scenario
>>> sc = apply_overrides(load_scenario("fig6-1a-injected"), {"actuator.omega_n": 2.0,
...                      "actuator.zeta": 0.5, "theta_scale": 2.0, "noise.seed": 7})
>>> sc.actuators.omega_n, sc.actuators.zeta, sc.seed
(2.0, 0.5, 7)
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from vfa.sim.scenarios.random_plant import true_uncertainty

from .errors import CampaignSpecError

__all__ = ["KNOWN_PREFIXES", "apply_overrides", "channel_names"]

KNOWN_PREFIXES = ("actuator.", "actuators.", "lambda.", "lambda_scale", "theta_scale", "eta0",
                  "noise.", "commands", "t_final", "dt", "plant.", "sine.", "seed")


def channel_names(sc: Any) -> tuple[str, ...]:
    """Controller input channels of the scenario's plant (rows of Lambda*).

    Examples
    --------
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> channel_names(load_scenario("fig6-1a")), channel_names(load_scenario("fig4-5b"))
    (('u_e', 'u_a'), ('u',))
    """
    if sc.plant.kind == "random":
        return tuple(f"u{i}" for i in range(sc.plant.inputs))
    return ("u_e", "u_a") if sc.plant.kind == "nonlinear" else ("u",)


def _lambda_matrix(sc: Any) -> list[list[float]]:
    m = len(channel_names(sc))
    lam = sc.uncertainty.Lambda
    if lam is None and sc.plant.kind == "random":  # the draw's Lambda*
        lam = true_uncertainty(sc)[0].tolist()
    if lam is None:
        return [[1.0 if i == j else 0.0 for j in range(m)] for i in range(m)]
    if len(lam) == 1 and len(lam[0]) == 1 and m > 1:
        return [[lam[0][0] if i == j else 0.0 for j in range(m)] for i in range(m)]
    return [list(r) for r in lam]


def _set_path(obj: Any, path: list[str], value: Any, full: str) -> Any:
    if not dataclasses.is_dataclass(obj):
        raise CampaignSpecError(f"parameter {full!r}: {type(obj).__name__} has no fields")
    names = [f.name for f in dataclasses.fields(obj)]
    head = path[0]
    if head not in names:
        raise CampaignSpecError(
            f"parameter {full!r}: {type(obj).__name__} has no field {head!r} "
            f"(fields: {', '.join(names)}); see vfa.sim.campaign.overrides for campaign names"
        )
    if len(path) == 1:
        cur = getattr(obj, head)
        if isinstance(cur, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if (isinstance(cur, int) and not isinstance(cur, bool) and isinstance(value, float)
                and value.is_integer()):  # an integer read back from a table (e.g. plant.seed)
            value = int(value)
        return dataclasses.replace(obj, **{head: value})
    return dataclasses.replace(obj, **{head: _set_path(getattr(obj, head), path[1:], value, full)})


def _commands_from_table(table: Any, full: str) -> Any:
    from vfa.sim.scenarios.scenario import ScenarioError, parse_commands

    if not isinstance(table, dict):
        raise CampaignSpecError(f"parameter {full!r}: a commands value must be a table")
    try:
        return parse_commands(table, f"parameter {full!r}")
    except ScenarioError as exc:
        raise CampaignSpecError(str(exc)) from None


def _set_command(sc: Any, channel: str, field: str, value: Any, full: str) -> Any:
    from vfa.sim.scenarios.scenario import CommandChannel

    chans = list(sc.commands.channels)
    names = [k for k, _ in chans]
    if channel not in names:
        raise CampaignSpecError(
            f"parameter {full!r}: the base scenario has no command channel {channel!r} "
            f"(channels: {names})"
        )
    i = names.index(channel)
    ch = chans[i][1]
    if field == "steps":
        try:
            steps = tuple((float(t), float(v)) for t, v in value)
        except (TypeError, ValueError) as exc:
            raise CampaignSpecError(f"parameter {full!r}: steps must be [[t, value], ...]")\
                from exc
        ch = CommandChannel(initial=ch.initial, steps=steps)
    elif field == "initial":
        ch = CommandChannel(initial=float(value), steps=ch.steps)
    else:
        raise CampaignSpecError(f"parameter {full!r}: use commands.{channel}.steps or .initial")
    chans[i] = (channel, ch)
    return dataclasses.replace(sc, commands=dataclasses.replace(sc.commands,
                                                                channels=tuple(chans)))


def apply_overrides(sc: Any, params: dict[str, Any]) -> Any:
    """Return the scenario with ``params`` applied (see the module table), re-validated.

    Raises
    ------
    CampaignSpecError
        Unknown parameter name or a value the scenario schema rejects.
    """
    from vfa.sim.scenarios.scenario import ScenarioError

    out = sc
    lam = None
    theta_scale = None
    for full, value in params.items():
        parts = full.split(".")
        head = parts[0]
        if head in ("actuator", "actuators") and len(parts) == 2:
            out = _set_path(out, ["actuators", parts[1]], value, full)
        elif head == "lambda" and len(parts) == 2:
            lam = lam if lam is not None else _lambda_matrix(out)
            chans = channel_names(out)
            if parts[1] not in chans:
                raise CampaignSpecError(f"parameter {full!r}: channel must be one of {chans}")
            i = chans.index(parts[1])
            lam[i][i] = float(value)
        elif head == "lambda_scale":
            lam = lam if lam is not None else _lambda_matrix(out)
            chans = channel_names(out)
            if len(parts) == 1:
                rows = range(len(chans))
            elif len(parts) == 2 and parts[1] in chans:
                rows = [chans.index(parts[1])]
            else:
                raise CampaignSpecError(
                    f"parameter {full!r}: use lambda_scale or lambda_scale.<channel> with "
                    f"channel in {chans}"
                )
            for i in rows:
                lam[i] = [float(value) * v for v in lam[i]]
        elif full == "theta_scale":
            theta_scale = float(value)
        elif full == "eta0":
            out = _set_path(out, ["plant", "eta0_deg"], value, full)
        elif full in ("noise.seed", "seed"):
            out = dataclasses.replace(out, seed=int(value))
        elif full == "commands":
            out = dataclasses.replace(out, commands=_commands_from_table(value, full))
        elif head == "commands" and len(parts) == 3:
            out = _set_command(out, parts[1], parts[2], value, full)
        else:
            out = _set_path(out, parts, value, full)
    for name in ("t_final", "dt", "log_dt"):  # named errors, not ZeroDivisionError / NaN
        v = getattr(out, name)
        if name in params and (isinstance(v, bool) or not isinstance(v, int | float)
                               or not (math.isfinite(v) and v > 0)):
            raise CampaignSpecError(f"parameter {name!r} must be a finite number of seconds "
                                    f"> 0 (got {params[name]!r})")
    if "dt" in params and "log_dt" not in params:  # keep log_dt a multiple of dt (as vfa sim)
        out = dataclasses.replace(out, log_dt=max(1, round(out.log_dt / out.dt)) * out.dt)
    if lam is not None:
        out = dataclasses.replace(out, uncertainty=dataclasses.replace(
            out.uncertainty, Lambda=tuple(tuple(r) for r in lam)))
    if theta_scale is not None:
        th = out.uncertainty.Theta
        if th is None and out.plant.kind == "random":  # the draw's Theta*
            th = true_uncertainty(out)[1].tolist()
        if th is None:
            raise CampaignSpecError(
                "parameter 'theta_scale': the base scenario has no [uncertainty].Theta to scale"
            )
        out = dataclasses.replace(out, uncertainty=dataclasses.replace(
            out.uncertainty, Theta=tuple(tuple(theta_scale * v for v in r) for r in th)))
    try:
        return out.replace()
    except ScenarioError as exc:
        raise CampaignSpecError(f"campaign parameters {params}: {exc}") from exc
