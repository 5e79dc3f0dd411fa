"""The command-profile rule of the thesis scenarios: segments long enough that "settled" means
settled (issue 13 decision 3; fixed before any label is looked at).

Rule. For each chapter, take the nominal closed loops of the designs its scenarios compare
(the LQR reference loop :math:`\\dot x = (A - BK)x + B_z z_{cmd}` of each design at the
reference trim, with the scenario's first-order command prefilter). ``T_s`` is the slowest
5 % settling time over designs and tracked channels (a unit step of one command, the others
held). Every command segment - the time between two consecutive changes of *any* command -
lasts ``T_seg = 3 T_s`` rounded up to 10 s, the commands change one at a time in the
thesis' order (eta 10 -> 11 -> 12 -> 11 -> 10 deg interleaved with the A_z steps
+-0.5 ft/s^2), and the run ends one segment after the last change. The settled window of
:mod:`.metrics` (the last 10 s of a segment) then lies > 2 T_s after the change.

Examples
--------
>>> schedule_steps([("eta_deg", 11.0), ("az", 0.5), ("az", 0.0)], 100.0)
({'eta_deg': [[100.0, 11.0]], 'az': [[200.0, 0.5], [300.0, 0.0]]}, 400.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.signal as sg
from vfa.sim.loop.controllers import build_design

__all__ = ["THESIS_SEQUENCE", "FACTOR", "settling_times", "segment_length", "schedule_steps",
           "profile_violations", "chapter_settling"]

#: The order of command changes of the nonlinear scenarios (chapters 5, 6).
THESIS_SEQUENCE: tuple[tuple[str, float], ...] = (
    ("eta_deg", 11.0), ("az", 0.5), ("az", 0.0), ("eta_deg", 12.0), ("az", -0.5),
    ("az", 0.0), ("eta_deg", 11.0), ("az", 0.5), ("az", 0.0), ("eta_deg", 10.0),
    ("az", -0.5), ("az", 0.0))
#: Segment length / slowest settling time.
FACTOR = 3.0


def settling_times(design: Any, shaping_tau: float, band: float = 0.05,
                   horizon: float = 2000.0) -> list[float]:
    """5 % settling time (s) of each tracked channel of the nominal loop of ``design``: the
    reference model ``(A - B K)`` driven by a unit step of that command through the
    prefilter ``1 / (shaping_tau s + 1)``; the tracked output ``z = C_z x + D_z u``,
    ``u = -K x``."""
    P = design.plant
    A, B, Bz, K = (np.asarray(v, dtype=float) for v in (P.A, P.B, P.Bz, design.K))
    Cz = np.asarray(P.Cz, dtype=float)
    Dz = np.zeros((Cz.shape[0], B.shape[1])) if P.Dz is None else np.asarray(P.Dz, float)
    n, d = A.shape[0], Bz.shape[1]
    t = np.linspace(0.0, horizon, int(horizon * 20) + 1)
    out = []
    for j in range(d):
        Aa = np.block([[A - B @ K, Bz[:, [j]]],
                       [np.zeros((1, n)), -np.ones((1, 1)) / max(shaping_tau, 1e-6)]])
        Ba = np.vstack([np.zeros((n, 1)), np.ones((1, 1)) / max(shaping_tau, 1e-6)])
        Ca = np.hstack([(Cz - Dz @ K)[[j]], np.zeros((1, 1))])
        _, y, _ = sg.lsim((Aa, Ba, Ca, np.zeros((1, 1))), np.ones_like(t), t)
        late = np.nonzero(np.abs(np.ravel(y) - 1.0) > band)[0]
        if late.size and late[-1] == t.size - 1:
            raise ValueError(f"channel {j} of {design.name!r} has not settled in {horizon} s")
        out.append(float(t[late[-1]]) if late.size else 0.0)
    return out


def segment_length(settle: Sequence[float], factor: float = FACTOR,
                   quantum: float = 10.0) -> float:
    """``factor x max(settle)`` rounded up to ``quantum`` seconds.

    Examples
    --------
    >>> segment_length([76.1, 38.8])
    230.0
    """
    return quantum * math.ceil(factor * max(settle) / quantum)


def schedule_steps(sequence: Sequence[tuple[str, float]], seg: float):
    """``({channel: [[t, value], ...]}, t_final)``: one change every ``seg`` seconds from
    ``seg`` on, the run ending ``seg`` after the last change."""
    steps: dict[str, list[list[float]]] = {}
    for i, (ch, val) in enumerate(sequence):
        steps.setdefault(ch, []).append([float((i + 1) * seg), float(val)])
    return steps, float((len(sequence) + 1) * seg)


def profile_violations(scenario: Any, settle: float, factor: float = FACTOR) -> list[str]:
    """Segments of ``scenario``'s command profile shorter than ``factor x settle`` (the
    first segment starts at 0, the last one ends at ``t_final``)."""
    times = sorted({t for _, ch in scenario.commands.channels for t, _ in ch.steps})
    edges = [0.0, *times, float(scenario.t_final)]
    need = factor * settle
    return [f"segment {a:g}-{b:g} s lasts {b - a:g} s < {need:.1f} s"
            for a, b in zip(edges, edges[1:], strict=False) if b - a < need - 1e-9]


def chapter_settling(scenario: Any) -> float:
    """The slowest settling time over the designs of the controllers ``scenario`` compares
    (its ``[thesis] outcome`` keys), at the reference trim (:func:`settling_times`)."""
    kinds = list(scenario.thesis_outcome) or ["baseline"]
    fixed = scenario.replace(controller=tuple((k, v) for k, v in scenario.controller
                                              if k != "gains"))
    return max(max(settling_times(build_design(fixed, k), scenario.commands.shaping_tau))
               for k in kinds)
