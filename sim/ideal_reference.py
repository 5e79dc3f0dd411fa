"""The second reference of issue 25: an adaptive law at its *ideal* parameters, adaptation
off - where the law's matching conditions hold on the run's true plant.

rd1 ((4.6)-(4.11)) on a plant of the class (4.44): with ``Theta = Theta*`` (the rows of the
regressor's plant states) and ``Lambda = Lambda*^{-1}`` the control ``u = Lambda^T u_bl -
Theta^T x_mp`` makes the surfaces see ``Lambda* (u + Theta*^T x_p) = u_bl`` once the
observer has converged: the law flies the baseline on the nominal plant. The conditions
:func:`rd1_ideal` checks, in order, naming the first that fails:

1. rd1's structural assumption (:func:`vfa.sim.law_assumptions.failed_assumption`: no
   actuator dynamics beyond the 0.2 s lag rule);
2. Assumption 4.5: ``Lambda*`` diagonal with positive entries;
3. Theta* acts on plant states the regressor ``x_mp`` carries (the design plant's first
   ``n_p`` states);
4. the SPR condition of the *true* error model: the design's KYP certificate
   ``{A + B Lambda* Theta*^T - L_rho C, Bbar, S C}`` with its ``P`` (Lemma 4.1,
   :func:`vfa.controller.certificates.check_spr`).

The ideal parameters of rd2 / rd3 (``Omega*``, ``Phi*`` of (5.12), (6.68)-(6.72)) are not
derived here: :func:`ideal_parameters` says so for them instead of guessing.

Examples
--------
>>> from vfa.sim.scenario import load_scenario
>>> from vfa.sim.controllers import build_design
>>> sc = load_scenario("fig4-5b")
>>> r = rd1_ideal(sc, build_design(sc, "rd1"))
>>> r["failed"] is None, r["initial"]["Lambda0"]
(True, [[10.0]])
"""

from __future__ import annotations

from typing import Any

import numpy as np
from vfa.controller.certificates import check_spr

from .clairvoyant import true_lambda_theta
from .law_assumptions import failed_assumption
from .scenario import Scenario

__all__ = ["ideal_parameters", "rd1_ideal"]


def rd1_ideal(sc: Scenario, design: Any) -> dict[str, Any]:
    """``{"failed": condition or None, "initial": {"Theta0", "Lambda0"} or None,
    "spr_true": certificate summary or None}`` of rd1 (fixed-gain design record) on
    ``sc`` (module docstring)."""
    out: dict[str, Any] = {"failed": None, "initial": None, "spr_true": None}
    why = failed_assumption(sc, "rd1")
    if why is not None:
        return {**out, "failed": f"matching: {why}"}
    P = design.plant
    n_p = P.n - (P.Bz.shape[1] if P.Bz is not None else 0)
    names = tuple(P.state_names or [f"x{i}" for i in range(P.n)])
    try:
        lam, th = true_lambda_theta(sc, P.m, names[:n_p])
    except ValueError as exc:
        return {**out, "failed": f"matching: {exc}"}
    if np.any(lam - np.diag(np.diag(lam))) or np.any(np.diag(lam) <= 0):
        return {**out, "failed": f"Assumption 4.5: Lambda* = {lam.tolist()} is not diagonal "
                                 "positive"}
    theta = np.zeros((P.n, P.m))
    theta[:n_p] = th.T
    cert = check_spr(P.A, design.L_rho, P.C, design.squaring.Bbar, design.S, design.P, B=P.B,
                     Theta=theta, Lambda=lam)
    out["spr_true"] = {"certified": bool(cert.certified), "reason": cert.reason,
                       "lyap_max_eig": float(cert.lyap_max_eig)}
    if not cert.certified:
        return {**out, "failed": f"SPR of the true error model (Lemma 4.1): {cert.reason}"}
    out["initial"] = {"Theta0": th.T.tolist(), "Lambda0": np.linalg.inv(lam).tolist()}
    return out


def ideal_parameters(sc: Scenario, kind: str, design: Any) -> dict[str, Any]:
    """:func:`rd1_ideal` for rd1; for the other laws ``failed`` says that their ideal
    parameters are not derived."""
    if kind == "rd1":
        why = failed_assumption(sc, "rd1")
        if why is not None:
            return {"failed": f"matching: {why}", "initial": None, "spr_true": None}
        if not hasattr(design, "L_rho"):
            return {"failed": "rd1 ideal parameters need a fixed-gain rd1 design record "
                              "(not a gain schedule)", "initial": None, "spr_true": None}
        return rd1_ideal(sc, design)
    return {"failed": f"ideal parameters of {kind} are not derived (only rd1's (4.44))",
            "initial": None, "spr_true": None}
