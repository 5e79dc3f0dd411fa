"""The second reference of issue 25: an adaptive law at its *ideal* parameters, adaptation
off - where the law's matching conditions hold on the run's true plant.

rd1 ((4.6)-(4.11)) on a plant of the class (4.44): with ``Theta = Theta*`` (the rows of the
regressor's plant states) and ``Lambda = Lambda*^{-1}`` the control ``u = Lambda^T u_bl -
Theta^T x_mp`` makes the surfaces see ``Lambda* (u + Theta*^T x_p) = u_bl`` once the
observer has converged: the law flies the baseline on the nominal plant. The conditions
:func:`rd1_ideal` checks, in order, naming the first that fails:

1. rd1's structural assumption (:func:`vfa.sim.analysis.law_assumptions.failed_assumption`: no
   actuator dynamics beyond the 0.2 s lag rule);
2. Assumption 4.5: ``Lambda*`` diagonal with positive entries;
3. Theta* acts on plant states the regressor ``x_mp`` carries (the design plant's first
   ``n_p`` states);
4. the SPR condition of the *true* error model: the design's KYP certificate
   ``{A + B Lambda* Theta*^T - L_rho C, Bbar, S C}`` with its ``P`` (Lemma 4.1,
   :func:`vfa.controller.design.certificates.check_spr`).

rd2 ((5.5)-(5.11), (5.25)) and rd3 ((6.50)-(6.66)): their ideal parameters
``Omega*^T = [Lambda*^-1, Psi-bar*^T]`` (5.8) / (6.79) and ``psi_2^1*`` (Lemma 5.2), ``Phi*^T =
[psi_3^1*^T, psi_3^2*^T, Lambda*]`` (6.79) are known in closed form where the true plant, as
the law's design procedure sees it (:mod:`vfa.sim.loop.clairvoyant`), *is* its design plant: then
``Lambda* = I``, the ``Psi*`` vanish, ``B^1* = B^1`` so the ``psi*`` vanish, and the ideal
values are the laws' nominal initial values ``Omega* = [I; 0]``, ``psi* = 0``, ``Phi* = [0; 0;
I]`` (:func:`nominal_ideal`). With adaptation off the law then flies the baseline: the filtered
``u_bl`` comes back through ``pi(s)`` exactly, so the run equals the baseline's to round-off
(``tests/sim/test_sim_ideal_reference.py``). Where the true plant differs (true actuators,
``Lambda*``, ``Theta*``, sensor lag), :func:`nominal_ideal` names what differs and that the
parametrizations of (5.22) / (6.79) for it are not derived here (nothing is guessed); the
relative-degree (matching) assumption is checked first.

Examples
--------
>>> from vfa.sim.scenarios.scenario import load_scenario
>>> from vfa.sim.loop.controllers import build_design
>>> sc = load_scenario("fig4-5b")
>>> r = rd1_ideal(sc, build_design(sc, "rd1"))
>>> r["failed"] is None, r["initial"]["Lambda0"]
(True, [[10.0]])
"""

from __future__ import annotations

from typing import Any

import numpy as np
from vfa.controller.design.certificates import check_spr
from vfa.controller.plants.actuated import NOMINAL_PARAMS
from vfa.controller.runtime.schedule import as_schedule
from vfa.sim.analysis.law_assumptions import failed_assumption
from vfa.sim.loop.clairvoyant import CLAIRVOYANT, true_lambda_theta
from vfa.sim.loop.controllers import build_design, design_for
from vfa.sim.scenarios.actuators import actuator_parameters
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["ideal_parameters", "nominal_ideal", "rd1_ideal", "DESIGN_PLANT_RTOL"]

#: Relative tolerance of "the true plant is the design plant" (design matrices A, B, C).
DESIGN_PLANT_RTOL = 1e-12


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


def _differs(sc: Scenario, kind: str, design: Any) -> str | None:
    """What makes the true plant (the clairvoyant's design plant for ``kind``'s design) differ
    from ``design``'s plant, or None."""
    dname = design_for(kind, sc.actuators.order, sc.plant.kind, sc.sensors.order)
    if dname != design_for("baseline", sc.actuators.order, sc.plant.kind, sc.sensors.order):
        return f"the clairvoyant does not design {dname} on this plant"
    truth, mine = as_schedule(build_design(sc, CLAIRVOYANT)), as_schedule(design)
    if truth.grid != mine.grid:
        return "the true plant's schedule grid differs from the design's"
    for eta, t, d in zip(mine.grid, truth.points, mine.points, strict=True):
        for f in ("A", "B", "C"):
            a, b = np.asarray(getattr(t, f)), np.asarray(getattr(d, f))
            if a.shape != b.shape or not np.allclose(a, b, rtol=DESIGN_PLANT_RTOL,
                                                     atol=DESIGN_PLANT_RTOL * max(
                                                         1.0, np.abs(b).max())):
                gap = float(np.abs(a - b).max()) if a.shape == b.shape else float("nan")
                return (f"the true plant is not the design plant ({f} differs by {gap:.3g} at "
                        f"eta = {np.degrees(eta):.4g} deg: {_what_differs(sc)})")
    return None


def _what_differs(sc: Scenario) -> str:
    u, parts = sc.uncertainty, []
    if u.Lambda is not None:
        parts.append(f"Lambda* = {[list(r) for r in u.Lambda]}")
    if u.Theta is not None and np.any(np.asarray(u.Theta, dtype=float)):
        parts.append("Theta* != 0")
    act = actuator_parameters(sc.actuators)
    if any(v != NOMINAL_PARAMS.get(k) for k, v in act.items()):
        parts.append(f"true actuators {act}")
    if sc.sensors.order:
        parts.append(f"sensor tau {sc.sensors.tau} s")
    return ", ".join(parts) or "the trim schedule"


def nominal_ideal(sc: Scenario, kind: str, design: Any) -> dict[str, Any]:
    """rd2 / rd3 (module docstring): ``{"failed", "initial", "spr_true"}`` with the nominal
    ideal values (``Omega0``, ``psi0`` / ``Phi0``) where the true plant is ``design``'s plant,
    else ``failed`` naming the matching assumption or what differs.

    Examples
    --------
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> sc = load_scenario("fig6-1b")             # true actuators 2 rad/s, 0.5
    >>> r = nominal_ideal(sc, "rd3", build_design(sc, "rd3"))
    >>> r["failed"][:50], "omega_n': 2.0" in r["failed"]
    ('ideal parameters of rd3 are derived only where the', True)
    """
    out: dict[str, Any] = {"failed": None, "initial": None, "spr_true": None}
    why = failed_assumption(sc, kind)
    if why is not None:
        return {**out, "failed": f"matching: {why}"}
    diff = _differs(sc, kind, design)
    if diff is not None:
        eq = "(5.22), Lemma 5.2" if kind == "rd2" else "(6.79)"
        return {**out, "failed": f"ideal parameters of {kind} are derived only where the true "
                                 f"plant is its design plant (Lambda* = I, Psi* = 0, psi* = 0); "
                                 f"here {diff}; the parametrization {eq} of this true plant "
                                 "is not derived"}
    ref = as_schedule(design).reference
    n, m, p = ref.n, ref.m, ref.p
    if kind == "rd2":
        init = {"Omega0": np.vstack([np.eye(m), np.zeros((2 * n, m))]),
                "psi0": np.zeros((p, m))}
    else:
        n_p = ref.n_p if ref.n_p is not None else n
        init = {"Omega0": np.vstack([np.eye(m), np.zeros((n_p + 2 * n, m))]),
                "Phi0": np.vstack([np.zeros((2 * m, m)), np.eye(m)])}
    return {**out, "initial": {k: v.tolist() for k, v in init.items()}}


def ideal_parameters(sc: Scenario, kind: str, design: Any) -> dict[str, Any]:
    """:func:`rd1_ideal` for rd1, :func:`nominal_ideal` for rd2 / rd3; for the other laws
    ``failed`` says that their ideal parameters are not derived."""
    if kind in ("rd2", "rd3"):
        return nominal_ideal(sc, kind, design)
    if kind == "rd1":
        why = failed_assumption(sc, "rd1")
        if why is not None:
            return {"failed": f"matching: {why}", "initial": None, "spr_true": None}
        if not hasattr(design, "L_rho"):
            return {"failed": "rd1 ideal parameters need a fixed-gain rd1 design record "
                              "(not a gain schedule)", "initial": None, "spr_true": None}
        return rd1_ideal(sc, design)
    return {"failed": f"ideal parameters of {kind} are not derived (only rd1's (4.44) and "
                      "rd2 / rd3 on their design plant)",
            "initial": None, "spr_true": None}
