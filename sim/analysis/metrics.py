"""Run metrics (``metrics.json``): divergence, settled tracking errors, success, effort.

* ``step_size`` per tracked channel: the smallest non-zero command step
  (``eta_deg`` in deg, ``az`` in ft/s^2).
* ``settled_error`` per channel: over the command segments (intervals between consecutive
  command changes of *any* channel, and the last one up to the end of the run), the
  largest mean ``|z - z_cmd|`` over the last 10 s of the segment (whole segment when
  shorter), against the shaped command, in the units above.
* ``success``: not diverged and every settled error <= 5 % of the channel's step size;
  ``false`` for a diverged run; ``null`` (*not judged*) when the run ended before any
  command segment was complete (:func:`unjudged_reason`): a run that never saw the response
  to a command step says nothing about tracking. ``success_reason`` says why, in words.
  A *command segment* starts at a command change (a step of any channel, ``t > 0``) and is
  complete when the run reaches the next command change, or - after the last change -
  when the run lasts ``SETTLE_WINDOW`` (10 s) beyond it (so its settled window lies entirely
  after the step). The initial hold ``[0, first change)`` is no command segment.
* ``integral_abs_error`` per channel: :math:`\\int_0^{t_{end}} |z - z_{cmd}|\\,dt` over the
  logged samples (trapezoid rule; deg s, ft/s^2 s), ``null`` for a diverged run. It does not
  depend on the 5 % label; the campaign report compares it with the baseline's on the same
  sample (:mod:`vfa.sim.campaign.relative`).
* ``tracking_rms`` per channel over the whole run; ``max_input_deflection``,
  ``max_input_rate`` per input in its own units, ``max_surface_deflection_deg``,
  ``max_surface_rate_deg_s`` for the inputs that are angles (:func:`input_extremes`);
  ``actuators``: the simulated actuators (order, kind, parameters, limits; a scenario
  without an ``[actuators]`` table gets :data:`vfa.sim.scenarios.scenario.DEFAULT_ACTUATORS`);
  ``max_abs_parameter``, ``wall_time_s`` and ``wall_per_sim_second``.

A run that diverged reports ``settled_error = null`` (no settled segments).

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0, 40, 401); zc = np.where(t >= 20, 1.0, 0.0)[:, None]
>>> seg = settled_errors(t, zc, zc + 0.01, np.array([20.0]), 40.0)
>>> [round(float(v), 6) for v in seg]
[0.01]
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from vfa.sim.loop.simulate import SimResult
from vfa.sim.scenarios.actuators import actuator_record
from vfa.sim.scenarios.reference import CommandSignal

__all__ = ["compute_metrics", "input_extremes", "integral_abs_error", "settled_errors",
           "unjudged_reason", "SUCCESS_FRACTION", "SETTLE_WINDOW"]

SUCCESS_FRACTION = 0.05
SETTLE_WINDOW = 10.0
_CHANNEL_Z = {"eta_deg": "eta", "az": "Az"}


def _to_report_units(channel: str, v: np.ndarray) -> np.ndarray:
    return np.degrees(v) if channel == "eta_deg" else np.asarray(v)


def settled_errors(t: np.ndarray, z_cmd: np.ndarray, z: np.ndarray, change_times: np.ndarray,
                   t_end: float, window: float = SETTLE_WINDOW) -> np.ndarray:
    """Per channel: max over segments of mean ``|z - z_cmd|`` on the segment's last window.

    Parameters
    ----------
    t : ndarray (N,)
    z_cmd, z : ndarray (N, d)
    change_times : ndarray
        Command change times (segment boundaries).
    t_end : float
        End of the last segment.
    """
    bounds = [0.0] + [float(c) for c in change_times if 0.0 < c < t_end] + [t_end]
    err = np.abs(z - z_cmd)
    worst = np.zeros(z.shape[1])
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        lo = max(a, b - window)
        sel = (t >= lo - 1e-9) & (t < b - 1e-9) if b < t_end else (t >= lo - 1e-9)
        if not np.any(sel):
            continue
        worst = np.maximum(worst, err[sel].mean(axis=0))
    return worst


def integral_abs_error(t: np.ndarray, z_cmd: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Per channel :math:`\\int |z - z_{cmd}|\\,dt` over the samples (trapezoid rule).

    Parameters
    ----------
    t : ndarray (N,)
    z_cmd, z : ndarray (N, d)

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 11)
    >>> integral_abs_error(t, np.zeros((11, 1)), np.full((11, 1), -0.5)).tolist()
    [5.0]
    """
    err = np.abs(np.asarray(z) - np.asarray(z_cmd))
    if err.shape[0] < 2:
        return np.zeros(err.shape[1])
    return np.trapezoid(err, np.asarray(t), axis=0)


def unjudged_reason(change_times: np.ndarray, t_end: float,
                    window: float = SETTLE_WINDOW) -> str | None:
    """Why a run that did not diverge cannot be judged, or None when it can.

    A run is judged when at least one command segment is complete (see the module
    docstring): ``[c_k, c_{k+1})`` with ``c_{k+1} <= t_end``, or ``[c_n, t_end]`` after the
    last change ``c_n`` with ``t_end >= c_n + window``.

    Parameters
    ----------
    change_times : ndarray
        Command change times (any channel).
    t_end : float
        End of the run [s].
    window : float
        Settling window after the last command change [s].

    Examples
    --------
    >>> print(unjudged_reason(np.array([30.0, 90.0]), 20.0))  # doctest: +NORMALIZE_WHITESPACE
    run ends at 20 s before the first command segment is complete (first command step at
    30 s, segment complete at 90 s)
    >>> unjudged_reason(np.array([30.0, 90.0]), 90.0) is None
    True
    >>> unjudged_reason(np.array([10.0]), 20.0) is None
    True
    """
    cs = sorted({float(c) for c in change_times if c > 0.0})
    if not cs:
        return ("the scenario commands no step (no command change after t = 0): tracking "
                "cannot be judged")
    ends = [*cs[1:], cs[-1] + window]
    if any(e <= t_end + 1e-9 for e in ends):
        return None
    last = f" (the last command change + the {window:g} s settling window)" \
        if len(cs) == 1 else ""
    return (f"run ends at {t_end:g} s before the first command segment is complete (first "
            f"command step at {cs[0]:g} s, segment complete at {ends[0]:g} s{last})")


def input_extremes(res: SimResult) -> dict[str, dict[str, float | None]]:
    """Largest ``|delta|`` and ``|delta_rate|`` per input: ``max_input_deflection``,
    ``max_input_rate`` in each input's units (and per second), every input;
    ``max_surface_deflection_deg``, ``max_surface_rate_deg_s`` in deg, deg/s, the inputs that
    are angles in rad only (every VFA surface; a linear plant's ``[plant] angle_inputs``)."""
    names, angle = res.plant.u_names, res.plant.input_is_angle
    out: dict[str, dict[str, float | None]] = {}
    for key, arr in (("deflection", res.delta), ("rate", res.delta_rate)):
        peak = [float(np.abs(arr[:, i]).max()) if arr.shape[0] else None
                for i in range(len(names))]
        deg_key = "max_surface_deflection_deg" if key == "deflection" else "max_surface_rate_deg_s"
        out[f"max_input_{key}"] = dict(zip(names, peak, strict=True))
        out[deg_key] = {n: (None if v is None else math.degrees(v))
                        for n, v, a in zip(names, peak, angle, strict=True) if a}
    return out


def compute_metrics(res: SimResult) -> dict[str, Any]:
    """All metrics of a run as a JSON-ready dict (see the module docstring)."""
    sc = res.scenario
    channels = sc.tracked
    steps: dict[str, float | None] = {}
    for ch in channels:
        spec = sc.commands.channel(ch)
        vals = [spec.initial] + [v for _, v in spec.steps]
        jumps = [abs(b - a) for a, b in zip(vals[:-1], vals[1:], strict=True) if b != a]
        steps[ch] = min(jumps) if jumps else None
    change = CommandSignal.from_spec(sc.commands, channels, sc.plant.eta0_deg).change_times()
    out: dict[str, Any] = {
        "scenario": sc.name,
        "controller": res.controller_name,
        "diverged": bool(res.diverged),
        "diverged_reason": res.reason or None,
        "diverged_time": res.t_diverged,
        "t_end": res.t_end,
        "t_final": sc.t_final,
        "step_size": steps,
    }
    z = {ch: _to_report_units(ch, res.z[:, i]) for i, ch in enumerate(channels)}
    zc = {ch: _to_report_units(ch, res.z_cmd[:, i]) for i, ch in enumerate(channels)}
    if res.diverged:
        out["settled_error"] = None
        out["integral_abs_error"] = None
        out["success"] = False
        t_div = res.t_diverged if res.t_diverged is not None else res.t_end
        out["success_reason"] = (f"diverged at t = {t_div:g} s"
                                 + (f": {res.reason}" if res.reason else ""))
    else:
        Z = np.column_stack([z[ch] for ch in channels])
        ZC = np.column_stack([zc[ch] for ch in channels])
        se = settled_errors(res.t, ZC, Z, change, res.t_end)
        iae = integral_abs_error(res.t, ZC, Z)
        out["integral_abs_error"] = {ch: float(v) for ch, v in zip(channels, iae, strict=True)}
        out["settled_error"] = {ch: float(v) for ch, v in zip(channels, se, strict=True)}
        bad = []
        for ch, v in zip(channels, se, strict=True):
            ref = steps[ch]
            if ref is None:
                bad.append(f"{ch} has no command step")
            elif not math.isfinite(v) or v > SUCCESS_FRACTION * ref:
                bad.append(f"settled error of {ch} {v:.4g} > {SUCCESS_FRACTION:g} x step "
                           f"{ref:g}")
        unjudged = unjudged_reason(change, res.t_end)
        if unjudged is not None:
            out["success"] = None
            out["success_reason"] = unjudged
        else:
            out["success"] = not bad
            out["success_reason"] = "; ".join(bad) if bad else (
                f"every settled error <= {SUCCESS_FRACTION:g} x its command step")
    out["success_criterion"] = (f"not diverged and settled_error <= {SUCCESS_FRACTION:g} * "
                                f"step_size per channel (mean |z - z_cmd| over the last "
                                f"{SETTLE_WINDOW:g} s of each command segment); null = not "
                                f"judged (no command segment complete)")
    out["tracking_rms"] = {
        ch: float(np.sqrt(np.mean((z[ch] - zc[ch]) ** 2))) if res.t.size else None
        for ch in channels
    }
    out.update(input_extremes(res))
    out["actuators"] = actuator_record(sc.actuators)
    out["max_abs_parameter"] = (float(np.abs(res.params).max())
                                if res.params.size else None)
    out["wall_time_s"] = float(res.wall_time)
    out["wall_per_sim_second"] = float(res.wall_time / max(res.t_end, 1e-12))
    out["dt"] = res.dt
    out["n_steps"] = int(res.n_steps)
    out["seed"] = int(res.seed)
    return out
