"""Rules for the adaptive laws' parameters (issue 25, sim/README.md "Rules for the adaptive
laws' parameters"): every value a pure function of the law's design and the scenario as the
designer knows it (:func:`design_scenario`: the law's own design plant, the scenario's
commands, noise and step), never of the sampled truth, so a campaign runs one law, one
value, every sample.

Gamma (every law with adaptation gains, ``KINDS[kind].gamma_fields``): **the adaptation time
scale is tied to the reference model**. The parameter loop of every law of the thesis has the
form ``d theta / dt = -Gamma phi eps^T M`` ((4.11) rd1, (5.11) rd2, (6.86) rd3, (7.17)
rd-r), linear in ``Gamma = gamma I``. Near a settled command the fast states (plant,
observer, filters) follow the parameters, and the parameter error obeys, to first order in
gamma (singular perturbation of the closed loop's Jacobian ``J(gamma) = J0 + gamma D``:
``D`` is non-zero only in the parameter rows),

    d theta~ / dt = gamma G theta~,   G = D_PP - D_PF J0_FF^+ J0_FP            (1)

whose fastest rate ``gamma |lambda|max(G)`` is ``gamma |phi*|^2`` times the error model's
static gain: the regressor's size at the commanded equilibrium is what the gain is normalised
by (:func:`reduced_rate`). The rule asks that rate to be
``1 / T_a`` with ``T_a = SEPARATION / omega_m``, ``omega_m`` the slowest decay rate of the
reference model ``A_m = A - B K`` (the LQR servo of the design, (4.7)):

    gamma = 1 / (T_a max_k |lambda|max(G_k))                                    (2)

over the settled states ``k`` at the end of each command segment of the run on the law's
design plant (:func:`design_scenario`, adaptation all but off), up to
the segment where every command channel has reached its largest excursion
(:func:`probe_times`). ``SEPARATION = 3``: the adaptation is three times slower than the
slowest reference mode (time-scale separation of the averaging argument), and its error
decays to ``e^-3 = 5 %`` within one command segment (``3 T_s`` by the profile rule,
``T_s ~ 3 / omega_m``). Scaling the regressor by ``c`` scales ``G`` by ``c^2`` and gamma by
``1 / c^2``: the adaptation time scale is the same for scaled plants.

The time scale alone ignores how fast the loop the law *starts* with diverges: where the
initial loop (nominal parameters) is unstable at rate ``lambda_u`` on a plant of the
uncertainty set the design is declared for, the adaptation must act within ``~1 / lambda_u``
(:mod:`vfa.sim.loop.divergence_rule`, (3): ``gamma_div = lambda_u / rho``, ``rho`` the rate
per unit gamma of (2), ``lambda_u`` the fastest unstable rate over the corner plants of the
declared set and the commanded dihedrals). The rule (v2) is

    gamma = min(max(gamma_(2), gamma_div), gamma_cap),   gamma_cap = 0.8 x 2.785 / (rho dt)   (4)

(the cap keeps the adaptation mode within RK4's real-axis limit at the scenario's step). The
record names which term decided (``time-scale``, ``divergence``, ``stiffness-cap``) and keeps
the others. Records are cached by content in :data:`CACHE_DIR` (the probe costs 15-40 s CPU).

sigma (6.92): the scenario's sensor noise decides. Without noise and without a sine
disturbance, 0 (the thesis' laws); otherwise the thesis' ``sigma = 0.001``
(:func:`sigma_rule`).

Projection: the thesis' laws run without it (no certified Lambda* interval is carried by
the VFA designs, :func:`projection_rule`); rd1 with a design that states its a-priori bounds
(``Theta_max``, ``Lambda_min``, Assumption 4.6) projects on them.

dt: the scenario's step, within the RK4 limit of the law's closed loop
(:mod:`vfa.sim.loop.stepsize`, checked by ``vfa sim`` and a campaign's run 0) - recorded here.

The rules apply on request: ``[controller] gamma = "rule"`` (or ``gamma_<kind> = "rule"``, or
the option ``gamma="rule"``); without it a law runs with its scenario's or its own defaults
and no rule is evaluated (:func:`rules_requested`). The default stays the thesis' gains
because the measured payoff of these rules is mixed (sim/README.md "Rules"): rule v2 removes
rd2's harm on first-order actuators, but rd3 under it rescues less than at gamma = 10 (its
divergence term puts rd3 above the law's own upper limit on part of the boxes).
A numeric gain overrides the rule; the record then says ``"given"``.

Examples
--------
>>> import numpy as np
>>> J0 = np.array([[-1.0, 0.0], [0.0, 0.0]])      # fast state x, parameter th (row 1)
>>> D = np.array([[0.0, 0.0], [-2.0, 0.0]])       # dth/dt = -gamma 2 x, dx/dt = -x + th
>>> D[0, 1], J0[0, 1] = 0.0, 1.0
>>> reduced_rate(J0, D)
2.0
>>> gamma_for_rate(2.0, 50.0)
0.01
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from vfa.codegen.cache import source_hash
from vfa.controller.runtime import KINDS
from vfa.controller.runtime.schedule import as_schedule
from vfa.model.provenance import content_hash, load_entry, store_entry
from vfa.model.sxlock import SX_LOCK
from vfa.sim.analysis.snapshot import NOMINAL_ACTUATORS, nominal_scenario
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.divergence_rule import (
    DIVERGENCE_SEPARATION,
    declared_set,
    divergence_rate,
    gamma_for_divergence,
    stiffness_cap,
)
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.run_inputs import run_inputs
from vfa.sim.loop.simulate import run_python_loop
from vfa.sim.scenarios.scenario import Scenario

__all__ = ["SEPARATION", "PROBE_GAMMA", "RULE_SIGMA", "LawRules", "reference_decay_rate",
           "adaptation_time", "reduced_rate", "gamma_for_rate", "probe_times", "sigma_rule",
           "projection_rule", "adaptation_rate", "law_rules", "gamma_given", "rules_requested",
           "RULE", "compact",
           "design_scenario"]

#: Adaptation time constant / slowest reference-model time constant (module docstring).
SEPARATION = 3.0
#: The probe run's gain (adaptation all but off; the same state layout as any gamma > 0).
PROBE_GAMMA = 1e-6
#: sigma of (6.92) where the scenario has noise or a sine disturbance.
RULE_SIGMA = 1e-3
#: Significant digits of a rule's gamma (a readable value, the same in every process).
DIGITS = 3


def reference_decay_rate(A: Any, B: Any, K: Any) -> float:
    """Slowest decay rate ``omega_m = min |Re lambda(A - B K)|`` [1/s] of the reference
    model (the design's LQR servo, (4.7)).

    Examples
    --------
    >>> reference_decay_rate([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[2.0, 3.0]])
    1.0
    """
    Am = np.asarray(A, float) - np.asarray(B, float) @ np.asarray(K, float)
    re = np.linalg.eigvals(Am).real
    if not np.all(re < 0):
        raise ValueError(f"reference model A - BK is not Hurwitz (max Re = {re.max():.3g})")
    return float(np.min(-re))


def adaptation_time(omega_m: float, separation: float = SEPARATION) -> float:
    """``T_a = separation / omega_m`` [s] (module docstring).

    Examples
    --------
    >>> adaptation_time(0.1)
    30.0
    """
    if not omega_m > 0:
        raise ValueError(f"reference decay rate must be > 0, got {omega_m}")
    return float(separation / omega_m)


def reduced_rate(J0: Any, D: Any) -> float:
    """Fastest adaptation rate per unit gamma, ``|lambda|max(G)`` of (1) (module docstring):
    ``J0`` the closed loop's Jacobian at gamma = 0, ``D`` its derivative in gamma (non-zero
    only in the parameter rows). 0 where the regressor vanishes (no parameter row moves).
    """
    J0, D = np.asarray(J0, float), np.asarray(D, float)
    P = np.flatnonzero(np.abs(D).sum(axis=1) > 0)
    if P.size == 0:
        return 0.0
    F = np.setdiff1d(np.arange(D.shape[0]), P)
    G = D[np.ix_(P, P)]
    if F.size:
        G = G - D[np.ix_(P, F)] @ np.linalg.lstsq(J0[np.ix_(F, F)], J0[np.ix_(F, P)],
                                                  rcond=None)[0]
    return float(np.abs(np.linalg.eigvals(G)).max())


def gamma_for_rate(rate_per_gamma: float, t_adapt: float) -> float:
    """(2): the gamma whose adaptation rate ``gamma rate_per_gamma`` is ``1 / t_adapt``,
    rounded to :data:`DIGITS` significant digits."""
    if not (rate_per_gamma > 0 and t_adapt > 0):
        raise ValueError(f"adaptation rate per gamma ({rate_per_gamma}) and time scale "
                         f"({t_adapt} s) must be > 0 (no regressor excitation in the probe?)")
    g = 1.0 / (rate_per_gamma * t_adapt)
    return float(f"{g:.{DIGITS}g}")


def probe_times(sc: Scenario) -> list[float]:
    """Ends of the command segments (just before the next change, or ``t_final``) of ``sc``,
    up to the first segment after which every channel has reached its largest excursion
    ``|command - initial|``."""
    changes = sorted({float(t) for _, ch in sc.commands.channels for t, _ in ch.steps})
    if not changes:
        return [float(sc.t_final) - 1.0]
    ends = changes[1:] + [float(sc.t_final)]
    last = changes[0]
    for _, ch in sc.commands.channels:
        dev = [abs(v - ch.initial) for _, v in ch.steps]
        if dev and max(dev) > 0:
            last = max(last, min(float(t) for t, v in ch.steps
                                 if abs(v - ch.initial) == max(dev)))
    return [e - 1.0 for e in ends[:changes.index(last) + 1]]


def sigma_rule(sc: Scenario) -> tuple[float, str, str]:
    """sigma of (6.92) for ``sc``: ``(value, rule id, why)`` (module docstring).

    Examples
    --------
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> sigma_rule(load_scenario("fig6-1b"))[:2]
    (0.0, 'noise-free')
    """
    noisy = sc.noise.input_std > 0 or sc.noise.output_std > 0 or sc.sine.amplitude > 0
    if noisy:
        return (RULE_SIGMA, "noise",
                "the scenario has noise / a sine disturbance: the thesis' sigma of (6.92)")
    return 0.0, "noise-free", "no noise or disturbance in the scenario: the thesis' law"


def projection_rule(kind: str, bounds: Mapping[str, Any] | None) -> tuple[Any, str, str]:
    """Projection of law ``kind`` given the design's a-priori ``bounds``: ``(value, rule
    id, why)`` (module docstring).

    Examples
    --------
    >>> projection_rule("rd1", {"Theta_max": 40.0})[:2]
    (True, 'design-bounds')
    >>> projection_rule("rd3", {})[:2]
    (None, 'none')
    """
    if kind == "rd1" and bounds and bounds.get("Theta_max") is not None:
        return True, "design-bounds", "the design's a-priori bounds (Assumption 4.6, (4.56))"
    return None, "none", "the design certifies no bound on this law's parameters"


def design_scenario(sc: Scenario, kind: str) -> Scenario:
    """The scenario on law ``kind``'s own design plant: :func:`~vfa.sim.analysis.snapshot.
    nominal_scenario`, and where the law's relative degree ``r`` is not the truth's, nominal
    actuators of order ``r - 1`` and no sensor lag (the lower ``rdN`` are designed without
    it: rd1 "pretends the actuator dynamics is not present"). Random plants: the nominal
    scenario.

    Examples
    --------
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> design_scenario(load_scenario("fig6-1b"), "rd1").actuators.order
    0
    >>> design_scenario(load_scenario("fig6-1b"), "rd3").actuators.omega_n
    1.0
    """
    nom = nominal_scenario(sc)
    r = KINDS[kind].relative_degree
    if r is None or sc.plant.kind == "random" or r == (
            sc.actuators.order + 1 + sc.sensors.order):
        return nom
    key = (sc.plant.kind, r - 1)
    if key not in NOMINAL_ACTUATORS:
        raise ValueError(f"Gamma rule: no nominal actuator of order {r - 1} for a "
                         f"{sc.plant.kind} plant (the design plant of {kind})")
    return nom.replace(actuators=dataclasses.replace(NOMINAL_ACTUATORS[key]),
                       sensors=dataclasses.replace(nom.sensors, order=0))


def _reference(design: Any, kind: str) -> Any:
    """The design's reference point (``LawMatrices``: ``A, B, K, bounds``)."""
    return as_schedule(design, kind).reference


def adaptation_rate(sc: Scenario, make_law: Callable[[float], Any]) -> dict[str, Any]:
    """Fastest adaptation rate per unit gamma at the settled states of the run of
    ``sc`` (:func:`probe_times`; ``make_law(gamma)`` builds the law): ``{"rate_per_gamma",
    "at_t", "rates"}``. The Jacobians are formed at gamma = 1 and 2 (the parameter rates are
    linear in gamma); the probe runs at :data:`PROBE_GAMMA` on the python backend."""
    times = probe_times(sc)
    probe = sc.replace(t_final=max(times) + 1.0)
    plant = build_plant(probe)
    law_p = make_law(PROBE_GAMMA)
    cl_p = closed_loop(plant.model, law_p)
    ri = run_inputs(probe, plant, law_p)
    out = run_python_loop(cl_p, ri)
    if out.why:
        raise ValueError(f"Gamma rule: the design-plant probe run of {sc.name!r} left the "
                         f"envelope at t = {out.k_end * ri.h:.1f} s (the design does not fly "
                         f"its own commands)")
    n_x = cl_p.rhs.size1_in(0)
    funs = {}
    for g in (1.0, 2.0):
        cl = closed_loop(plant.model, make_law(g))
        with SX_LOCK:
            X, r, n, p = (ca.SX.sym(s, cl.rhs.size1_in(i)) for i, s in enumerate("Xrnp"))
            funs[g] = ca.Function("J", [X, r, n, p], [ca.jacobian(cl.rhs(X, r, n, p), X)])
    log_dt = ri.every * ri.h
    rates = []
    for t in times:
        k = min(int(round(t / log_dt)), len(out.log) - 1)
        s_k = min(k * ri.every, ri.n_steps)
        args = (out.log[k, :n_x], ri.r[2 * s_k], ri.noise[s_k], ri.p)
        J1, J2 = (np.asarray(funs[g](*args)) for g in (1.0, 2.0))
        rates.append(reduced_rate(2.0 * J1 - J2, J2 - J1))
    i = int(np.argmax(rates))
    return {"rate_per_gamma": float(rates[i]), "at_t": float(times[i]),
            "rates": {f"{t:g}": float(v) for t, v in zip(times, rates, strict=True)}}


@dataclass(frozen=True)
class LawRules:
    """The rule values of one law on one scenario and where each came from.

    Attributes
    ----------
    options : dict
        Law options the rules set (``gamma``, ``sigma``, ``projection``), merged under any
        explicit option.
    record : dict
        Per quantity: ``{"value", "rule", ...inputs}`` (stored in run records).
    """

    options: dict[str, Any] = field(default_factory=dict)
    record: dict[str, Any] = field(default_factory=dict)


#: The value of a gain option that asks for the rule.
RULE = "rule"


def _gamma_sources(sc: Scenario, kind: str, opts: Mapping[str, Any]) -> list[Any]:
    return [v for v in (opts.get("gamma"), sc.controller_options.get(f"gamma_{kind}"),
                        sc.controller_options.get("gamma")) if v is not None]


def rules_requested(sc: Scenario, kind: str, opts: Mapping[str, Any]) -> bool:
    """Whether the first given gain of ``kind`` (``opts`` / ``[controller] gamma_<kind>`` /
    ``[controller] gamma``) is ``"rule"``.

    Examples
    --------
    >>> from vfa.sim.scenarios.scenario import load_scenario
    >>> sc = load_scenario("fig6-1b")
    >>> rules_requested(sc, "rd3", {}), rules_requested(sc, "rd3", {"gamma": "rule"})
    (False, True)
    """
    given = _gamma_sources(sc, kind, opts)
    return bool(given) and given[0] == RULE


def gamma_given(sc: Scenario, kind: str, opts: Mapping[str, Any]) -> float | None:
    """The explicitly given gain of ``kind`` (``opts`` / ``[controller] gamma_<kind>`` /
    ``[controller] gamma``), or None (the rule decides)."""
    given = _gamma_sources(sc, kind, opts)
    return None if not given or given[0] == RULE else float(given[0])


_CACHE: dict[tuple, LawRules] = {}


def _dt_record(sc: Scenario) -> dict[str, Any]:
    """The record of the step: the scenario's (checked against the RK4 limit elsewhere)."""
    return {"value": float(sc.dt), "rule": "scenario-step",
            "why": "the scenario's step within the RK4 limit of the law's closed loop "
                   "(vfa.sim.loop.stepsize)"}


def _not_requested(sc: Scenario, kind: str, opts: Mapping[str, Any]) -> LawRules:
    """No rule asked for: the record says where each value comes from (``"given"``, or
    ``"law-default"``: the law's own configuration), and no option is set."""
    def src(value: Any) -> dict[str, Any]:
        return {"value": value, "rule": "given" if value is not None else "law-default"}

    def given(key: str) -> Any:
        return opts.get(key, sc.controller_options.get(key))

    rec = {"gamma": src(gamma_given(sc, kind, opts)), "sigma": src(given("sigma")),
           "projection": src(given("projection")),
           "dt": _dt_record(sc)}
    return LawRules(options={}, record=rec)


#: Where the gain records are kept between processes, by content (:func:`_cached`).
CACHE_DIR = Path("build") / "law_rules"
#: Packages whose source text determines a gain record.
SOURCE_PACKAGES: tuple[str, ...] = ("vfa.model", "vfa.controller", "vfa.sim")


def _cached(key: tuple, compute: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """The record of ``key`` from :data:`CACHE_DIR` (content-addressed: ``key`` - the design
    scenario, kind, options, declared set, the law's digest - and the source of the packages
    the probe runs, :data:`SOURCE_PACKAGES`: a changed rule, model or law never reads an old
    record), else ``compute()`` and store it. An entry that does not verify is recomputed.
    The probe costs 15-40 s of CPU per law; a record is a few kB."""
    digest = content_hash({"key": repr(key), "code": source_hash(SOURCE_PACKAGES)})
    path = CACHE_DIR / f"{digest.removeprefix('sha256:')[:24]}.json"
    hit = load_entry(path, "law-rules cache entry", digest)
    if hit is not None:
        return hit["record"]
    rec = compute()
    try:
        store_entry(path, {"key": digest, "record": rec})
    except (OSError, ValueError):
        pass                                        # a read-only tree: no cache, same value
    return rec


def _gamma_record(sc: Scenario, nom: Scenario, make_law: Callable[..., Any],
                  options: Mapping[str, Any], om: float, ta: float,
                  probe_key: tuple) -> dict[str, Any]:
    """The gain of (4): ``min(max(time-scale (2), divergence (3)), stiffness cap)``; the
    probe of (2) is cached apart (``probe_key``: it does not depend on the declared set)."""
    ar = _cached(("probe",) + probe_key,
                 lambda: adaptation_rate(nom, lambda g: make_law(g, **options)))
    rate = ar["rate_per_gamma"]
    g_ts = gamma_for_rate(rate, ta)
    dset = declared_set(sc)
    div = divergence_rate(nominal_scenario(sc).replace(seed=0), make_law(PROBE_GAMMA), dset)
    g_div = gamma_for_divergence(div["lambda_u_1_s"], rate)
    cap = stiffness_cap(rate, float(sc.dt))
    g, rid = (g_ts, "time-scale") if g_ts >= g_div else (g_div, "divergence")
    if g > cap:
        g, rid = cap, "stiffness-cap"
    return {"value": g, "rule": rid,
            "why": "max(adaptation rate 1 / T_a at the commanded equilibrium (2), "
                   "adaptation rate = the initial loop's fastest divergence rate on the "
                   "declared set (3)), capped by the RK4 step (4)",
            "gamma_time_scale": g_ts, "gamma_divergence": g_div, "gamma_cap": cap,
            "divergence_separation": DIVERGENCE_SEPARATION,
            "omega_m_1_s": om, "separation": SEPARATION, "t_adapt_s": ta,
            "rate_per_gamma_1_s": rate, "at_t_s": ar["at_t"], "rates": ar["rates"],
            "declared_set": {k: list(v) for k, v in dset.items()},
            "lambda_u_1_s": div["lambda_u_1_s"], "divergence_at": div["at"],
            "divergence_loops": div["loops"]}


def law_rules(sc: Scenario, kind: str, design: Any, make_law: Callable[[float], Any],
              opts: Mapping[str, Any] | None = None) -> LawRules:
    """The rules of law ``kind`` with ``design`` on scenario ``sc`` (module docstring).

    ``make_law(gamma, **options)`` builds the law on the *nominal* scenario; ``opts`` are the
    explicit options (they win). Cached per (design scenario, kind, explicit options) in the
    process. Kinds without adaptation gains get an empty record.
    """
    opts = dict(opts or {})
    if KINDS[kind].config is None or not KINDS[kind].gamma_fields:
        return LawRules()
    if not rules_requested(sc, kind, opts):
        return _not_requested(sc, kind, opts)
    nom = design_scenario(sc, kind)  # the probe: no sample's truth, seed or horizon enters
    nom = nom.replace(seed=0, t_final=max(probe_times(nom)) + 1.0)
    plain = {k: v for k, v in nom.to_dict().items() if k not in ("name", "description",
                                                                  "thesis")}
    key = (json.dumps(plain, sort_keys=True, default=repr), kind,
           repr(sorted(opts.items(), key=str)), repr(sorted(declared_set(sc).items())),
           make_law(PROBE_GAMMA).digest)
    if key in _CACHE:
        return _CACHE[key]
    rec: dict[str, Any] = {}
    options: dict[str, Any] = {}
    sigma, rid, why = sigma_rule(sc)
    if opts.get("sigma") is None and sc.controller_options.get("sigma") is None:
        options["sigma"] = sigma
        rec["sigma"] = {"value": sigma, "rule": rid, "why": why}
    else:
        rec["sigma"] = {"value": opts.get("sigma", sc.controller_options.get("sigma")),
                        "rule": "given"}
    given = gamma_given(sc, kind, opts)
    if given is not None:
        rec["gamma"] = {"value": given, "rule": "given"}
    else:
        ref = _reference(design, kind)
        om = reference_decay_rate(ref.A, ref.B, ref.K)
        ta = adaptation_time(om)
        rec["gamma"] = _cached(key, lambda: _gamma_record(sc, nom, make_law, options,
                                                          om, ta, key[:3] + key[4:]))
        options["gamma"] = rec["gamma"]["value"]
    proj = opts.get("projection", sc.controller_options.get("projection"))
    if proj is None:
        ref = _reference(design, kind)
        value, rid, why = projection_rule(kind, getattr(ref, "bounds", None))
        if value is not None:
            options["projection"] = value
        rec["projection"] = {"value": value, "rule": rid, "why": why}
    else:
        rec["projection"] = {"value": proj, "rule": "given"}
    rec["dt"] = _dt_record(sc)
    out = LawRules(options=options, record=rec)
    _CACHE[key] = out
    return out


def compact(record: Mapping[str, Any] | None) -> dict[str, Any]:
    """The flat form of a rules ``record`` for a campaign row: ``{q: value, q_rule: id}``.

    Examples
    --------
    >>> compact({"gamma": {"value": 0.1, "rule": "time-scale", "why": "..."}})
    {'gamma': 0.1, 'gamma_rule': 'time-scale'}
    """
    out: dict[str, Any] = {}
    for q, r in (record or {}).items():
        out[q] = r["value"]
        out[f"{q}_rule"] = r["rule"]
    return out
