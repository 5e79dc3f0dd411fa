"""Oracle closed-loop simulator: NumPy RK4 of ``[plant; controller]`` with a NumPy law.

The loop of the simulator before the one-definition refactor: per stage ``y, env = g(x, d)``
(the scenario plant's numeric functions), ``y_meas = y + noise + sine``, ``u, xc_dot =
law.evaluate(...)``, ``xdot = f(x, u + noise + sine, d)``, classical RK4 written out in
NumPy, the envelope checked before every step. The exogenous tables come from
``vfa.sim.loop.run_inputs`` (the same commands, noise draws and gusts as the product's backends),
so any difference between this loop and ``vfa.sim.loop.simulate`` is the law's implementation,
the integration arithmetic, or a bug.

Examples
--------
>>> res = oracle_simulate(sc, make_oracle("rd1", design))  # doctest: +SKIP
"""

from __future__ import annotations

import numpy as np
from vfa.model.fastcall import FastFunction
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.run_inputs import run_inputs
from vfa.sim.loop.simulate import apply_overrides

from .etd import etdrk4_step, sampling

__all__ = ["OracleResult", "oracle_simulate", "RK4"]


class RK4:
    """Classical RK4 with reusable buffers (the pre-refactor ``vfa.sim.integrate.RK4``)."""

    def __init__(self, n: int) -> None:
        self.k1, self.k2, self.k3, self.k4 = (np.zeros(n) for _ in range(4))
        self.tmp = np.zeros(n)

    def step(self, F, t, s, dt, k1_done=False, start=(), half=(), end=()):
        k1, k2, k3, k4, tmp = self.k1, self.k2, self.k3, self.k4, self.tmp
        h2 = 0.5 * dt
        if not k1_done:
            F(t, s, k1, *start)
        np.multiply(k1, h2, out=tmp)
        tmp += s
        F(t + h2, tmp, k2, *half)
        np.multiply(k2, h2, out=tmp)
        tmp += s
        F(t + h2, tmp, k3, *half)
        np.multiply(k3, dt, out=tmp)
        tmp += s
        F(t + dt, tmp, k4, *end)
        k2 += k3
        k2 *= 2.0
        k2 += k1
        k2 += k4
        k2 *= dt / 6.0
        s += k2


def _F(F, t, v, k, h, j):
    """``F`` at stage ``j`` (0: ``t``, 1: ``t + h/2``, 2: ``t + h``) into a new array."""
    out = np.empty_like(v)
    F(t + (0.0, 0.5 * h, h)[j], v, out, k, 2 * k + j)
    return out


class OracleResult:
    """The logged arrays of an oracle run (the names of ``vfa.sim.loop.simulate.SimResult``)."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def oracle_simulate(scenario, law, *, plant=None, t_final=None, dt=None, seed=None,
                    log_dt=None) -> OracleResult:
    """Run the scenario with a NumPy ``law`` (``evaluate(t, xc, y, z_cmd, sched)``)."""
    sc = apply_overrides(scenario, t_final, dt, seed, log_dt)
    p = plant if plant is not None else build_plant(sc)
    ri = run_inputs(sc, p, law)
    pm = p.model
    exo = pm.exo_layout
    zs, si_s, so_s, gs = (exo.slice(k) for k in ("z_cmd", "sine_in", "sine_out", "gust"))
    nz = pm.noise_layout
    ni, no = nz.slice("noise_in"), nz.slice("noise_out")
    f_fast, g_fast = FastFunction(p.f), FastFunction(p.g)
    nx, n = p.n_x, p.n_x + law.n_xc
    stage = {}
    # the VFA schedules on the *measured* dihedral: add that channel's noise and sinusoid
    i_eta = p.y_names.index("eta") if pm.structure()["plant"] == "nonlinear" else None

    def F(t, s, out, k, row):
        x, xc = s[:nx], s[nx:]
        r = ri.r[row]
        y, env, surf, sched = g_fast(x, r[gs])
        ym = y + ri.noise[k, no] + r[so_s]
        sched = float(sched[0]) + (0.0 if i_eta is None else float(ym[i_eta] - y[i_eta]))
        u, xc_dot = law.evaluate(t, xc, ym, r[zs], sched)
        u = np.asarray(u, dtype=float)
        xdot, rate = f_fast(x, u + ri.noise[k, ni] + r[si_s], r[gs])
        out[:nx] = xdot
        out[nx:] = xc_dot
        stage.update(y=ym, u=u, env=env.copy(), surf=surf.copy(), rate=rate.copy(),
                     ytrue=y.copy())

    s = ri.x0.copy()
    rk = RK4(n)
    sample, groups = sampling(law)
    rows = {k: [] for k in ("t", "x", "u", "y", "z", "params", "delta_rate", "surf")}
    z_index = list(p.z_index)
    diverged, reason, k = False, "", 0
    h = ri.h
    while True:
        F(k * h, s, rk.k1, k, 2 * k)
        why = pm.envelope.violation(stage["env"]) if stage["env"].size else ""
        if not why and not (np.all(np.isfinite(rk.k1)) and np.all(np.isfinite(s))):
            why = "non-finite closed-loop state"
        if k % ri.every == 0 or why:
            for key, val in (("t", k * h), ("x", s[:nx].copy()), ("u", stage["u"].copy()),
                             ("y", stage["y"].copy()), ("z", stage["ytrue"][z_index]),
                             ("params", np.asarray(law.adaptive_parameters(s[nx:])).ravel()),
                             ("delta_rate", stage["rate"]), ("surf", stage["surf"])):
                rows[key].append(val)
        if why:
            diverged, reason = True, why
            break
        if k >= ri.n_steps:
            break
        if sample is not None or groups:  # held time scales, exponential groups (oracles.etd)
            s[nx:] = sample(s[nx:]) if sample else s[nx:]
            s[:] = etdrk4_step(lambda j, v, _k=k: _F(F, _k * h, v, _k, h, j), s, h,
                               [(idx + nx, A, float(s[nx + r])) for idx, A, r in groups])
        else:
            rk.step(F, k * h, s, h, True, half=(k, 2 * k + 1), end=(k, 2 * k + 2))
        k += 1
    out = {key: np.array(val) for key, val in rows.items()}
    out["params"] = out["params"].reshape(len(rows["t"]), -1)
    return OracleResult(scenario=sc, diverged=diverged, reason=reason,
                        t_diverged=k * h if diverged else None, n_steps=k,
                        xc0=ri.x0[nx:].copy(), x_final=s[:nx].copy(), xc_final=s[nx:].copy(),
                        **out)
