"""What the generated C computes, checked at random points.

* The laws codegen compiles (``Law.rhs``, CasADi) agree with the NumPy oracles
  (``tests/oracles``) for every kind, fixed and gain-scheduled, with sigma-modification,
  active projection and tuners with mu > 0 (a compact check of the Function that becomes C;
  the detailed law/oracle agreement lives in ``tests/controller``).
* The plant side (``SimPlant.f``, ``.g``: the symbolic plant with the run parameters) agrees
  with an independent evaluation: ``vfa.model.build_model(variant).f`` / ``accel`` with the
  uncertainty (2.10)/(5.1), the actuators and the measurements written out here in NumPy (the
  linear plant from its PLANT.json rows, the integral-error row as ``z``).
* The generated C equals the Functions it was generated from: ``ClosedLoop.step/rhs/log/env``
  evaluated by CasADi vs the library's exported CasADi entry points and the C driver
  (``CompiledClosedLoop.run``, one step), and the controller unit (``CompiledController.rhs``
  / ``.step``) vs ``law.rhs`` and an RK4 step of it.
"""

from __future__ import annotations

import ctypes as C
import dataclasses
import math
import warnings

import casadi as ca
import numpy as np
import pytest
from oracles.factory import make_oracle
from vfa.codegen.wrapper import CompiledClosedLoop, CompiledController, load_library

KINDS = ("baseline", "rd1", "rd2", "rd3")
TOL = 1e-12

#: Law options per case: sigma-modification, projection and the rd3 tuners with mu > 0.
#: The adaptation gains are large enough against sigma that the projection bites at the
#: boundary-layer samples (with sigma / gamma ~ 1 the sigma term alone points inwards).
OPTIONS = {
    "baseline": {},
    "rd1": {"sigma": 0.01, "projection": {"Theta": 0.5, "Lambda": 2.0}, "gamma_theta": 3.0,
            "gamma_lambda": 1.0},
    "rd2": {"sigma": 0.02, "projection": {"Omega": 1.5}, "gamma_psi": 0.2, "gamma_omega": 2.0},
    "rd3": {"sigma": 0.001, "mu_xi": 0.1, "mu_nu": 0.2, "projection": {"Phi": 2.0},
            "gamma_phi": 1.0},
    # the opt-in remedies of the rd3 instability (runtime choices 9, 10)
    "rd3+fixes": {"mu_xi": 0.1, "known_wz_zero": True, "ey0_leak": 0.1},
}
#: State component each projection bound applies to.
PROJECTED = {"Theta": "Theta", "Lambda": "Lambda", "Omega": "Omega", "Phi": "Phi_p"}


def _rel(a, b) -> float:
    a, b = np.array(a, dtype=float).ravel(), np.array(b, dtype=float).ravel()
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


def _designs(designs, kind):
    """Fixed gains (the scenario schedule's reference point, eta0 = 10 deg), and a two-point
    schedule in the measured dihedral (9.5, 10.5 deg)."""
    M = designs[kind].reference
    M2 = dataclasses.replace(M, K=1.1 * M.K, L=0.9 * M.L, A=1.01 * M.A)
    return {"fixed": M, "scheduled": [(np.radians(9.5), M), (np.radians(10.5), M2)]}


# ----------------------------------------------------------------------------- the laws
@pytest.mark.parametrize("case", list(OPTIONS))
@pytest.mark.parametrize("gains", ["fixed", "scheduled"])
def test_cg_law_function_matches_oracle(designs, case, gains):
    """``Law.rhs`` (what codegen compiles) vs the NumPy oracle at 25 random points with
    large excursions (projection and the schedule's clamping active), 1e-12 relative."""
    from vfa.controller.runtime import make_controller

    kind = case.split("+")[0]
    design = _designs(designs, kind)[gains]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        law = make_controller(kind, design, **OPTIONS[case])
        ref = make_oracle(kind, design, **OPTIONS[case])
    assert law.scheduled == (gains == "scheduled") and law.name == ref.name
    assert law.n_xc == ref.n_xc and np.array_equal(law.xc0, ref.initial_state())
    assert law.layout.names == tuple(ref.layout) and law.feedthrough == ref.feedthrough
    assert (law.y_names, law.z_names, law.u_names) == (ref.y_names, ref.z_names, ref.u_names)
    proj = OPTIONS[case].get("projection", {})
    free = make_oracle(kind, design, **{k: v for k, v in OPTIONS[case].items()
                                        if k != "projection"}) if proj else None
    rng = np.random.default_rng(7)
    worst, projected = 0.0, 0
    for i in range(30):
        # large excursions (clamping of the schedule active), and every other point with the
        # projected parameters' columns in the projection's boundary layer (0 < f < 1)
        xc = law.initial_state() + 0.3 * rng.standard_normal(law.n_xc)
        scale = 0.05
        if i % 2 and proj:
            parts = law.unpack(xc)
            for name, bound in proj.items():
                col = parts[PROJECTED[name]]
                col *= bound * (1.0 - 2e-4) / np.linalg.norm(col, axis=0)
            xc = law.pack(parts)
            scale = 0.5
        y = scale * rng.standard_normal(len(law.y_names))
        z = scale * rng.standard_normal(len(law.z_names))
        s = np.radians(10.0 + 1.0 * rng.standard_normal())
        u_ref, xd_ref = ref.evaluate(0.0, xc, y, z, s)
        u, xd = law.evaluate(xc, y, z, s)
        worst = max(worst, _rel(xd_ref, xd), _rel(u_ref, u))
        assert np.array_equal(law.adaptive_parameters(xc), ref.adaptive_parameters(xc))
        if free is not None:  # did the projection change the rate at this point?
            projected += not np.allclose(free.evaluate(0.0, xc, y, z, s)[1], xd_ref)
    print(f"\n[{case}/{gains}] law.rhs vs oracle: {worst:.3g} (projection active at "
          f"{projected} of 30 points)")
    assert worst < TOL, f"{case}/{gains}: CasADi law vs NumPy oracle relative error {worst:.3g}"
    if proj:
        assert projected >= 3, f"the projection was active at {projected} points only"


def test_cg_interpolation_matches_schedule():
    """The hat-function interpolation compiled into the C (``controller.runtime.schedule``)
    equals clamped linear interpolation (np.interp)."""
    from vfa.controller.runtime.schedule import hat_weights, interpolate_table

    grid = np.radians([10.0, 10.5, 11.0, 12.0])
    vals = np.array([1.0, -2.0, 5.0, 0.5])
    e = ca.SX.sym("e")
    f = ca.Function("f", [e], [interpolate_table(hat_weights(e, grid), vals[:, None])])
    for s in np.radians([8.0, 10.0, 10.2, 10.5, 10.99, 11.5, 12.0, 14.0]):
        assert float(f(s)) == pytest.approx(float(np.interp(s, grid, vals)), rel=1e-14,
                                            abs=1e-14)


# ---------------------------------------------------------------------------- the plant
def _sat(v, lim):
    return v if lim is None else np.clip(v, -lim, lim)


def _actuators(spec, xa, u, trim):
    """True actuators written out (``sim/scenarios/actuators.py`` docstring):
    ``(xa_dot, delta_dot)`` for the controller command ``u`` (deviation), magnitude limit on
    ``trim + u``."""
    lim_m = math.radians(spec.max_deflection_deg) if spec.max_deflection_deg else None
    lim_r = math.radians(spec.max_rate_deg_s) if spec.max_rate_deg_s else None
    m = u.size
    uc = u if lim_m is None else np.clip(trim + u, -lim_m, lim_m) - trim
    delta = xa[:m]
    if spec.order == 1:
        rate = _sat((uc - delta) / spec.tau, lim_r)
        return rate, rate
    v = xa[m:]
    rate = _sat(v, lim_r)
    w = spec.omega_n
    return np.concatenate([rate, w * w * (uc - delta) - 2.0 * spec.zeta * w * v]), rate


def _vfa_reference(sc):
    """``f(X, u, d) -> (Xdot, rate)`` and ``g(X, d) -> (y, env, surf, sched)`` of the
    nonlinear plant, from the model's ``f``/``accel`` and the formulas of (2.10)/(5.1)."""
    from vfa.model import INPUT_NAMES, STATE_NAMES, build_model
    from vfa.sim.loop.plant import reference_trim

    model = build_model(sc.plant.variant)
    tp, lin = reference_trim(model, sc.plant.eta0_deg, sc.plant.etadot0_deg_s)
    x0, u0 = np.ravel(tp.x0), np.ravel(tp.u0)
    Az_C, Az_D = np.ravel(lin.Az_C), np.ravel(lin.Az_D)
    a_z0 = float(model.accel(x0, u0, np.zeros(2)))
    i_th = [STATE_NAMES.index(s) for s in sc.uncertainty.states]
    i_s = [INPUT_NAMES.index(s) for s in sc.plant.surfaces]
    unc = sc.uncertainty                                 # none given: Lambda = I, Theta = 0
    lam = np.eye(len(i_s)) if unc.Lambda is None else np.array(unc.Lambda, dtype=float)
    theta = (np.zeros((len(i_s), len(i_th))) if unc.Theta is None
             else np.array(unc.Theta, dtype=float))
    trim = u0[i_s]
    iq, ie = STATE_NAMES.index("q"), STATE_NAMES.index("eta")

    def surfaces(X):
        x, delta = X[:7], X[7:9]
        eff = lam @ (delta + theta @ (x - x0)[i_th])
        U = u0.copy()
        U[i_s] += eff
        return x, eff, U

    def f(X, u, d):
        x, _, U = surfaces(X)
        xa_dot, rate = _actuators(sc.actuators, X[7:], u, trim)
        return np.concatenate([np.ravel(model.f(x, U, d)), xa_dot]), rate

    def g(X, d):
        x, eff, U = surfaces(X)
        if sc.plant.az_output == "linear":
            az = Az_C @ (x - x0) + Az_D @ (U - u0)
        else:
            az = float(model.accel(x, U, d)) - a_z0
        y = np.array([x[iq] - x0[iq], x[ie] - x0[ie], az])
        env = x[[STATE_NAMES.index(k) for k in ("V", "alpha", "q", "eta")]]
        return y, env, trim + eff, np.array([x[ie]])

    scales = np.array([0.5, 0.02, 3.0, 0.02, 0.05, 0.02, 0.03])
    return f, g, ("V", "alpha", "q", "eta"), scales


def _linear_reference(sc):
    """The same for a linear plant of the class (2.2) from its augmented PLANT.json (4.5):
    ``x_p' = A_pp x_p + B_p s``, ``s = Lambda* (delta + Theta*^T x_p)``, ``y = [C_p x_p; z]``
    with ``z`` the integral-error row ``A_wp x_p + B_w s`` (``w_z' = z - z_cmd``)."""
    from vfa.controller.plants.plant import load_plant_file

    P = load_plant_file(sc.plant.file)
    d = P.Bz.shape[1]
    n, p = P.n - d, P.p - d
    A, B, Cm = np.asarray(P.A), np.asarray(P.B), np.asarray(P.C)
    states = tuple(P.state_names)[:n]
    lam = np.array(sc.uncertainty.Lambda, dtype=float).reshape(1, 1) * np.eye(P.m)
    theta = np.array(sc.uncertainty.Theta, dtype=float)
    i_th = [states.index(s) for s in sc.uncertainty.states]
    env_names = ("alpha", "q", "eta")
    offsets = dict(sc.plant.offsets)
    off = np.array([offsets.get(k, 0.0) for k in env_names])
    i_env = [states.index(k) for k in env_names]

    def effective(X):
        return lam @ (X[n: n + P.m] + theta @ X[:n][i_th])

    def f(X, u, dist):
        s = effective(X)
        xa_dot, rate = _actuators(sc.actuators, X[n:], u, np.zeros(P.m))
        return np.concatenate([A[:n, :n] @ X[:n] + B[:n] @ s, xa_dot]), rate

    def g(X, dist):
        s = effective(X)
        y = np.concatenate([Cm[:p, :n] @ X[:n], A[n:, :n] @ X[:n] + B[n:] @ s])
        return y, off + X[i_env], s, np.array([math.radians(sc.plant.eta0_deg)])

    return f, g, env_names, np.array([0.02, 0.05, 0.05, 0.05])


def _plant_cases():
    from vfa.sim.scenarios.scenario import load_scenario

    fig6 = load_scenario("fig6-1b")                # the thesis' truth: no injected Lambda, Theta
    injected = load_scenario("fig6-1b-injected")
    limited = injected.replace(  # saturations and the nonlinear A_z output exercised too
        actuators=dataclasses.replace(injected.actuators, max_deflection_deg=12.0,
                                      max_rate_deg_s=1.0),
        plant=dataclasses.replace(injected.plant, az_output="nonlinear"))
    lin = load_scenario("fig4-5b")
    lin_lim = lin.replace(actuators=dataclasses.replace(lin.actuators, max_deflection_deg=2.0,
                                                        max_rate_deg_s=5.0))
    return {"fig6-1b": fig6, "fig6-1b-injected": injected,
            "fig6-1b-injected+limits+nonlinear-Az": limited,
            "fig5-1b-injected": load_scenario("fig5-1b-injected"), "fig4-5b": lin,
            "fig4-5b+limits": lin_lim}


PLANT_CASES = ("fig6-1b", "fig6-1b-injected", "fig6-1b-injected+limits+nonlinear-Az",
               "fig5-1b-injected", "fig4-5b", "fig4-5b+limits")


@pytest.mark.parametrize("case", PLANT_CASES)
def test_cg_plant_matches_model_and_written_out_formulas(case):
    """``SimPlant.f`` / ``.g`` (the symbolic plant every backend compiles) vs the model's own
    ``f`` with uncertainty, actuators and measurements written out here: 10 random states,
    commands and gusts, 1e-12 relative per output."""
    from vfa.sim.loop.plant import build_plant

    sc = _plant_cases()[case]
    plant = build_plant(sc)
    nonlinear = sc.plant.kind == "nonlinear"
    f_ref, g_ref, env_names, scales = (_vfa_reference if nonlinear else _linear_reference)(sc)
    assert plant.model.envelope.names == env_names
    rng = np.random.default_rng(3)
    n_p = plant.n_x - plant.model.actuator.n_states
    u_scale = (0.02 if not sc.actuators.max_deflection_deg
               else 0.3 if nonlinear else 0.05)  # some samples beyond the limits
    worst, saturated = 0.0, set()
    for _ in range(10):
        X = plant.x0 + np.concatenate([scales, 0.02 * np.ones(plant.n_x - n_p)]) \
            * rng.standard_normal(plant.n_x)
        u = u_scale * rng.standard_normal(plant.m)
        d = 0.3 * rng.standard_normal(plant.n_d)
        xdot, rate = (np.array(v).ravel() for v in plant.f(X, u, d))
        y, env, surf, sched = (np.array(v).ravel() for v in plant.g(X, d))
        xdot_r, rate_r = f_ref(X, u, d)
        y_r, env_r, surf_r, sched_r = g_ref(X, d)
        for a, b in ((xdot_r, xdot), (rate_r, rate), (y_r, y), (env_r, env), (surf_r, surf),
                     (sched_r, sched)):
            worst = max(worst, _rel(a, b))
        if sc.actuators.max_deflection_deg:
            free = dataclasses.replace(sc.actuators, max_deflection_deg=None,
                                       max_rate_deg_s=None)
            trim = np.asarray(plant.trim_deflections)
            for lim in ("max_deflection_deg", "max_rate_deg_s"):  # is this limit active?
                one = dataclasses.replace(free, **{lim: getattr(sc.actuators, lim)})
                saturated.add((lim, not np.allclose(_actuators(one, X[n_p:], u, trim)[0],
                                                    _actuators(free, X[n_p:], u, trim)[0])))
    print(f"\n[{case}] SimPlant.f/g vs written-out model: {worst:.3g}")
    assert worst < TOL, f"{case}: plant vs written-out model relative error {worst:.3g}"
    if sc.actuators.max_deflection_deg:
        assert len(saturated) == 4, saturated  # both branches of both limits sampled


# ------------------------------------------------------------------ generated C vs Functions
class RawFunction:
    """A CasADi-generated C function of a library (``<name>(arg, res, iw, w, mem)``, dense
    column vector arguments), called through ctypes with its own work arrays."""

    def __init__(self, library, name: str):
        lib = load_library(library)
        g = lambda s: getattr(lib, f"{name}_{s}")  # noqa: E731
        ll = C.c_longlong
        g("n_in").restype = g("n_out").restype = ll
        self.n_in, self.n_out = int(g("n_in")()), int(g("n_out")())
        sz = [ll(0) for _ in range(4)]
        g("work").argtypes = [C.POINTER(ll)] * 4
        assert g("work")(*(C.byref(s) for s in sz)) == 0
        self.sz_arg, self.sz_res, self.sz_iw, self.sz_w = (int(s.value) for s in sz)
        for s in ("sparsity_in", "sparsity_out"):
            g(s).restype = C.POINTER(ll)
            g(s).argtypes = [ll]

        def dims(fn, i):
            # CasADi's compressed column storage [nrow, ncol, colind..., row...], or the
            # compact [nrow, ncol, 1] of a dense matrix
            sp = fn(i)
            rows, cols = int(sp[0]), int(sp[1])
            dense = int(sp[2]) == 1 or (int(sp[2]) == 0 and int(sp[2 + cols]) == rows * cols)
            assert cols == 1 and dense, "dense column vectors only"
            return rows

        self.rows_in = [dims(g("sparsity_in"), i) for i in range(self.n_in)]
        self.rows_out = [dims(g("sparsity_out"), i) for i in range(self.n_out)]
        self._f = getattr(lib, name)
        dp = C.POINTER(C.c_double)
        self._f.argtypes = [C.POINTER(dp), C.POINTER(dp), C.POINTER(ll), dp, C.c_int]
        self._f.restype = C.c_int

    def __call__(self, *args) -> list[np.ndarray]:
        assert len(args) == self.n_in
        dp = C.POINTER(C.c_double)
        ins = [np.ascontiguousarray(np.asarray(a, dtype=float).ravel()) for a in args]
        for a, n in zip(ins, self.rows_in, strict=True):
            assert a.size == n
        outs = [np.zeros(n) for n in self.rows_out]
        arg = (dp * max(self.sz_arg, 1))(*(a.ctypes.data_as(dp) for a in ins))
        res = (dp * max(self.sz_res, 1))(*(o.ctypes.data_as(dp) for o in outs))
        iw = np.zeros(max(self.sz_iw, 1), dtype=np.int64)
        w = np.zeros(max(self.sz_w, 1))
        rc = self._f(arg, res, iw.ctypes.data_as(C.POINTER(C.c_longlong)),
                     w.ctypes.data_as(dp), 0)
        assert rc == 0, rc
        return outs


def _eval(f: ca.Function, *args) -> list[np.ndarray]:
    """CasADi's own (VM) evaluation of ``f``."""
    out = f(*args)
    out = out if isinstance(out, (list, tuple)) else [out]
    return [np.array(o, dtype=float).ravel() for o in out]


def _random_loop_point(rng, plant, law, cl):
    """A closed-loop state inside the envelope, stage signals and noise, all non-trivial."""
    pm = plant.model
    n_a = pm.actuator.n_states
    xp = plant.x0[: plant.n_x - n_a] + np.array([0.5, 0.02, 3.0, 0.02, 0.05, 0.02, 0.03]) \
        * rng.standard_normal(plant.n_x - n_a)
    xa = 0.02 * rng.standard_normal(n_a)
    scale = 0.01 * (1.0 + np.abs(law.xc0))
    for name in law.layout.names:     # rd3's tuner deviations decay on the time scale 1/g
        if name.startswith(("X1d_", "X2_")):  # (g ~ 1e4 here): keep them of that size
            scale[law.layout.slice(name)] *= 1e-6
    xc = law.initial_state() + scale * rng.standard_normal(law.n_xc)
    X = np.concatenate([xp, xa, xc])
    assert X.size == cl.state_layout.size
    r = [0.02 * rng.standard_normal(pm.exo_layout.size) for _ in range(3)]
    n = 0.005 * rng.standard_normal(pm.noise_layout.size)
    return X, r, n


@pytest.mark.parametrize("kind", KINDS)
def test_cg_closed_loop_c_equals_functions(fig6, controllers, loops, libraries, kind):
    """``ClosedLoop.step/rhs/log/env`` evaluated by CasADi vs the generated C (the library's
    exported entry points) at 5 random states, stage signals and noise; and the C driver
    ``CompiledClosedLoop.run`` for one step (``x_final`` = ``step``, both log rows = ``log``).
    1e-12 relative (bit-identical on this machine, printed)."""
    sc, plant = fig6
    law, cl, lib = controllers[kind], loops[kind], libraries[kind]
    clp = lib.closed_loop_prefix
    raw = {k: RawFunction(lib.shared, f"{clp}_{k}") for k in ("step", "rhs", "log", "env")}
    loop = CompiledClosedLoop(lib.shared, clp)
    p, h = plant.p, sc.dt
    rng = np.random.default_rng(11)
    worst, bits = 0.0, True
    for _ in range(5):
        X, (r0, rh, r1), n = _random_loop_point(rng, plant, law, cl)
        pairs = [
            (_eval(cl.step, X, r0, rh, r1, n, p, h), raw["step"](X, r0, rh, r1, n, p, h)),
            (_eval(cl.rhs, X, r0, n, p), raw["rhs"](X, r0, n, p)),
            (_eval(cl.log, X, r0, n, p), raw["log"](X, r0, n, p)),
            (_eval(cl.env, X, p), raw["env"](X, p)),
        ]
        X1 = pairs[0][0][0]
        out = loop.run(X, p, np.vstack([r0, rh, r1]), np.vstack([n, n]), h, 1, 1)
        assert (out["why"], out["k_end"], out["n_logged"]) == (0, 1, 2), out
        log0, log1 = (_eval(cl.log, x, rr, n, p)[0] for x, rr in ((X, r0), (X1, r1)))
        pairs += [([X1], [out["x_final"]]), ([log0, log1], list(out["log"][:2]))]
        for want, got in pairs:
            for a, b in zip(want, got, strict=True):
                worst = max(worst, _rel(a, b))
                bits &= bool(np.array_equal(a, b))
    print(f"\n[{kind}] closed-loop C vs CasADi Functions: {worst:.3g} (bit-identical: {bits})")
    assert worst < TOL, worst


def _rk4(law, xc, y, z, s, h):
    """One classical RK4 step of ``law.rhs`` with ``y, z, s`` held (NumPy)."""
    k1 = law.derivative(xc, y, z, s)
    k2 = law.derivative(xc + 0.5 * h * k1, y, z, s)
    k3 = law.derivative(xc + 0.5 * h * k2, y, z, s)
    k4 = law.derivative(xc + h * k3, y, z, s)
    return xc + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@pytest.mark.parametrize("kind", KINDS)
def test_cg_controller_unit_equals_law(controllers, libraries, kind):
    """The controller unit of the library: ``rhs`` = ``law.rhs`` and ``step`` = (``u`` of
    ``law.rhs`` at the step start, one RK4 step of ``law.rhs``) at 10 random points, 1e-12
    relative; for a law with held components or exponential groups (rd3) ``step`` is the
    step of :mod:`vfa.codegen.held_step` (``Law.sample``, then ETDRK4 with the first-order
    hold of ``y``; its equations against the NumPy oracle: ``test_cg_wrapper.py``), here its
    CasADi Function, on unit states with a random ``y_{k-1}`` and the flag set."""
    from vfa.codegen.held_step import first_order_hold, held_step_functions, unit_state

    law, lib = controllers[kind], libraries[kind]
    held = law.sample is not None or bool(law.exponential)
    _, held_step = held_step_functions("ref", law)
    h = 1e-4
    ctrl = CompiledController(lib.shared, lib.controller_prefix, h=h)
    ny, foh = len(law.y_names), first_order_hold(law)
    assert ctrl.sizes == {"xc": law.n_xc + (ny + 1 if foh else 0), "xc_law": law.n_xc,
                          "y": ny, "zcmd": len(law.z_names), "sched": 1,
                          "u": len(law.u_names)}
    assert np.array_equal(ctrl.xc, unit_state(law))
    rng = np.random.default_rng(5)
    worst, bits = 0.0, True
    for _ in range(10):
        xc = law.initial_state() + 0.01 * (1.0 + np.abs(law.xc0)) \
            * rng.standard_normal(law.n_xc)
        y = 0.02 * rng.standard_normal(ny)
        z = 0.02 * rng.standard_normal(len(law.z_names))
        s = np.array([np.radians(10.0 + rng.standard_normal())])
        xu = unit_state(law, xc)
        if foh:
            xu[law.n_xc:] = np.r_[0.02 * rng.standard_normal(ny), 1.0]
        xd_c, u_c = ctrl.rhs(xc, y, z, s)
        xd, u = _eval(law.rhs, xc, y, z, s)
        ctrl.xc = xu
        u_step = ctrl.step(y, z, s).copy()
        if held:
            xn, u_ref = (np.asarray(v, dtype=float).ravel()
                         for v in held_step(xu, y, z, s, h))
        else:
            xn, u_ref = _rk4(law, xc, y, z, s, h), u
        for a, b in ((xd, xd_c), (u, u_c), (u_ref, u_step)):
            worst = max(worst, _rel(a, b))
            bits &= bool(np.array_equal(a, b))
        worst = max(worst, _rel(xn, ctrl.xc))
    print(f"\n[{kind}] controller unit C vs law.rhs / RK4: {worst:.3g} (rhs, u bit-identical: "
          f"{bits})")
    assert worst < TOL, worst
