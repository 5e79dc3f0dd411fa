"""Frequency-domain analysis of one design record (Figs. 4-2, 4-3, 4-4, 4-8, 4-9).

For a record of ``vfa design`` (``lqr``, ``rd1``, ``obltr``, ``rd2``, ``rd3``, ``rd``) on its
design plant ``(A, B, C)``:

* **baseline** - the observer-based controller (4.7)-(4.8) with the record's observer gain
  (:func:`observer_gain`: ``L_rho`` for rd1 (4.28), ``L_v`` for obltr (4.37), ``L`` for
  rd2/rd3/rd), as a :class:`~vfa.controller.analysis.closed_loop.ControllerSS`;
* **lqr** - the state feedback ``u = -K x`` it recovers (the loop ``L_u^*`` of (C.47));
* **loop gain at the input** ``L_u(j omega)`` of both (Fig. 4-4, Nyquist for ``m = 1``) and
  the recovery error ``sigma_max(L_u - L_u^*) / sigma_max(L_u^*)`` (Lemma 4.6);
* **return difference** ``sigma_min(I + L_u)``, ``sigma_min(I + L_u^-1)`` and the
  Lavretsky-Wise margins of :func:`~vfa.controller.analysis.margins.input_loop_margins`
  (hand-written: python-control's ``disk_margins`` gives the same numbers for SISO loops, a
  structured multi-loop margin for MIMO ones, which is not the thesis' quantity);
* **gang of six** of both loops (Fig. 4-9, :mod:`~vfa.controller.analysis.gang_of_six`; the LQR
  measures the whole state, so its output-side maps are ``n x n``), plus ``So_int``, the
  block of ``S_o`` on the integral errors ``w_z`` (the last ``d`` outputs, (4.4)) that
  Fig. 4-9 shows ("only the integral loops"; left out when the plant file names no ``Bz``,
  e.g. (4.43) written as ``A, B, C`` with ``w_z`` already inside ``A``);
* **SPR phase** of the error model ``{A - L C, B, S_1 C}`` (Fig. 4-2; ``m = 1``: the phase,
  which must stay within +-90 deg; ``m > 1``: ``lambda_min(G + G^H)``, which must stay > 0),
  also with ``A + B Lambda* Theta*^T`` when the plant carries its true uncertainty
  (Fig. 4-3, with ``L`` and ``L_rho`` for rd1);
* **poles and transmission zeros** of that error model (Fig. 4-8), python-control's
  ``poles()`` / ``zeros()``.

Examples
--------
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_44
>>> from vfa.controller.design.designs import design_rd1
>>> d = design_rd1(thesis_plant_4_44(), Q=[1, 1, .01, .01, .01], R=10, eps=10, shift=0.2,
...                pshift=0.0, QI=80, rho=5)
>>> a = analyze_design(d)
>>> [round(v, 1) for v in a.margins.gm_db], round(a.margins.pm_deg, 1)
([-44.7, 42.2], 59.5)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import control as ct
import numpy as np
from vfa.controller.analysis.closed_loop import (
    ControllerSS,
    observer_controller,
    state_feedback_controller,
)
from vfa.controller.analysis.gang_of_six import SigmaResponse, gang_of_six_response
from vfa.controller.analysis.loop_gain import LoopGain, default_omega, lqr_loop, observer_loop
from vfa.controller.analysis.margins import LoopMargins, input_loop_margins
from vfa.controller.design.observer_gain import observer_gain
from vfa.controller.plants.plant import Plant, to_jsonable
from vfa.controller.plants.statespace import default_names

__all__ = ["observer_gain", "record_kind", "baseline_controller", "SPRCurve", "PoleZeroMap",
           "DesignAnalysis", "error_models", "spr_curve", "pole_zero_map", "analyze_design"]


def record_kind(record: Any) -> str:
    """The design kind of a record (``kind`` of D1 records, ``name`` of ``RdDesign``)."""
    return str(getattr(record, "kind", None) or getattr(record, "name", "design"))


def baseline_controller(record: Any) -> ControllerSS | None:
    """The baseline (4.7)-(4.8) of ``record`` (None for an LQR record)."""
    og = observer_gain(record)
    if og is None:
        return None
    P = record.plant
    return observer_controller(P.A, P.B, P.C, record.K, og[0])


@dataclass(frozen=True, eq=False)
class SPRCurve:
    """Frequency check of one error model ``G = S_1 C (sI - A_e + L C)^-1 B``.

    Attributes
    ----------
    label : str
        E.g. ``"rd1: L_rho, nominal"``, ``"rd1: L, uncertain"`` (``A + B Lambda* Theta*^T``).
    omega : ndarray
    magnitude : ndarray
        ``sigma_max(G(j omega))`` (``|G|`` for ``m = 1``).
    phase_deg : ndarray or None
        Phase of ``G(j omega)`` (``m = 1``), unwrapped.
    min_eig : ndarray
        ``lambda_min(G + G^H)`` per frequency.
    """

    label: str
    omega: np.ndarray
    magnitude: np.ndarray
    phase_deg: np.ndarray | None
    min_eig: np.ndarray

    @property
    def passes(self) -> bool:
        """The necessary SPR condition holds on the grid (``G + G^H > 0``)."""
        return bool(np.min(self.min_eig) > 0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        out = {"label": self.label, "omega": self.omega, "magnitude": self.magnitude,
               "min_eig": self.min_eig, "passes": self.passes, "phase_deg": self.phase_deg}
        if self.phase_deg is not None:
            out["max_abs_phase_deg"] = float(np.max(np.abs(self.phase_deg)))
        return to_jsonable(out)


@dataclass(frozen=True, eq=False)
class PoleZeroMap:
    """Poles and transmission zeros of an error model (Fig. 4-8)."""

    label: str
    poles: np.ndarray
    zeros: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready ``{label, poles: [[re, im]...], zeros: [...]}``."""
        return {"label": self.label,
                "poles": [[float(z.real), float(z.imag)] for z in self.poles],
                "zeros": [[float(z.real), float(z.imag)] for z in self.zeros]}


def _spr_inputs(record: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(B_1, S_1)``: the control path of the squared-up input and the first ``m`` rows
    of the mixing matrix (rd1 (4.49), obltr ``W_1`` (4.53), rd2/rd3 ``S_2``/``S_3``)."""
    P = record.plant
    m = P.m
    Bbar1 = getattr(record, "Bbar1", None)
    B1 = P.B if Bbar1 is None else np.asarray(Bbar1, dtype=float)[:, :m]
    S1 = getattr(record, "S1", None)
    if S1 is None:
        S1 = getattr(record, "S_m", None)
    if S1 is None:
        S1 = np.asarray(record.S, dtype=float)[:m]
    return B1, np.asarray(S1, dtype=float)


def error_models(record: Any, names: str = "") -> dict[str, ct.StateSpace]:
    """The SPR error models ``{A_e - L C, B_1, S_1 C}`` of ``record`` as python-control
    systems: nominal ``A_e = A`` and, when the plant carries ``Theta*``/``Lambda*``,
    ``A_e = A + B Lambda* Theta*^T`` (4.44); rd1 records give both ``L`` and ``L_rho``.
    ``names`` prefixes the labels (e.g. the design kind). Empty for an LQR record."""
    P: Plant = record.plant
    og = observer_gain(record)
    if og is None:
        return {}
    B1, S1 = _spr_inputs(record)
    gains = [(og[1], og[0])]
    if getattr(record, "L_rho", None) is not None:
        gains.insert(0, ("L", np.asarray(record.L, dtype=float)))
    plants = [("nominal", P.A)]
    if P.has_uncertainty:
        plants.append(("uncertain", P.uncertain_A()))
    out = {}
    for pl, Ae in plants:
        for gl, L in gains:
            label = f"{names + ': ' if names else ''}{gl}, {pl}"
            out[label] = ct.ss(Ae - L @ P.C, B1, S1 @ P.C, np.zeros((S1.shape[0], B1.shape[1])),
                               name=label)
    return out


def spr_curve(label: str, sys: ct.StateSpace, omega: np.ndarray) -> SPRCurve:
    """:class:`SPRCurve` of ``sys`` on ``omega`` (python-control frequency response)."""
    G = np.moveaxis(np.asarray(ct.frequency_response(sys, omega, squeeze=False).frdata), -1, 0)
    min_eig = np.linalg.eigvalsh(G + np.conj(np.swapaxes(G, 1, 2)))[:, 0]
    phase = np.degrees(np.unwrap(np.angle(G[:, 0, 0]))) if G.shape[1:] == (1, 1) else None
    if phase is not None and phase.size:  # start on the principal branch
        phase = phase - 360.0 * np.round((phase[0] - np.degrees(np.angle(G[0, 0, 0]))) / 360.0)
    mag = np.linalg.svd(G, compute_uv=False)[:, 0]
    return SPRCurve(label, np.asarray(omega, dtype=float), mag, phase, min_eig)


def pole_zero_map(label: str, sys: ct.StateSpace) -> PoleZeroMap:
    """Poles and transmission zeros of ``sys`` (python-control; slycot AB08ND)."""
    return PoleZeroMap(label, np.asarray(sys.poles()), np.asarray(sys.zeros()))


@dataclass(frozen=True, eq=False)
class DesignAnalysis:
    """Everything :func:`analyze_design` computes (module docstring).

    Attributes
    ----------
    kind : str
        Design kind of the record.
    omega : ndarray
        The frequency grid (rad/s).
    u_names, y_names : tuple of str
    margins, lqr_margins : LoopMargins
        Return-difference (and classical) margins of the baseline / LQR input loop
        (``margins`` is the LQR's for an LQR record).
    loop_gain : dict
        Label -> ``L_u(j omega)``, ``(N, m, m)`` complex (``"LQR"`` and the baselines).
    return_difference : dict
        Label -> ``(sigma_min(I + L_u), sigma_min(I + L_u^-1))``.
    ltr_error : dict
        Baseline label -> ``sigma_max(L_u - L_u*) / sigma_max(L_u*)``.
    gang : dict
        ``"baseline"`` / ``"lqr"`` -> ``{transfer: SigmaResponse}``.
    spr : list of SPRCurve
    pole_zero : list of PoleZeroMap
    """

    kind: str
    omega: np.ndarray
    u_names: tuple[str, ...]
    y_names: tuple[str, ...]
    margins: LoopMargins
    lqr_margins: LoopMargins
    loop_gain: dict[str, np.ndarray]
    return_difference: dict[str, tuple[np.ndarray, np.ndarray]]
    ltr_error: dict[str, np.ndarray]
    gang: dict[str, dict[str, SigmaResponse]]
    spr: list[SPRCurve] = field(default_factory=list)
    pole_zero: list[PoleZeroMap] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready ``analysis.json`` payload: ``margins`` (baseline at the plant input),
        ``gang_of_six`` (baseline), ``lqr`` (its margins and gang of six), ``loop_gain``,
        ``return_difference``, ``ltr_error``, ``spr``, ``pole_zero``."""
        def gang(g):
            return {k: r.to_dict() for k, r in g.items()}

        main = "baseline" if "baseline" in self.gang else "lqr"
        return to_jsonable({
            "kind": self.kind, "u_names": list(self.u_names), "y_names": list(self.y_names),
            "omega": self.omega, **self.margins.to_summary(),
            "gang_of_six": gang(self.gang[main]),
            "lqr": {**self.lqr_margins.to_summary(), "gang_of_six": gang(self.gang["lqr"])},
            "loop_gain": {k: {"re": v.real.reshape(len(self.omega), -1),
                              "im": v.imag.reshape(len(self.omega), -1)}
                          for k, v in self.loop_gain.items()},
            "return_difference": {k: {"sigma_min_I_plus_L": a, "sigma_min_I_plus_Linv": b}
                                  for k, (a, b) in self.return_difference.items()},
            "ltr_error": self.ltr_error,
            "spr": [c.to_dict() for c in self.spr],
            "pole_zero": [z.to_dict() for z in self.pole_zero],
        })


def _return_difference(Lw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m = Lw.shape[1]
    rs = np.linalg.svd(np.eye(m) + Lw, compute_uv=False)[:, -1]
    rt = np.full(len(Lw), np.inf)
    ok = np.abs(np.linalg.det(Lw)) > 1e-300
    rt[ok] = np.linalg.svd(np.eye(m) + np.linalg.inv(Lw[ok]), compute_uv=False)[:, -1]
    return rs, rt


def _loops(record: Any, compare: tuple[Any, ...]) -> dict[str, LoopGain]:
    P = record.plant
    loops = {"LQR": lqr_loop(P.A, P.B, record.K)}
    for rec in (record, *compare):
        og = observer_gain(rec)
        if og is not None:
            loops[f"{record_kind(rec)} ({og[1]})"] = observer_loop(P.A, P.B, P.C, rec.K, og[0])
    return loops


def _check_compare(record: Any, compare: tuple[Any, ...]) -> None:
    for rec in compare:
        a, b = record.plant, rec.plant
        if a.A.shape != b.A.shape or not (np.allclose(a.A, b.A) and np.allclose(a.B, b.B)
                                          and np.allclose(a.C, b.C)):
            raise ValueError(f"design {record_kind(rec)} to compare was made for another "
                             f"plant (A, B, C differ from the {record_kind(record)} design's)")


def analyze_design(record: Any, compare: tuple[Any, ...] = (),
                   omega: np.ndarray | None = None) -> DesignAnalysis:
    """Analyse ``record`` (module docstring); ``compare`` adds the baseline loops of other
    designs of the same plant (e.g. the OBLTR of Figs. 4-2, 4-4) to the loop-gain and SPR
    results.

    Raises
    ------
    ValueError
        A ``compare`` record was designed for another plant.
    """
    compare = tuple(compare)
    _check_compare(record, compare)
    P: Plant = record.plant
    loops = _loops(record, compare)
    main = list(loops)[1] if len(loops) > 1 and observer_gain(record) else "LQR"
    w = default_omega(loops[main]) if omega is None else np.asarray(omega, dtype=float)
    Lw = {k: lp.freqresp(w) for k, lp in loops.items()}
    ref = np.linalg.svd(Lw["LQR"], compute_uv=False)[:, 0]
    ltr = {k: np.linalg.svd(v - Lw["LQR"], compute_uv=False)[:, 0] / ref
           for k, v in Lw.items() if k != "LQR"}
    # w_z: the last d states and outputs (4.4); a plant file with A, B, C only names none
    d = 0 if P.Bz is None else P.Bz.shape[1]
    gang = {"lqr": gang_of_six_response(P.A, P.B, np.eye(P.n),
                                        state_feedback_controller(record.K), w,
                                        blocks={"So_int": range(P.n - d, P.n)} if d else None)}
    base = baseline_controller(record)
    if base is not None:
        gang["baseline"] = gang_of_six_response(P.A, P.B, P.C, base, w,
                                                blocks={"So_int": range(P.p - d, P.p)}
                                                if d else None)
    spr, pz = [], []
    for rec in (record, *compare):
        models = error_models(rec, record_kind(rec))
        spr += [spr_curve(label, sys, w) for label, sys in models.items()]
        own = f"{record_kind(rec)}: {observer_gain(rec)[1]}, nominal" if models else ""
        if own in models:  # Fig. 4-8: the baseline's own observer on the design plant
            pz.append(pole_zero_map(own, models[own]))
    lqr_mg = input_loop_margins(loops["LQR"])
    return DesignAnalysis(
        kind=record_kind(record), omega=w, u_names=tuple(default_names(P.input_names, P.m, "u")),
        y_names=tuple(default_names(P.output_names, P.p, "y")),
        margins=lqr_mg if main == "LQR" else input_loop_margins(loops[main]),
        lqr_margins=lqr_mg, loop_gain=Lw,
        return_difference={k: _return_difference(v) for k, v in Lw.items()},
        ltr_error=ltr, gang=gang, spr=spr, pole_zero=pz)
