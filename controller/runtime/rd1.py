"""Relative-degree-one adaptive SPR/LTR controller (4.6)-(4.11), with projection (4.56).

.. math::

    u &= \\Lambda^T u_{bl} - \\Theta^T \\Phi(x_{mp}),\\quad u_{bl} = -K x_m
        &(4.6), (4.7), (4.9)\\\\
    \\dot x_m &= A x_m + B u_{bl} + B_z z_{cmd} + L_\\rho (y - C x_m) &(4.8)\\\\
    \\dot\\Theta &= \\Gamma_\\theta \\Phi(x_{mp}) e_y^T S_1^T \\mathrm{sign}(\\Lambda^*),\\quad
    \\dot\\Lambda = -\\Gamma_\\lambda u_{bl} e_y^T S_1^T \\mathrm{sign}(\\Lambda^*) &(4.11)

with :math:`e_y = [y_p; w_z] - C x_m`, :math:`\\Phi(x_{mp}) = x_{mp}` (the first ``n_p``
observer states; ``regressor="x"`` uses all of ``x_m``), :math:`\\Lambda` the estimate of
:math:`\\Lambda^{*-1}` (starts at ``I``) and :math:`\\Theta` of :math:`\\Theta^{*}` (starts at
0), so the law starts as its baseline. Projection and sigma-modification:
:mod:`.adaptation`. The error model (4.10) and the Lyapunov function of Lemma 4.1 are checked
in ``tests/controller/test_rt_rd1.py``.

Examples
--------
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
>>> from vfa.controller.design.spr import design_spr
>>> d = design_spr(thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10, eps=10,
...                shift=0.2, pshift=0.0, QI=80, rho=5)
>>> from vfa.controller.runtime import make_controller
>>> c = make_controller("rd1", d)
>>> c.shapes["Theta"], c.shapes["Lambda"], c.n_xc
((4, 1), (1, 1), 11)
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from vfa.model.layout import Layout

from .adaptation import parameter_rate, sign_matrix
from .baseline import observer_linear_part, observer_rhs_4_8
from .config import RD1Config, config_options
from .law import Law, LawSymbols
from .names import law_names
from .products import product
from .schedule import GainSchedule

__all__ = ["rd1_law"]


def rd1_law(schedule: GainSchedule, config: RD1Config | None = None, names=None,
            Theta0=None, Lambda0=None) -> Law:
    """The rd1 law on the schedule's design points (module docstring)."""
    cfg = config or RD1Config()
    ref = schedule.reference
    if ref.S is None:
        raise ValueError("rd1 needs the output mixing S (4.16) in the design")
    n, m, p, d = ref.n, ref.m, ref.p, ref.d
    n_phi = ref.n_p if cfg.regressor == "x_p" else n
    sym = LawSymbols(Layout.of([("w_z", d), ("x_m", n), ("Theta", (n_phi, m)),
                                ("Lambda", (m, m))]), p, d)
    M = schedule.at(sym.sched)
    x_m, w_z = sym.part("x_m"), sym.part("w_z")
    Th, Lam = sym.part("Theta"), sym.part("Lambda")
    u_bl = -product(M["K"], x_m)                                               # (4.7)
    phi = x_m[:n_phi]                                                          # (4.9)
    u = ca.mtimes(Lam.T, u_bl) - ca.mtimes(Th.T, phi)                          # (4.6), (4.9)
    e_y = ca.vertcat(sym.y_p, w_z) - product(M["C"], x_m)
    v = ca.mtimes(M["S"][:m, :], e_y)                                          # S_1 e_y
    sgn = sign_matrix(cfg, m)
    rates = {
        "w_z": sym.z - sym.zcmd, "x_m": observer_rhs_4_8(M, x_m, u_bl, sym.zcmd, e_y),
        "Theta": parameter_rate("Theta", Th, ca.mtimes(ca.mtimes(phi, v.T), sgn),
                                cfg.gamma_theta, cfg),                          # (4.11)
        "Lambda": parameter_rate("Lambda", Lam, -ca.mtimes(ca.mtimes(u_bl, v.T), sgn),
                                 cfg.gamma_lambda, cfg),
    }
    xc0 = sym.layout.pack({
        "Theta": np.zeros((n_phi, m)) if Theta0 is None else Theta0,
        "Lambda": np.eye(m) if Lambda0 is None else Lambda0}, fill_zero=True)
    return sym.law("rd1", rates, u, xc0=xc0, scheduled=schedule.scheduled,
                   schedule_hash=schedule.content_hash(),
                   parameter_components=("Theta", "Lambda"),
                   adaptive_components=("Theta", "Lambda"), config=cfg,
                   linear=observer_linear_part(schedule, M, sym),
                   options=config_options(cfg), **law_names(ref, names))

