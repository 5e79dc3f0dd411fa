"""The record of a relative-degree-``r`` design (Steps 5.3-5.5 / 6.3-6.5 / chapter 7).

:class:`RdDesign` holds the LQR gain (5.6)/(6.51), the input paths (7.2), the squaring-up
(Lemma 5.1 / 6.10), the SPR pair (5.13)-(5.15) / (6.53)-(6.55) with its certificate and how
epsilon was chosen; it round-trips through JSON (:meth:`RdDesign.to_dict`,
:meth:`RdDesign.from_dict`).

Examples
--------
>>> from vfa.controller.design.rd_general import design_rd
>>> from vfa.controller.plants.vfa_plant import corrected_5_31
>>> d = design_rd(corrected_5_31(), 2)
>>> RdDesign.from_dict(d.to_dict()).to_dict() == d.to_dict()
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from vfa.controller.design.assumptions import AssumptionCheck, AssumptionReport
from vfa.controller.design.certificates import SPRCertificate
from vfa.controller.design.squaring_up import SquaringUp, squaring_up_from_dict
from vfa.controller.plants.plant import Plant, to_jsonable

__all__ = ["RdDesign"]


@dataclass(frozen=True, eq=False)
class RdDesign:
    """Relative-degree-``r`` design (Steps 5.3-5.5 / 6.3-6.5 / chapter 7).

    Attributes (thesis notation)
    ----------------------------
    r, coeffs : int, ndarray
        Relative degree and filter coefficients ``a_{r-1}^{r-1..0}``.
    K : ndarray (m, n)
        LQR gain, ``u_bl = -K x_m`` (5.6)/(6.51) (the thesis writes ``K^T``).
    B_paths : tuple of ndarray
        :math:`(B_r^1, ..., B_r^r)` (7.2).
    B_s1, Bbar1 : ndarray
        Pseudo-inputs and :math:`\\bar B^1 = [B_r^1, B_{s1}]`.
    S, S_m, Cbar, Rinv, L, P : ndarray
        (5.13)-(5.15); ``S_m`` = first ``m`` rows of ``S`` (``S_2`` of (5.25), ``S_3`` of
        (6.88)); ``P`` the certificate.
    eps, eps_rule, eps_bound, eps_min_certified, eps_margin : float/str
        The epsilon used, the rule (``given``, ``bound``, ``certificate-search``), the
        thesis bound (``inf`` if unusable/none), the smallest certifiable eps.
    spr : SPRCertificate
        D1's check of {A - LC, Bbar1, SC} with ``P``.
    zeros : ndarray
        Transmission zeros of {A, [B_r, B_s1], C}.
    extras : dict
        rd-specific items (bounds, filters, tuner); see rd2 / rd3.
    """

    name: str
    r: int
    plant: Plant
    coeffs: np.ndarray
    K: np.ndarray
    B_paths: tuple[np.ndarray, ...]
    squaring: SquaringUp | None
    B_s1: np.ndarray
    Bbar1: np.ndarray
    S: np.ndarray
    Cbar: np.ndarray
    Rinv: np.ndarray
    L: np.ndarray
    P: np.ndarray
    W: np.ndarray
    M: np.ndarray
    N: np.ndarray
    eps: float
    eps_rule: str
    eps_bound: float
    eps_min_certified: float
    eps_margin: float
    shift: float
    QI: float | None
    p_method: str
    spr: SPRCertificate
    zeros: np.ndarray
    assumptions: AssumptionReport
    params: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)

    @property
    def S_m(self) -> np.ndarray:
        """First ``m`` rows of ``S`` (the adaptation's output mixing)."""
        return self.S[: self.plant.m]

    @property
    def n(self) -> int:
        """Number of plant states."""
        return self.plant.n

    def with_extras(self, **extras: Any) -> RdDesign:
        """Copy with ``extras`` updated."""
        return replace(self, extras={**self.extras, **extras})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready OUT.json dict: ``K, S, S_m, Rinv, L, P, Bbar1, B_s1, plant, spr,
        B_paths, coeffs, eps, ...`` plus ``extras``."""
        out = {
            "kind": self.name,
            "r": self.r,
            "plant": self.plant.to_dict(),
            "coeffs": self.coeffs,
            "K": self.K,
            "B_paths": list(self.B_paths),
            "B_s1": self.B_s1,
            "Bbar1": self.Bbar1,
            "S": self.S,
            "S_m": self.S_m,
            "Cbar": self.Cbar,
            "Rinv": self.Rinv,
            "L": self.L,
            "P": self.P,
            "W": self.W,
            "M": self.M,
            "N": self.N,
            "eps": self.eps,
            "eps_rule": self.eps_rule,
            "eps_bound": self.eps_bound,
            "eps_min_certified": self.eps_min_certified,
            "eps_margin": self.eps_margin,
            "shift": self.shift,
            "QI": self.QI,
            "p_method": self.p_method,
            "spr": self.spr.to_dict(),
            "zeros": [[z.real, z.imag] for z in self.zeros],
            "squaring": None if self.squaring is None else self.squaring.to_dict(),
            "assumptions": self.assumptions.to_dict(),
            "params": self.params,
            "observer_eigs": [[z.real, z.imag] for z in
                              np.linalg.eigvals(self.plant.A - self.L @ self.plant.C)],
        }
        out.update(self.extras)
        out["extras_keys"] = sorted(self.extras)
        return to_jsonable(out)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RdDesign:
        """Inverse of :meth:`to_dict` (``extras`` come back as JSON values)."""
        plant = Plant.from_dict(d["plant"])
        arr = {k: np.array(d[k], dtype=float) for k in
               ("coeffs", "K", "B_s1", "Bbar1", "S", "Cbar", "Rinv", "L", "P", "W", "M", "N")}
        n = plant.n
        arr["B_s1"] = arr["B_s1"].reshape(n, -1)
        paths = tuple(np.array(b, dtype=float) for b in d["B_paths"])
        sq = None if d.get("squaring") is None else squaring_up_from_dict(d["squaring"], paths[0])
        rep = AssumptionReport(tuple(AssumptionCheck(**c) for c in d["assumptions"]["checks"]))

        def f(x: Any) -> float:
            return math.inf if x is None else float(x)

        return cls(
            name=d["kind"], r=int(d["r"]), plant=plant, B_paths=paths, squaring=sq,
            eps=float(d["eps"]), eps_rule=str(d["eps_rule"]), eps_bound=f(d["eps_bound"]),
            eps_min_certified=f(d["eps_min_certified"]), eps_margin=float(d["eps_margin"]),
            shift=float(d["shift"]), QI=None if d.get("QI") is None else float(d["QI"]),
            p_method=str(d["p_method"]), spr=SPRCertificate.from_dict(d["spr"]),
            zeros=np.array([complex(a, b) for a, b in d["zeros"]], dtype=complex),
            assumptions=rep, params=dict(d.get("params", {})),
            extras={k: d[k] for k in d.get("extras_keys", [])}, **arr,
        )
