"""The closed loop, defined once in CasADi: plant side + control law, its RK4 step and its log.

State ``X = [x (plant), xa (actuators), xc (controller)]``. At every stage: measurements
``y = g(x, xa, u) + w_out + s_out`` and the scheduling variable, the control
``u = h(xc, y, z_cmd, sched)``, the derivatives ``(x, xa)' = f(x, xa, u + w_in + s_in, gust)``
and ``xc' = f_c(xc, y, z_cmd, sched)``. A law with feedthrough (rd2, rd3) needs measurements
that do not depend on ``u`` directly; a law without it is evaluated first, then the
measurements see its ``u`` (refused: an algebraic loop).

Both simulator backends run the same Functions built here: ``step(X, r0, rh, r1, n, p, h)``
(the law's held components sampled (``Law.sample``), then one classical RK4 step with the
exogenous signals at ``t``, ``t + h/2``, ``t + h`` and the noise held, exponential (ETDRK4) on
the law's exponential groups; its first-stage derivative for the divergence check), ``rhs``,
``log`` and ``env``. ``p`` holds the plant's run parameters, then the law's run-time gains if
it has them (``Law.rhs_of_gains``: the closed loop is then built once per law *structure*).
The Python backend evaluates them with CasADi's virtual machine, the compiled
backend generates C from them.

Examples
--------
>>> from vfa.sim.scenarios.scenario import load_scenario  # doctest: +SKIP
>>> cl = closed_loop(build_plant(sc).model, law)  # doctest: +SKIP
>>> cl.step.name_in()  # doctest: +SKIP
['X', 'r0', 'rh', 'r1', 'n', 'p', 'h']
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
from vfa.controller.runtime import Law
from vfa.model.integrate import LinearGroup, etdrk4
from vfa.model.layout import Layout
from vfa.model.lazy import lazy_property
from vfa.model.sxlock import sx_locked
from vfa.sim.loop import step_cache
from vfa.sim.loop.plant import PlantModel

__all__ = ["ClosedLoop", "closed_loop", "AlgebraicLoopError", "param_layout", "run_parameters"]


class AlgebraicLoopError(ValueError):
    """The law's output depends on measurements that depend on its output."""


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """The symbolic closed loop (module docstring)."""

    plant: PlantModel
    law: Law
    rhs: ca.Function
    step: ca.Function
    log: ca.Function
    env: ca.Function
    state_layout: Layout
    log_layout: Layout
    #: Slots of the input-delay line (:mod:`vfa.sim.loop.input_delay`); 0: no delay line.
    delay_capacity: int = 0
    #: ``(step, sha256 of its serialized text)`` when the step was read from the disk cache
    #: (:func:`_cached_step`): :attr:`digests` uses it while ``step`` is that object (not
    #: after a ``replace`` of the step), instead of serializing 2.5 MB again.
    step_text_digest: tuple[ca.Function, str] | None = field(default=None, repr=False)

    @property
    def param_layout(self) -> Layout:
        """The run parameters ``p``: the plant's, then the law's run-time gains (a block
        ``gains``, when the law has them: ``Law.rhs_of_gains``)."""
        return param_layout(self.plant, self.law)

    def layout_json(self) -> dict:
        """JSON-ready description of every vector of the C API."""
        pm = self.plant
        return {"X": self.state_layout.to_json(), "r": pm.exo_layout.to_json(),
                "n": pm.noise_layout.to_json(), "p": self.param_layout.to_json(),
                "log": self.log_layout.to_json(), "xc": self.law.layout.to_json()}

    @lazy_property
    @sx_locked
    def digests(self) -> dict[str, str]:
        """sha256 of each serialized Function (the compiled library's cache key)."""
        known = self.step_text_digest
        return {k: known[1] if k == "step" and known is not None and known[0] is self.step
                else hashlib.sha256(getattr(self, k).serialize().encode()).hexdigest()
                for k in ("step", "rhs", "log", "env")}

    def structure(self) -> dict:
        """Plant structure and law identity (JSON-ready)."""
        return {"plant": self.plant.structure(), "law": self.law.name,
                "law_options": dict(self.law.options), "schedule": self.law.schedule_hash}


def runtime_gains(law: Law) -> np.ndarray:
    """The law's run-time gain values (``Law.gains`` when it has ``rhs_of_gains``), else an
    empty array; a law-like object without them (e.g. a NumPy oracle) has none."""
    if getattr(law, "rhs_of_gains", None) is None:
        return np.zeros(0)
    return law.gains


def param_layout(pm: PlantModel, law: Law) -> Layout:
    """:attr:`ClosedLoop.param_layout` of plant structure ``pm`` and ``law``."""
    gains = runtime_gains(law)
    if not gains.size:
        return pm.param_layout
    return Layout.of([*pm.param_layout.blocks, ("gains", gains.size)])


def run_parameters(plant_p: np.ndarray, law: Law) -> np.ndarray:
    """The closed loop's ``p``: the plant's run parameters ``plant_p``, then the law's
    run-time gains."""
    return np.concatenate([np.asarray(plant_p, dtype=float).ravel(), runtime_gains(law)])


def _law_rhs(law: Law, gains):
    """``law.rhs`` as the closed loop evaluates it: ``rhs_of_gains`` at the symbolic run
    parameters ``gains`` when the law has run-time gains."""
    if gains is None:
        return law.rhs
    return lambda xc, y, z, s: law.rhs_of_gains(xc, y, z, s, gains)


def _check_names(pm: PlantModel, law: Law) -> None:
    for what, mine in (("y_names", pm.y_names), ("z_names", pm.z_names),
                       ("u_names", pm.u_names)):
        theirs = getattr(law, what)
        if len(theirs) != len(mine):
            raise ValueError(f"law {law.name!r} has {what} = {tuple(theirs)}, the plant "
                             f"provides {tuple(mine)}")


def _signals(pm: PlantModel, law: Law, Xd: dict, exo: dict, noise: dict, par: dict,
             gains=None):
    """Measurements, control and derivatives at one stage (evaluation order above)."""
    law_rhs = _law_rhs(law, gains)
    u_sym = ca.SX.sym("u", pm.m)
    sig_u = pm.measurements(Xd, u_sym, exo, noise, par)
    if ca.depends_on(sig_u["sched"], u_sym):
        raise AlgebraicLoopError("the scheduling variable depends on the control directly")
    if law.feedthrough:
        if ca.depends_on(sig_u["y"], u_sym):
            raise AlgebraicLoopError(
                f"law {law.name!r} has feedthrough (u depends on y) and the measurements "
                "depend on u directly (actuator order 0 with a D term): use an actuator model "
                "of order >= 1 or a law without feedthrough")
        sig = pm.measurements(Xd, ca.DM.zeros(pm.m, 1), exo, noise, par)
        xc_dot, u = law_rhs(Xd["xc"], sig["y"], exo["z_cmd"], sig["sched"])
        sig = {**sig, "surf": pm.measurements(Xd, u, exo, noise, par)["surf"]}
    else:
        y_sym = ca.SX.sym("y", len(pm.y_names))
        _, u = law_rhs(Xd["xc"], y_sym, exo["z_cmd"], sig_u["sched"])
        if ca.depends_on(u, y_sym):
            raise ValueError(f"law {law.name!r} declares no feedthrough but its u depends on y")
        sig = pm.measurements(Xd, u, exo, noise, par)
        xc_dot, _ = law_rhs(Xd["xc"], sig["y"], exo["z_cmd"], sig["sched"])
    xp_dot, rate = pm.rhs(Xd, u, exo, noise, par)
    sig["delta"] = pm.deflection(Xd, u, exo, noise, par)
    return sig, u, ca.vertcat(xp_dot, xc_dot), rate


#: Closed loops built in this process, by (plant structure, law digest): a campaign or a sweep
#: runs the same loop many times with other run parameters.
_CACHE: OrderedDict = OrderedDict()
_CACHE_SIZE = 16


@sx_locked
def closed_loop(pm: PlantModel, law: Law, cache_dir: str | Path | None = None) -> ClosedLoop:
    """The closed loop of plant structure ``pm`` and ``law`` (module docstring); built once
    per process for each plant structure and law content (a law with run-time gains: its
    structure, ``Law.structure_digest``). With ``cache_dir`` (the compiled backend passes
    its build directory) the integration step is read from, or written to, the disk cache
    of :mod:`vfa.sim.loop.step_cache` (the same Function, without building it)."""
    _check_names(pm, law)
    key = (pm, law.structure_digest, law.feedthrough)
    cl = _CACHE.get(key)
    if cl is None:
        cl = _CACHE[key] = _assemble(pm, law, cache_dir)
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(key)
        if cl.law is not law:  # same equations, this law's names, xc0 and parameters
            base = cl
            cl = ClosedLoop(plant=pm, law=law, rhs=cl.rhs, step=cl.step, log=cl.log,
                            env=cl.env, state_layout=cl.state_layout, log_layout=cl.log_layout)
            # the same Functions: their digests (2.9 MB serialized for rd3, 40 ms, the
            # library key) computed once, not once per campaign run
            cl.__dict__["digests"] = base.digests
    return cl


def _assemble(pm: PlantModel, law: Law, cache_dir: str | Path | None = None) -> ClosedLoop:
    """Build the Functions of the closed loop."""
    X_lay = Layout.of([*pm.state_layout.blocks, ("xc", law.n_xc)])
    X = ca.SX.sym("X", X_lay.size)
    r = ca.SX.sym("r", pm.exo_layout.size)
    n = ca.SX.sym("n", pm.noise_layout.size)
    p_lay = param_layout(pm, law)
    p = ca.SX.sym("p", p_lay.size)
    Xd = X_lay.split(X)
    n_pp = pm.param_layout.size
    exo, noise, par = pm.exo_layout.split(r), pm.noise_layout.split(n), pm.param_layout.split(
        p[:n_pp])
    gains = p[n_pp:] if runtime_gains(law).size else None
    sig, u, Xdot, rate = _signals(pm, law, Xd, exo, noise, par, gains)
    env_expr = pm.envelope_values(Xd, par)
    log_lay = Layout.of([("X", X_lay.size), ("y", len(pm.y_names)), ("z", len(pm.z_names)),
                         ("u", pm.m), ("delta", pm.m), ("delta_rate", pm.m), ("surf", pm.m),
                         ("sched", 1), ("env", len(pm.envelope.names))])
    rhs = ca.Function("cl_rhs", [X, r, n, p], [Xdot], ["X", "r", "n", "p"], ["Xdot"])
    log = ca.Function("cl_log", [X, r, n, p],
                      [ca.vertcat(X, sig["y"], sig["z_true"], u, sig["delta"], rate,
                                  sig["surf"], sig["sched"], env_expr)], ["X", "r", "n", "p"],
                      ["sig"])
    env = ca.Function("cl_env", [X, p], [env_expr], ["X", "p"], ["env"])
    step, digest = _cached_step(rhs, law, X_lay, cache_dir)
    return ClosedLoop(plant=pm, law=law, rhs=rhs, step=step, log=log, env=env,
                      state_layout=X_lay, log_layout=log_lay,
                      step_text_digest=None if digest is None else (step, digest))


def _cached_step(rhs: ca.Function, law: Law, X_lay: Layout,
                 cache_dir: str | Path | None) -> tuple[ca.Function, str | None]:
    """:func:`_step`, through the disk cache when ``cache_dir`` is given; with the sha256 of
    the serialized text when it was read from the cache (the text the read Function
    serializes to), else None."""
    if cache_dir is None:
        return _step(rhs, law, X_lay), None
    key = step_cache.step_key(rhs, law.sample, [g.to_json() for g in law.exponential],
                              {"X": X_lay.to_json(), "xc": law.layout.to_json()})
    text = step_cache.load_text(cache_dir, key)
    if text is not None:
        try:
            return ca.Function.deserialize(text), hashlib.sha256(text.encode()).hexdigest()
        except RuntimeError:
            pass                                # not a Function: rebuilt below
    step = _step(rhs, law, X_lay)
    step_cache.store(cache_dir, key, step)
    return step, None


def _step(rhs: ca.Function, law: Law, X_lay: Layout) -> ca.Function:
    """One step of ``rhs`` with ``r`` at three stage times, ``n, p`` held: the law's held
    components sampled at the start, then RK4, or ETDRK4 on the law's exponential groups."""
    nx, nr, nn, npar = (rhs.size1_in(i) for i in range(4))
    X = ca.SX.sym("X", nx)
    r0, rh, r1 = (ca.SX.sym(f"r{j}", nr) for j in ("0", "h", "1"))
    n, p, h = ca.SX.sym("n", nn), ca.SX.sym("p", npar), ca.SX.sym("h")
    xc = X_lay.slice("xc")
    Xs = X if law.sample is None else ca.vertcat(X[: xc.start], law.sample(X[xc]))
    groups = [LinearGroup(np.vstack([xc.start + law.layout.indices([c]) for c in g.components]),
                          g.A, Xs[xc.start + int(law.layout.indices([g.rate])[0])])
              for g in law.exponential]
    xn, k1 = etdrk4(lambda x, rr: rhs(x, rr, n, p), Xs, h, groups, (r0, rh, r1),
                    with_k1=True)
    return ca.Function("cl_step", [X, r0, rh, r1, n, p, h], [ca.cse(xn), ca.cse(k1)],
                       ["X", "r0", "rh", "r1", "n", "p", "h"], ["X_next", "k1"])
