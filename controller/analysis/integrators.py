"""Integrator counts per controller component, next to the thesis' Table 6.1.

Two counts, both from state dimensions:

- :func:`equation_counts` - straight from the controller equations with the dimensions of
  a design record (``n`` states, ``m`` inputs, ``p`` outputs, ``d`` tracked outputs,
  ``n_p`` plant states): every filter channel of order ``k`` is ``k`` integrators, every
  adapted scalar one integrator (tuner states and tuner inputs both count). ``structured``
  uses the parameter structure the thesis states (:math:`\\Theta` / :math:`\\Psi_1` on
  ``x_p`` only (4.9), (6.65); :math:`\\Psi_2` of (5.3) on the actuator states only;
  :math:`\\psi_2^1` with zero pseudo columns (D.9)).
- :func:`runtime_counts` - the component sizes of the run-time controller
  (``vfa.controller.runtime``, ``integrator_counts``) built from the same record, when
  that layer is available (it also counts the integral errors ``w_z`` as controller
  states).

Table 6.1 (printed): only the baseline (``n``) and relative-degree-one
(``n + m n_p + m^2``, ``= n (1 + m)`` when ``m = d``) columns follow from a formula; the
"3-wing VFA (6 states)" row implies a 2-input 6-state model that is none of the thesis'
models (the rd2/rd3 designs have 10 and 12 states).

Examples
--------
>>> c = equation_counts("rd1", n=8, m=2, p=3, d=2, n_p=6)
>>> c["total"], c["Theta"], c["Lambda"]
(24, 12, 4)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["THESIS_TABLE_6_1", "equation_counts", "record_dims", "design_counts",
           "runtime_counts", "markdown_table"]

#: Table 6.1 as printed: row -> (baseline, rd1, rd2, rd3, classical).
THESIS_TABLE_6_1 = {
    "3-Wing VFA (6 states)": (6, 18, 48, 169, 1328),
    "Vulture VFA (122 states)": (122, 366, 412, 2162, 68238),
}


def equation_counts(kind: str, n: int, m: int, p: int, d: int, n_p: int,
                    structured: bool = False) -> dict[str, int]:
    """Integrators per component of the ``kind`` controller (module docstring).

    ``kind``: ``"baseline"`` (observer (4.8) only), ``"rd1"`` ((4.8), (4.11)), ``"rd2"``
    ((5.9), (5.11), (5.25)), ``"rd3"`` ((6.52), (6.61), (6.62), (6.66), (6.80), (6.86)).

    Examples
    --------
    >>> equation_counts("rd3", n=12, m=2, p=3, d=2, n_p=6)["total"]
    334
    """
    c: dict[str, int] = {"x_m (observer/CRM)": n}
    if kind == "baseline":
        pass
    elif kind == "rd1":
        c["Theta"] = m * (n_p if structured else n_p)
        c["Lambda"] = m * m
    elif kind == "rd2":
        n_u = m                                           # actuator states w_u
        c["u_bl_bar filter (5.11)"] = m
        c["x_m_bar filter (5.11)"] = n_u if structured else n
        c["e_sy_bar filter (5.11)"] = p
        c["Lambda (Omega)"] = m * m
        c["Psi_1 (Omega)"] = m * (n_p if structured else n)
        c["Psi_2 (Omega)"] = m * (n_u if structured else n)
        c["psi_2^1 (5.25)"] = m * (m if structured else p)
    elif kind == "rd3":
        rows = m + (n_p if structured else n) + 2 * n       # xi_bar (6.79)
        c["u_bl_bar^[2] filter (6.66)"] = 2 * m
        c["x_m_bar^[1],[2] filter (6.66)"] = 2 * n
        c["e_psi_y^[1],[2] filter (6.61)"] = 2 * p
        c["e_psi_y^[1][2] filter (6.61)"] = 2 * m
        c["e_y1^0 integral (6.62)"] = n
        c["e_Psi1_y^[1] filter (6.62)"] = 2 * m
        c["e_Psi1_y^[1][2] filter (6.62)"] = 2 * m
        c["tuner X_Omega (6.80)"] = 2 * m * rows
        c["tuner X_Phi (6.80)"] = 2 * m * 3 * m
        c["tuner input Omega' (6.86)"] = m * rows
        c["tuner input Phi' (6.86)"] = m * 3 * m
    else:
        raise ValueError(f"unknown controller kind {kind!r} (baseline, rd1, rd2, rd3)")
    c["total"] = sum(c.values())
    return c


def record_dims(record: Any) -> dict[str, int]:
    """``n, m, p, d, n_p`` of a design record (D1's or D2's).

    ``d`` = columns of ``Bz``; ``n_p = n - d - (r - 1) m`` (the actuator states sit between
    ``x_p`` and ``w_z`` in (5.3) / (6.46)).
    """
    plant = record.plant
    d = plant.Bz.shape[1] if plant.Bz is not None else 0
    r = int(getattr(record, "r", 1))
    return {"n": plant.n, "m": plant.m, "p": plant.p, "d": d,
            "n_p": plant.n - d - (r - 1) * plant.m}


def design_counts(record: Any, kind: str | None = None, structured: bool = False
                  ) -> dict[str, int]:
    """:func:`equation_counts` with the dimensions of ``record``."""
    kind = kind or str(getattr(record, "name", getattr(record, "kind", "rd1")))
    return equation_counts(kind, structured=structured, **record_dims(record))


def runtime_counts(record: Any, kind: str) -> dict[str, int] | None:
    """Component sizes of the run-time controller built from ``record`` (``None`` when the
    run-time layer is not available or cannot build it)."""
    try:
        from vfa.controller.runtime import integrator_counts, make_controller

        return dict(integrator_counts(make_controller(kind, record)))
    except Exception:  # noqa: BLE001 - optional layer; absence is reported as None
        return None


def markdown_table(records: Mapping[str, Any], thesis: Mapping[str, Sequence[int]]
                   = THESIS_TABLE_6_1, runtime: bool = False) -> str:
    """Markdown: per-component counts of each controller next to Table 6.1.

    Parameters
    ----------
    records : mapping
        ``{"baseline": rd1_record, "rd1": rd1_record, "rd2": rd2_record, "rd3": rd3_record}``
        (the baseline uses the rd1 plant).
    runtime : bool
        Add the run-time controller's component sizes (:func:`runtime_counts`).
    """
    kinds = [k for k in ("baseline", "rd1", "rd2", "rd3") if k in records]
    lines = ["| controller | plant (n, m, p, n_p) | component | equations | structured |"
             + (" run-time |" if runtime else ""), "|---|---|---|---|---|" +
             ("---|" if runtime else "")]
    totals = {}
    for k in kinds:
        rec = records[k]
        dims = record_dims(rec)
        full = design_counts(rec, k)
        st = design_counts(rec, k, structured=True)
        rt = runtime_counts(rec, k) if runtime else None
        totals[k] = (full["total"], st["total"], None if rt is None else rt.get("total"))
        first = True
        for comp, v in full.items():
            if comp == "total":
                continue
            pl = f"({dims['n']}, {dims['m']}, {dims['p']}, {dims['n_p']})" if first else ""
            lines.append(f"| {k if first else ''} | {pl} | {comp} | {v} | {st[comp]} |"
                         + (" |" if runtime else ""))
            first = False
        rt_txt = "n/a" if rt is None else ", ".join(f"{a} {b}" for a, b in rt.items()
                                                     if a != "total") + f" (total {rt['total']})"
        lines.append(f"| | | **total** | **{full['total']}** | **{st['total']}** |"
                     + (f" {rt_txt} |" if runtime else ""))
    out = "\n".join(lines)
    hdr = ["| row | " + " | ".join(kinds) + " | classical |", "|---" * (len(kinds) + 2) + "|"]
    idx = {"baseline": 0, "rd1": 1, "rd2": 2, "rd3": 3}
    for row, vals in thesis.items():
        hdr.append(f"| Table 6.1 printed: {row} | " + " | ".join(str(vals[idx[k]]) for k in kinds)
                   + f" | {vals[4]} |")
    hdr.append("| this implementation, equations (structured) | " + " | ".join(
        f"{totals[k][0]} ({totals[k][1]})" for k in kinds) + " | - |")
    if any(totals[k][2] is not None for k in kinds):
        hdr.append("| this implementation, run-time controller states | " + " | ".join(
            "n/a" if totals[k][2] is None else str(totals[k][2]) for k in kinds) + " | - |")
    return "\n".join(hdr) + "\n\n" + out + "\n"
