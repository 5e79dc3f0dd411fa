"""The record of the relative-degree-one SPR/LTR design (Section 4.2.2, Steps 4.3-4.6).

:class:`RD1Design` holds the LQR gain (4.45), the squaring-up (4.15)/(4.46), the mixing
``S`` (4.47) / ``S_1`` (4.49), ``R^-1`` (4.21), ``L`` (4.20)/(4.48), ``L_rho``
(4.28)/(4.51), the certificate ``P`` (4.34)/(4.50) with ``P_I`` (4.24), ``H`` (4.23) and
``Q~`` (4.30), the certificates of ``L`` and ``L_rho`` and the baseline margins; it
round-trips through JSON (:meth:`RD1Design.to_dict`, :meth:`RD1Design.from_dict`).

Examples
--------
>>> from vfa.controller.design.spr import design_spr
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
>>> d = design_spr(thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10, eps=10,
...                shift=0.2, pshift=0.0, QI=80, rho=5, margins=False)
>>> RD1Design.from_dict(d.to_dict()).to_dict() == d.to_dict()
True
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from vfa.controller.analysis.margins import LoopMargins
from vfa.controller.design.certificates import SPRCertificate
from vfa.controller.design.lqr import LQRDesign
from vfa.controller.design.squaring_up import SquaredInputs, SquaringUp, squaring_up_from_dict
from vfa.controller.plants.plant import Plant, to_jsonable

__all__ = ["RD1Design"]

_ARRAYS = ("K", "S", "S1", "Cbar", "Rinv", "L", "L_rho", "P", "P_I", "H", "M", "N",
           "Q_tilde")


@dataclass(frozen=True, eq=False)
class RD1Design(SquaredInputs):
    """Relative-degree-one SPR/LTR design (Steps 4.3-4.6) with its certificates.

    Array attributes (thesis notation): ``K`` (4.45), ``S`` (4.47), ``S1`` (4.49),
    ``Cbar`` (4.17), ``Rinv`` (4.21), ``L`` (4.20)/(4.48), ``L_rho`` (4.28)/(4.51),
    ``P`` (4.34)/(4.50), ``P_I`` (4.24), ``H`` (4.23), ``M``, ``N`` (Cor. 3.2),
    ``Q_tilde`` (4.30); ``squaring`` holds ``B_s1`` / ``Bbar`` (4.15)/(4.46).

    Certificates: ``spr`` (nominal, with ``L_rho``), ``spr_L`` (nominal, with ``L``),
    ``spr_uncertain`` (``A + B Lambda* Theta*^T`` with ``L_rho`` when the plant carries
    the true uncertainty, else None).
    """

    plant: Plant
    lqr: LQRDesign
    squaring: SquaringUp
    K: np.ndarray
    S: np.ndarray
    S1: np.ndarray
    Cbar: np.ndarray
    Rinv: np.ndarray
    L: np.ndarray
    L_rho: np.ndarray
    P: np.ndarray
    P_I: np.ndarray
    H: np.ndarray
    M: np.ndarray
    N: np.ndarray
    Q_tilde: np.ndarray
    params: dict = field(default_factory=dict)
    bounds: dict = field(default_factory=dict)
    spr: SPRCertificate | None = None
    spr_L: SPRCertificate | None = None
    spr_uncertain: SPRCertificate | None = None
    margins: Any = None
    notes: tuple[str, ...] = ()
    kind: str = "rd1"

    @property
    def Bbar(self) -> np.ndarray:
        """``[B, B_s1]`` (4.15)."""
        return self.squaring.Bbar

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict with keys ``kind, plant, K, S, S1, Rinv, L, L_rho, P, Bbar1,
        B_s1, spr, spr_L, spr_uncertain, margins, classical_margins, params, bounds,
        squaring, lqr, notes`` (+ ``Cbar, P_I, H, M, N, Q_tilde``)."""
        out: dict[str, Any] = {"kind": self.kind, "plant": self.plant.to_dict()}
        for k in _ARRAYS:
            out[k] = getattr(self, k)
        out["Bbar1"] = self.Bbar1
        out["B_s1"] = self.B_s1
        out["squaring"] = self.squaring.to_dict()
        out["lqr"] = self.lqr.to_dict()
        out["lqr"].pop("plant", None)
        out["params"] = dict(self.params)
        out["bounds"] = dict(self.bounds)
        for k in ("spr", "spr_L", "spr_uncertain"):
            c = getattr(self, k)
            out[k] = None if c is None else c.to_dict()
        if self.margins is not None:
            out.update(self.margins.to_summary())
        out["notes"] = list(self.notes)
        return to_jsonable(out)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RD1Design:
        """Inverse of :meth:`to_dict`."""
        plant = Plant.from_dict(d["plant"])
        lq = dict(d["lqr"])
        lq["plant"] = d["plant"]
        arrays = {k: np.array(d[k], dtype=float) for k in _ARRAYS}
        certs = {k: (None if d.get(k) is None else SPRCertificate.from_dict(d[k]))
                 for k in ("spr", "spr_L", "spr_uncertain")}
        return cls(
            plant=plant, lqr=LQRDesign.from_dict(lq),
            squaring=squaring_up_from_dict(d["squaring"], plant.B), **arrays,
            params=dict(d.get("params", {})), bounds=dict(d.get("bounds", {})), **certs,
            margins=LoopMargins.from_summary(d) if "margins" in d else None,
            notes=tuple(d.get("notes", ())), kind=d.get("kind", "rd1"),
        )
