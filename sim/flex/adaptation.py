"""Adaptation on the N-panel aircraft: loss (and surge) of effectiveness outside the
baseline's margins, alone and with the thesis' dihedral drift (issue 26, section 3).

Cases (:data:`CASES`): ``Lambda* = lambda I`` for ``lambda`` = 0.45, 0.4, 0.3 (below the
baseline's -6.3 dB input gain margin at N = 345: 10^(-6.3/20) = 0.48) and 5, 8 (above its
+13.9 dB: 4.95), each *alone* (``Theta* = 0``, the aircraft at trim) and *with drift*
(the ``uncertain`` case of :mod:`.closed_loop`: ``Theta*^T Phi(x_p)`` = :data:`~.closed_loop.
THETA_T` on the wing-shape functions, the wing starting with the 10 ft parabolic dihedral),
and the thesis' case ``Lambda* = 1.5`` with drift. The bank-to-turn manoeuvre of
:mod:`.closed_loop` on the full-order evaluation model.

Laws (:data:`LAWS`), all on the workflow's reduced design model:

* ``baseline``: the workflow's certified rd1 design, observer-based, fixed gains;
* ``clairvoyant``: the same design rule (:func:`.workflow.design_rule`: the thesis' eps,
  else the smallest certifiable) on the reduced model with the true ``Lambda*``
  (``B Lambda*``, ``D_z Lambda*``), fixed gains. The drift acts through the wing-shape
  functions of the nonlinear model, which the linear design model does not contain: the
  clairvoyant knows ``Lambda*`` only (stated in the table);
* ``rd1``: the adaptive law (4.7)-(4.8) with projection (4.56) and the Gamma rule
  :data:`GAMMA_RULE`; ``rd1-thesis``: the same with the thesis' Vulture value
  ``Gamma = 0.01 I`` (4.56).

**Gamma rule** (stated before the runs, sim/README.md "Rules"): every Gamma = gamma I with
gamma = 10, the project's one value for the laws of chapters 5-7 (the largest decade at
which rd3 runs at the 5 ms step of the VFA scenarios); the flex loop's step is 10 ms with
the observer and the plant integrated exactly (ETDRK4), the adaptive states by the same
step.

Success is the simulator's (:func:`vfa.sim.analysis.metrics.compute_metrics`: not diverged, every
settled roll / sideslip error <= 5 % of its command step); *kept* = stayed in the envelope
(not diverged). Parameter movement: ``max_t |theta(t) - theta(0)|_inf`` of the adaptive
parameters.

Examples
--------
>>> [c.label for c in CASES][:2]
['0.45', '0.45+drift']
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from vfa.controller.plants.plant import to_jsonable  # noqa: E402
from vfa.model.provenance import (  # noqa: E402
    code_version,
    content_hash,
    write_json_atomic,
)
from vfa.sim.analysis.metrics import compute_metrics  # noqa: E402
from vfa.sim.loop.run_inputs import run_inputs  # noqa: E402

from .actuators import thesis_actuators  # noqa: E402
from .closed_loop import THETA_T, prepare_case, sim_plant, tracking_metrics  # noqa: E402
from .plant import full_order_plant_model, parabolic_dihedral  # noqa: E402
from .workflow import design_rule  # noqa: E402

__all__ = ["Case", "CASES", "LAWS", "GAMMA_RULE", "THESIS_GAMMA", "TAIL_LIMIT_DEG", "true_design",
           "case_plant_of", "saturated_fraction", "adaptation_study", "study_table", "plot_study",
           "write_study", "main"]

#: gamma of the Gamma rule (module docstring) and the thesis' Vulture value (4.56).
GAMMA_RULE, THESIS_GAMMA = 10.0, 0.01
#: Magnitude limit of the tail (``de_diff``) of :func:`.actuators.thesis_actuators`, deg.
TAIL_LIMIT_DEG = 10.0
#: The laws compared.
LAWS = ("baseline", "clairvoyant", "rd1", "rd1-thesis")


@dataclass(frozen=True)
class Case:
    """``Lambda* = lam I``, with or without the dihedral drift and initial dihedral."""

    lam: float
    drift: bool

    @property
    def label(self) -> str:
        return f"{self.lam:g}" + ("+drift" if self.drift else "")


#: The cases of the module docstring.
CASES = tuple(Case(lam, d) for lam in (0.45, 0.4, 0.3, 5.0, 8.0) for d in (False, True)) + (
    Case(1.5, True),)


def true_design(res, lam: float):
    """The clairvoyant's design: the workflow's design rule on the reduced plant with
    ``B Lambda*`` (``Lambda* = lam I``)."""
    P = res.selection.plant
    Pt = dataclasses.replace(P, B=P.B * lam, Dz=None if P.Dz is None else P.Dz * lam)
    return design_rule(Pt, res.config)


def case_plant_of(res, pm, case: Case, tip_ft: float = 10.0):
    """The simulator plant of ``case`` (module docstring)."""
    if case.drift:
        return sim_plant(pm, case.lam, THETA_T, parabolic_dihedral(res.model, tip_ft))
    return sim_plant(pm, case.lam, np.zeros_like(np.asarray(THETA_T, dtype=float)))


def _deviation(r) -> np.ndarray | None:
    """``theta(t) - theta(0)`` at the logged samples where every parameter is finite (a run
    that leaves the envelope can end on a non-finite sample)."""
    if r.params.size == 0:
        return None
    d = r.params - r.params[0]
    return d[np.all(np.isfinite(d), axis=1)]


def _movement(r) -> float | None:
    d = _deviation(r)
    return None if d is None else float(np.abs(d).max())


def _range(r) -> list[float] | None:
    d = _deviation(r)
    return None if d is None else [float(d.min()), float(d.max())]


def saturated_fraction(r, channel: int, limit: float) -> float:
    """Fraction of the logged samples at which actuator ``channel``'s deflection is at its
    magnitude limit (within 0.1 % of ``limit``)."""
    return float(np.mean(np.abs(r.delta[:, channel]) >= 0.999 * limit))


def _metrics(r, limited: bool) -> dict:
    m = compute_metrics(r)
    return {**tracking_metrics(r), "success": m["success"], "settled_error": m.get(
        "settled_error"), "kept": not r.diverged, "parameter_movement": _movement(r),
        "parameter_range": _range(r),
        "tail_saturated_fraction": saturated_fraction(r, 1, TAIL_LIMIT_DEG) if limited
        else None}


def adaptation_study(res, cases=CASES, laws=LAWS, t_final: float = 80.0, dt: float = 0.01,
                     backend: str = "python", build_dir=None, keep_results: bool = False,
                     limited: bool = True) -> dict:
    """Every law on every case (module docstring); JSON-ready ``{"options", "runs"}``
    (``keep_results``: also ``"results"``, the :class:`~vfa.sim.loop.simulate.SimResult` per
    ``(case label, law)``, for the figures). ``limited = False``: the same actuators
    without magnitude and rate limits (``thesis_actuators(unlimited=True)``), the
    diagnostic that separates saturation from the rest (the plant class (2.2) has none)."""
    unknown = sorted(set(laws) - set(LAWS))
    if unknown:
        raise ValueError(f"unknown law(s) {unknown}; laws: {list(LAWS)}")
    pm = (getattr(res, "plant_model", None) if limited else None) or full_order_plant_model(
        res.model, res.models, res.selection.names, thesis_actuators(unlimited=not limited))
    runs, results = [], {}
    with tempfile.TemporaryDirectory(prefix="vfa-flex-") as tmp:
        pf = Path(tmp) / "plant_reduced.json"
        write_json_atomic(pf, res.design.plant.to_dict())
        fixed = {}
        for law in laws:
            if law == "clairvoyant":
                continue
            kind = "baseline" if law == "baseline" else "rd1"
            opts = {} if law == "baseline" else {
                "gamma": GAMMA_RULE if law == "rd1" else THESIS_GAMMA}
            fixed[law] = prepare_case(res, kind, "nominal", t_final, dt, plant_file=pf, pm=pm,
                                      law_options=opts)
        clair = {}
        for case in cases:
            for law in laws:
                if law == "clairvoyant":
                    if case.lam not in clair:
                        clair[case.lam] = prepare_case(
                            res, "baseline", "nominal", t_final, dt, plant_file=pf, pm=pm,
                            design=true_design(res, case.lam))
                    base = clair[case.lam]
                else:
                    base = fixed[law]
                plant = case_plant_of(res, pm, case)
                prep = dataclasses.replace(base, plant=plant,
                                           inputs=run_inputs(base.scenario, plant, base.law))
                r = prep.run(backend, build_dir)
                runs.append({"case": case.label, "lambda_star": case.lam, "drift": case.drift,
                             "law": law, **_metrics(r, limited)})
                if keep_results:
                    results[(case.label, law)] = r
    out = to_jsonable({"options": {"t_final": t_final, "dt": dt, "backend": backend,
                                   "gamma_rule": GAMMA_RULE, "thesis_gamma": THESIS_GAMMA,
                                   "theta_T": THETA_T, "tip_ft": 10.0,
                                   "actuator_limits": limited,
                                   "n_panels": res.model.params.n_panels,
                                   "full_order": res.model.n_x,
                                   "design_order": res.design.plant.n},
                       "runs": runs})
    if keep_results:
        out["results"] = results
    return out


def study_table(study: dict) -> str:
    """Markdown table of :func:`adaptation_study`'s runs (one row per case, law): kept (stayed
    in the envelope), the simulator's success, rms roll error, largest sideslip and tail
    deflection, the fraction of the run the tail sat at its limit, and the adaptive
    parameters' movement ``max |theta(t) - theta(0)|`` with the range of ``theta(t) -
    theta(0)`` over all entries and times."""
    head = ("| case | law | kept | success | rms roll err (deg) | max abs beta (deg) | "
            "max abs tail (deg) | tail at limit | parameter movement | parameter range |\n"
            "|---|---|---|---|---|---|---|---|---|---|\n")
    rows = []
    for r in study["runs"]:
        mv, rg, sat = r["parameter_movement"], r.get("parameter_range"), r.get(
            "tail_saturated_fraction")
        kept = "yes" if r["kept"] else f"**no** ({r['t_end']:.1f} s)"
        rows.append(f"| {r['case']} | {r['law']} | {kept} | {'yes' if r['success'] else 'no'} | "
                    f"{r['rms_roll_error_deg']:.3g} | {r['max_abs_beta_deg']:.3g} | "
                    f"{r['max_abs_de_diff_deg']:.3g} | "
                    f"{'-' if sat is None else f'{100 * sat:.0f} %'} | "
                    f"{'-' if mv is None else f'{mv:.3g}'} | "
                    f"{'-' if rg is None or None in rg else f'[{rg[0]:.3g}, {rg[1]:.3g}]'} |")
    return head + "\n".join(rows) + "\n"


def plot_study(study: dict, out: Path) -> list[Path]:
    """``adaptation_roll.png`` (roll angle against the command per case and law) and
    ``adaptation_parameters.png`` (``|theta(t) - theta(0)|_inf`` of the adaptive laws), from
    a study run with ``keep_results``."""
    res = study["results"]
    labels = list(dict.fromkeys(c for c, _ in res))
    laws = list(dict.fromkeys(k for _, k in res))
    n = len(labels)
    cols = 4
    rows = -(-n // cols)
    files = []
    for name, what in (("adaptation_roll.png", "roll"), ("adaptation_parameters.png", "par")):
        fig, axs = plt.subplots(rows, cols, figsize=(4 * cols, 2.6 * rows), squeeze=False,
                                sharex=True)
        for i, lab in enumerate(labels):
            ax = axs[i // cols][i % cols]
            for j, law in enumerate(laws):
                r = res.get((lab, law))
                if r is None or (what == "par" and r.params.size == 0):
                    continue
                if what == "roll":
                    ax.plot(r.t, np.degrees(r.z[:, 0]), lw=1, color=f"C{j}", label=law)
                else:
                    ax.semilogy(r.t, np.maximum(np.abs(r.params - r.params[0]).max(axis=1),
                                                1e-12), lw=1, color=f"C{j}", label=law)
            if what == "roll":
                r0 = next(iter(res.values()))
                ax.plot(r0.t, np.degrees(r0.z_cmd[:, 0]), "k--", lw=0.8, label="command")
                ax.set_ylim(-4, 4)
            ax.set_title(f"Lambda* = {lab}", fontsize=9)
        for k in range(n, rows * cols):
            axs[k // cols][k % cols].axis("off")
        axs[0][0].legend(fontsize=7, loc="best")
        fig.supxlabel("t (s)")
        fig.supylabel("roll angle (deg)" if what == "roll" else
                      "max |theta(t) - theta(0)|")
        fig.tight_layout()
        p = Path(out) / name
        fig.savefig(p, dpi=90)
        plt.close(fig)
        files.append(p)
    return files


def main(argv: list[str] | None = None) -> int:
    """``python -m vfa.sim.flex.adaptation --panels N --out DIR [--t-final T] [--backend B]
    [--laws L1,L2] [--cases C1,C2] [--no-limits]``: the workflow up to the design, then
    :func:`adaptation_study`; writes ``adaptation.json``, ``adaptation.md`` and the figures of
    :func:`plot_study` in ``DIR``."""
    from .workflow import WorkflowConfig, run_workflow

    ap = argparse.ArgumentParser(prog="python -m vfa.sim.flex.adaptation")
    ap.add_argument("--panels", type=int, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--t-final", type=float, default=80.0)
    ap.add_argument("--backend", choices=("python", "compiled"), default="python")
    ap.add_argument("--laws", default=",".join(LAWS),
                    help=f"comma-separated subset of {','.join(LAWS)} (default: all)")
    ap.add_argument("--cases", default=None,
                    help="comma-separated case labels, e.g. 0.45,0.4+drift (default: all)")
    ap.add_argument("--no-limits", action="store_true",
                    help="actuators without magnitude and rate limits (the diagnostic)")
    a = ap.parse_args(argv)
    laws = tuple(x.strip() for x in a.laws.split(",") if x.strip())
    unknown = sorted(set(laws) - set(LAWS))
    if unknown or not laws:
        print(f"vfa flex adaptation: error: --laws: unknown law(s) {unknown}; laws: "
              f"{', '.join(LAWS)}", file=sys.stderr)
        return 2
    by_label = {c.label: c for c in CASES}
    labels = [x.strip() for x in a.cases.split(",")] if a.cases else list(by_label)
    bad = [x for x in labels if x not in by_label]
    if bad or not labels:
        print(f"vfa flex adaptation: error: --cases: unknown case(s) {bad}; cases: "
              f"{', '.join(by_label)}", file=sys.stderr)
        return 2
    try:
        res = run_workflow(WorkflowConfig(n_panels=a.panels, closed_loop=False))
    except ValueError as exc:
        print(f"vfa flex adaptation: error: {exc}", file=sys.stderr)
        return 2
    study = adaptation_study(res, cases=tuple(by_label[x] for x in labels), laws=laws,
                             t_final=a.t_final, backend=a.backend,
                             keep_results=True, limited=not a.no_limits)
    write_study(study, a.out)
    print(json.dumps(study["options"]))
    return 0


def write_study(study: dict, out) -> list[Path]:
    """``adaptation.json``, ``adaptation.md`` and the figures (a study run with
    ``keep_results``) in ``out``. The JSON carries ``meta``: the study's options (its
    config), the code version and the content hash of the rest of the document."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = plot_study(study, out)
    body = {k: v for k, v in study.items() if k != "results"}
    doc = {"meta": {"config": body["options"], "code_version": code_version("vfa.sim.flex"),
                    "content_hash": content_hash(body)}, **body}
    files.append(write_json_atomic(out / "adaptation.json", doc))
    (out / "adaptation.md").write_text(study_table(body))
    return [*files, out / "adaptation.md"]


if __name__ == "__main__":
    raise SystemExit(main())
