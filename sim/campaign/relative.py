"""Tracking error relative to a reference controller on the same sample (issue 13).

A measure that does not depend on the 5 % success label: for every sample and channel the
ratio

.. math::

    \\rho_{c,k} = \\frac{\\int_0^{t_{end}} |e_k|\\,dt \\;\\text{(controller } c)}
                     {\\int_0^{t_{end}} |e_k|\\,dt \\;\\text{(reference, same sample)}}

of the ``integral_abs_error.<k>`` metrics (:func:`vfa.sim.analysis.metrics.integral_abs_error`).
Both runs of a sample see the same actuator, noise and commands (paired design), and run to
the same ``t_end`` when both stay in the envelope. A diverged run has no integral (its error
is unbounded): the pair is then counted apart - ``only_reference_diverged`` (the controller
is better by any measure), ``only_controller_diverged`` (worse) or ``both_diverged`` - and
the ratio percentiles are over the pairs where both stayed bounded. Pairs with an
infrastructure failure on either side are left out.

Examples
--------
>>> rows = [{"run": 0, "controller": "baseline", "status": "ok",
...          "integral_abs_error.az": 4.0},
...         {"run": 0, "controller": "rd3", "status": "ok", "integral_abs_error.az": 1.0},
...         {"run": 1, "controller": "baseline", "status": "diverged"},
...         {"run": 1, "controller": "rd3", "status": "ok", "integral_abs_error.az": 2.0}]
>>> d = relative_iae(rows, ["baseline", "rd3"])["rd3"]["az"]
>>> d["n_bounded"], d["ratio"]["p50"], d["only_reference_diverged"], d["better"]
(1, 0.25, 1, 2)
"""

from __future__ import annotations

from typing import Any

from .results import finite
from .stats import percentiles

__all__ = ["PREFIX", "relative_iae"]

#: Column prefix of the per-channel integral in the campaign table.
PREFIX = "integral_abs_error."

_FINISHED = ("ok", "diverged")


def _channels(rows: list[dict]) -> list[str]:
    return sorted({k[len(PREFIX):] for r in rows for k in r if k.startswith(PREFIX)})


def _pair_counts(ref: dict, ctl: dict, key: str) -> tuple[str, float | None]:
    """Classify one pair: ('bounded', ratio) / ('only_reference_diverged', None) / ..."""
    rd, cd = ref["status"] == "diverged", ctl["status"] == "diverged"
    if rd and cd:
        return "both_diverged", None
    if rd:
        return "only_reference_diverged", None
    if cd:
        return "only_controller_diverged", None
    a, b = ctl.get(key), ref.get(key)
    if not (finite(a) and finite(b)):
        return "missing", None
    if b == 0.0:
        return ("bounded", 1.0) if a == 0.0 else ("missing", None)
    return "bounded", float(a) / float(b)


def relative_iae(rows: list[dict], controllers: list[str],
                 reference: str = "baseline") -> dict[str, Any]:
    """Per controller (other than ``reference``) and channel: the ratio statistics.

    Parameters
    ----------
    rows : list of dict
        Campaign table rows (:func:`~.results.records_to_rows`).
    controllers : list of str
        The campaign's controllers; empty result when ``reference`` is not among them.
    reference : str
        The controller every other one is compared with (the baseline).

    Returns
    -------
    dict
        ``{controller: {channel: {"n_pairs", "n_bounded", "ratio": percentiles (p5, p50,
        p95), "better", "worse", "only_reference_diverged", "only_controller_diverged",
        "both_diverged"}}}``; ``better`` counts bounded pairs with ratio < 1 plus
        ``only_reference_diverged``, ``worse`` ratio > 1 plus ``only_controller_diverged``.
    """
    if reference not in controllers:
        return {}
    by = {(r["run"], r["controller"]): r for r in rows if r.get("status") in _FINISHED}
    samples = sorted({s for s, c in by if c == reference})
    out: dict[str, Any] = {}
    for c in controllers:
        if c == reference:
            continue
        pairs = [(by[(s, reference)], by[(s, c)]) for s in samples if (s, c) in by]
        per: dict[str, Any] = {}
        for ch in _channels(rows):
            counts = {"bounded": 0, "only_reference_diverged": 0,
                      "only_controller_diverged": 0, "both_diverged": 0, "missing": 0}
            ratios = []
            for ref, ctl in pairs:
                kind, q = _pair_counts(ref, ctl, PREFIX + ch)
                counts[kind] += 1
                if q is not None:
                    ratios.append(q)
            per[ch] = {
                "n_pairs": len(pairs), "n_bounded": counts["bounded"],
                "ratio": percentiles(ratios, qs=(5, 50, 95)),
                "better": sum(q < 1.0 for q in ratios) + counts["only_reference_diverged"],
                "worse": sum(q > 1.0 for q in ratios) + counts["only_controller_diverged"],
                "only_reference_diverged": counts["only_reference_diverged"],
                "only_controller_diverged": counts["only_controller_diverged"],
                "both_diverged": counts["both_diverged"],
            }
        out[c] = per
    return out
