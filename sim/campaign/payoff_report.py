"""The markdown section of :func:`~.payoff.payoff` in ``report.md``.

Examples
--------
>>> p = {"laws": {"rd2": {"n": 2, "classes": {"kept": 1, "harm": 1}, "success": {"k": 1,
...      "n": 2, "rate": 0.5}, "harm": {"k": 1, "n": 2, "rate": 0.5}, "rescue": None,
...      "tracking_cost": {}, "outside": {"n": 0, "reasons": {}}}}, "recoverable": None,
...      "cost_target": 1.5}
>>> "| rd2 | 2 | 1/2 (50.0%) | 1/2 (50.0%) | - |" in "\\n".join(payoff_lines(p))
True
"""

from __future__ import annotations

from typing import Any

from .payoff import CLASSES

__all__ = ["payoff_lines"]


def _frac(d: dict | None) -> str:
    if not d:
        return "-"
    rate = d.get("rate")
    return f"{d['k']}/{d['n']}" + ("" if rate is None else f" ({100 * rate:.1f}%)")


def _num(x: Any) -> str:
    return "-" if x is None else f"{x:.3g}"


def payoff_lines(p: dict) -> list[str]:
    """Markdown lines: the per-law table, the class counts, the tracking cost and the
    runs outside the assumptions (empty without a baseline)."""
    laws = p.get("laws") or {}
    if not laws:
        return []
    rec = p.get("recoverable")
    lines = ["", "## Does adaptation pay? (against the baseline and the clairvoyant)", "",
             "*harm* = samples the baseline keeps and the law loses / samples the baseline "
             "keeps; *rescue* = recoverable baseline failures the law recovers / recoverable "
             "baseline failures (recoverable: the clairvoyant - the baseline's design on the "
             "true plant - succeeds); runs outside the law's assumptions are counted apart.",
             ""]
    if rec:
        lines += [f"Baseline failures: {rec['baseline_failures']}, of which recoverable "
                  f"{rec['recoverable']}, unrecoverable {rec['unrecoverable']} (the rest: "
                  "clairvoyant not judged).", ""]
    else:
        lines += ["No clairvoyant in this campaign: recoverability unknown, rescue not "
                  "computed.", ""]
    lines += ["| law | samples | success (inside assumptions) | harm | rescue | outside "
              "assumptions |", "|---|---|---|---|---|---|"]
    for law, d in laws.items():
        lines.append(f"| {law} | {d['n']} | {_frac(d['success'])} | {_frac(d['harm'])} | "
                     f"{_frac(d['rescue'])} | {d['outside']['n']} |")
    lines += ["", "| law | " + " | ".join(CLASSES) + " |",
              "|---|" + "---|" * len(CLASSES)]
    for law, d in laws.items():
        lines.append(f"| {law} | " + " | ".join(str(d["classes"].get(k, 0)) for k in CLASSES)
                     + " |")
    cost = [(law, ch, c) for law, d in laws.items() for ch, c in d["tracking_cost"].items()]
    if cost:
        t = p.get("cost_target", 1.5)
        lines += ["", f"Tracking cost = integral of |z - z_cmd| dt, law / clairvoyant, on the "
                  f"samples where both succeed (target <= {t}).", "",
                  "| law | channel | samples | p50 | p95 | max | within target |",
                  "|---|---|---|---|---|---|---|"]
        for law, ch, c in cost:
            lines.append(f"| {law} | {ch} | {c['n']} | {_num(c['ratio'].get('p50'))} | "
                         f"{_num(c['ratio'].get('p95'))} | {_num(c['max'])} | "
                         f"{c['within_target']}/{c['n']} |")
    reasons = [(law, why, n) for law, d in laws.items()
               for why, n in d["outside"]["reasons"].items()]
    if reasons:
        lines += ["", "Outside the law's assumptions (counted apart; successes among them: "
                  + ", ".join(f"{law} {d['outside'].get('n_success', 0)}/{d['outside']['n']}"
                              for law, d in laws.items() if d["outside"]["n"]) + "):", "",
                  "| law | failed assumption | samples |", "|---|---|---|"]
        lines += [f"| {law} | {why} | {n} |" for law, why, n in reasons]
    return lines
