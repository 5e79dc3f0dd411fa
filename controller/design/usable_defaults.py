"""The defaults of ``vfa design rdN``: the first usable design in a stated order.

The thesis' defaults (``Q = R = I``; filter ``(0.2 s + 1)`` for rd2, ``(s + 1)^(r-1)``
otherwise; eps by the bound, else 1.1 x the bounded-real threshold) are certified on every
plant of the class but often not flyable: on random airframes with order ``r - 1``
actuators (:func:`~vfa.controller.plants.plant_families.actuated_family`) rd3/rd4 give margins of
about 1 dB / 7 deg. :func:`usable_design` keeps every parameter the user gave and searches
the others, in this order (first candidate meeting :data:`~vfa.controller.design.usable.FLOOR`
wins, i.e. the least departure from the thesis' defaults):

1. ``R = rho I`` with ``Q = I``, ``rho`` in :data:`RHO_ORDER` = 1, 10, 0.1, 100, 0.01,
   0.001 (decades away from the thesis' ``R = I``, the cheaper-control side first at equal
   distance: slow actuators of high order want a lower-bandwidth ``K``; open-loop unstable
   airframes want more LQR gain, whose return-difference margins grow with it). A ``rho``
   whose **LQR loop** - the loop the observer recovers (LTR) - is itself below the floor
   is skipped without designing (except the first candidate, the thesis' defaults: its
   design checks the assumptions).
2. The observer's free parameter: ``r >= 2`` the filter ``a`` of ``(a s + 1)^(r-1)``
   in :func:`a_order` (the thesis' value, then 0.5, 0.2, 0.1, 0.05, 0.03, 0.02: a smaller
   ``a`` moves the relative-degree-one path ``B_r^1`` towards ``B`` and the margins
   towards the LQR's, at the price of faster observer poles, which the RK4 item of the
   floor bounds);
   ``r = 1`` the eps rule ``"bound"`` (4.22), then ``"min_certified"``.

Only ``Q``/``R`` (searched when neither is given), ``a`` and ``eps_rule`` (searched when
neither ``eps`` nor ``eps_rule`` is given) are varied. When no candidate is usable the
design is refused (:class:`~vfa.controller.errors.DesignError`) with the best candidate
found and what to change; with every searched parameter given, no search is done and the
design is returned with its assessment (``vfa design`` then warns).

Examples
--------
>>> from vfa.controller.plants.plant_families import actuated_family
>>> res = usable_design("rd3", actuated_family(2, seed=0), {})
>>> res.usability.usable, res.chosen
(True, {'R': 1.0, 'a': 0.2})
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from vfa.controller.design.designs import DESIGNS
from vfa.controller.design.lqr import lqr_gain, weight_matrix
from vfa.controller.design.rd_record import RdDesign
from vfa.controller.design.usable import FLOOR, Floor, Usability, assess, loop_assessment
from vfa.controller.errors import AssumptionError, DesignError
from vfa.controller.plants.plant import Plant

__all__ = ["RHO_ORDER", "A_ORDER", "a_order", "UsableResult", "usable_design",
           "relative_degree_of", "with_lqr_weight"]

#: LQR control weights ``R = rho I`` tried, in order (``Q = I``).
RHO_ORDER: tuple[float, ...] = (1.0, 10.0, 0.1, 100.0, 0.01, 0.001)
#: Filter coefficients ``a`` tried after the thesis' value (``r >= 2``).
A_ORDER: tuple[float, ...] = (0.5, 0.2, 0.1, 0.05, 0.03, 0.02)


def relative_degree_of(method: str, params: dict[str, Any]) -> int | None:
    """``r`` of a design method (``rd1`` -> 1, ``rd4`` -> 4, ``rd`` -> ``params["r"]``;
    ``None`` for ``lqr`` / ``obltr``)."""
    if method == "rd":
        return None if params.get("r") is None else int(params["r"])
    if method.startswith("rd") and method[2:].isdigit():
        return int(method[2:])
    return None


def a_order(r: int) -> tuple[float, ...]:
    """Filter values tried for relative degree ``r``: the thesis' default (0.2 for
    ``r = 2``, 1 otherwise), then :data:`A_ORDER` (duplicates dropped)."""
    first = 0.2 if r == 2 else 1.0
    return (first, *(a for a in A_ORDER if a != first))


@dataclass(frozen=True)
class UsableResult:
    """The design chosen, its assessment, the parameters the search set (``chosen``) and
    every candidate tried (``tried``: ``{"params", "usable", "shortfalls"}``)."""

    record: Any
    usability: Usability
    chosen: dict[str, Any]
    tried: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """The rule's record in OUT.json (``meta.defaults``)."""
        return {"rule": "vfa.controller.design.usable_defaults (first usable in the stated order)",
                "chosen": self.chosen, "candidates_tried": len(self.tried)}


def _candidates(r: int, params: dict[str, Any]) -> list[dict[str, Any]]:
    rhos: list[float | None] = [None] if ("Q" in params or "R" in params) else list(RHO_ORDER)
    if r >= 2:
        obs: list[dict[str, Any]] = [{}] if "a" in params else [{"a": a} for a in a_order(r)]
    else:
        free = "eps" not in params and "eps_rule" not in params
        obs = [{}, {"eps_rule": "min_certified"}] if free else [{}]
    return [{**({} if rho is None else {"R": rho}), **o} for rho in rhos for o in obs]


def _reusable(rec: Any, params: dict[str, Any]) -> bool:
    """Whether only ``K`` of ``rec`` depends on ``R``: an :class:`RdDesign` (its observer,
    ``S``, ``L``, ``P``, eps do not involve ``K``) without the K-dependent margins extras."""
    return isinstance(rec, RdDesign) and not params.get("margins")


def _observer_failure(exc: DesignError) -> bool:
    """A refusal of the observer step (eps search, certificate), which no ``R`` changes."""
    return str(exc).startswith(("eps search:", "eps = ", "no eps"))


def with_lqr_weight(rec: RdDesign, rho: float) -> RdDesign:
    """``rec`` with ``K`` the LQR gain for ``Q = I``, ``R = rho I`` - what
    ``design_rd(..., R=rho)`` gives, bit for bit (the observer part does not involve ``K``).

    Examples
    --------
    >>> from vfa.controller.plants.plant_families import actuated_family
    >>> from vfa.controller.design.designs import DESIGNS
    >>> P = actuated_family(2, seed=0)
    >>> a, b = with_lqr_weight(DESIGNS["rd3"](P, a=0.2), 10.0), DESIGNS["rd3"](P, a=0.2, R=10.0)
    >>> bool(np.array_equal(a.K, b.K)) and a.to_dict() == b.to_dict()
    True
    """
    P = rec.plant
    Rm = weight_matrix(rho, P.m, "R")
    K, _ = lqr_gain(P.A, P.B, weight_matrix(1.0, P.n, "Q"), Rm)
    return replace(rec, K=K, params={**rec.params, "R": Rm.diagonal()})


def usable_design(method: str, plant: Plant, params: dict[str, Any],
                  design: Callable[..., Any] | None = None,
                  floor: Floor = FLOOR) -> UsableResult:
    """The design of ``method`` on ``plant`` with ``params`` and the free parameters chosen
    by the rule of the module docstring.

    Parameters
    ----------
    method : str
        A registered design (``rd1`` ... ``rd9``, ``rd`` with ``r``); ``lqr`` / ``obltr``
        (no search: the design as given, assessed).
    plant : Plant
    params : dict
        The user's parameters (never changed).
    design : callable, optional
        ``design(plant, **params)`` (default ``DESIGNS[method]``).
    floor : Floor

    Raises
    ------
    DesignError
        No candidate is usable (the message names the best one and what to change), or the
        design itself fails.
    """
    if design is None:
        design = DESIGNS[method]
    r = relative_degree_of(method, params)
    cands = [{}] if r is None else _candidates(r, params)
    if cands == [{}]:
        rec = design(plant, **params)
        return UsableResult(rec, assess(rec, floor), {}, [])
    tried: list[dict[str, Any]] = []
    best: tuple[float, dict[str, Any], Any, Usability] | None = None
    lqr_ok: dict[float, list[str]] = {}
    observers: dict[tuple, Any] = {}   # observer part per (a, eps_rule): independent of K
    for i, cand in enumerate(cands):
        rho = cand.get("R")
        if rho is not None and i > 0:   # the first candidate is designed: Step 4.1 / 5.1 first
            if rho not in lqr_ok:
                try:
                    K, _ = lqr_gain(plant.A, plant.B, np.eye(plant.n),
                                    weight_matrix(rho, plant.m, "R"))
                    lqr_ok[rho] = loop_assessment(plant.A, plant.B, plant.C, K, None,
                                                  floor)[-1]
                except (ValueError, np.linalg.LinAlgError):
                    lqr_ok[rho] = []     # no LQR: the design names the violated assumption
            if lqr_ok[rho]:
                tried.append({"params": cand, "usable": False,
                              "shortfalls": [f"LQR loop: {s}" for s in lqr_ok[rho]]})
                continue
        obs_key = tuple((k, v) for k, v in cand.items() if k != "R")
        try:
            if rho is not None and obs_key in observers:
                rec = observers[obs_key]
                if isinstance(rec, DesignError):
                    raise rec
                rec = with_lqr_weight(rec, rho)
            else:
                rec = design(plant, **params, **cand)
                if rho is not None and _reusable(rec, params):
                    observers[obs_key] = rec
        except AssumptionError:
            raise
        except DesignError as exc:
            if rho is not None and _observer_failure(exc):
                observers[obs_key] = exc
            tried.append({"params": cand, "usable": False, "shortfalls": [str(exc)]})
            continue
        u = assess(rec, floor)
        tried.append({"params": cand, "usable": u.usable, "shortfalls": list(u.shortfalls)})
        if u.usable:
            return UsableResult(rec, u, dict(cand), tried)
        score = min(-u.gm_db[0] / floor.gm_db, u.gm_db[1] / floor.gm_db,
                    u.pm_deg / floor.pm_deg, u.dt_max / floor.dt_min)
        if u.certified and (best is None or score > best[0]):
            best = (score, cand, rec, u)
    free = sorted({k for c in cands for k in c})
    if best is None:
        why = tried[-1]["shortfalls"][0] if tried else "no candidate"
        raise DesignError(f"design {method}: no default candidate is certified and usable "
                          f"({floor.text()}; {len(tried)} tried over {', '.join(free)}; last: "
                          f"{why}); give {', '.join(free)} yourself (a design below the floor "
                          "is written with a warning)")
    _, cand, _, u = best
    shown = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                      for k, v in cand.items()) or "the given parameters"
    raise DesignError(f"design {method}: no default candidate meets {floor.text()} "
                      f"({len(tried)} tried over {', '.join(free)}); closest: {shown} with "
                      f"{'; '.join(u.shortfalls)}; give {', '.join(free)} (or Q) yourself "
                      "(a design below the floor is written with a warning)")
