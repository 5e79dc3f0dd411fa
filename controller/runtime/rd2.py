"""Relative-degree-two adaptive controller (5.5)-(5.11), (5.25).

With :math:`\\pi(s) = a_1^1 s + a_1^0` (``coeffs = (a_1^1, a_1^0)``) and
:math:`e_y = y - C x_m`, ``y = [y_p; w_z]``:

.. math::

    u &= u_{bl} + u_{ad},\\; u_{bl} = -K x_m, \\;
    u_{ad} = -u_{bl} + \\pi(s)[\\Omega^T\\bar\\xi] &(5.5)-(5.7)\\\\
    \\Omega^T &= [\\Lambda^T, \\Psi_1^T, \\Psi_2^T],\\;
    \\bar\\xi = [\\bar u_{bl}; -x_m; -\\bar x_m] &(5.8)\\\\
    \\dot x_m &= A x_m + B_2 u_{bl} + B_2\\pi(s)[\\psi_2^{1T}\\bar e_{sy}] + B_z z_{cmd}
        + L e_y &(5.9)\\\\
    e_{sy} &= R^{-1} S e_y,\\; \\bar u_{bl} = \\tfrac{1}{\\pi(s)}u_{bl},\\;
        \\bar x_m = \\tfrac{a_1^1}{\\pi(s)}x_m,\\;
        \\bar e_{sy} = \\tfrac{a_1^1}{\\pi(s)}e_{sy} &(5.10),(5.11)\\\\
    \\dot\\Omega &= -\\Gamma_{\\psi_\\lambda}\\bar\\xi e_y^T S_2^T,\\;
    \\dot\\psi_2^1 = \\Gamma_{\\psi_m}\\bar e_{sy} e_y^T S_2^T &(5.25)

Implementation choices (documented, tested):

- (5.9) prints ``B_2 z_cmd``; it must be ``B_z z_cmd`` (dimension ``d`` command path of
  (5.3)); we use ``B_z``.
- The operator :math:`\\pi(s)` acting on a product of an adapted parameter and a filtered
  signal is realised without differentiating measured signals, by the product rule with
  the *known* rates: :math:`\\pi(s)[\\Omega^T\\bar\\xi] = a_1^1(\\dot\\Omega^T\\bar\\xi +
  \\Omega^T\\dot{\\bar\\xi}) + a_1^0\\Omega^T\\bar\\xi`, where :math:`\\dot\\Omega` is the
  right-hand side (5.25) (after projection / sigma-modification, if enabled) and
  :math:`\\dot{\\bar\\xi} = [\\dot{\\bar u}_{bl}; -\\dot x_m; -\\dot{\\bar x}_m]` uses the CRM
  right-hand side :math:`\\dot x_m` itself (which contains :math:`L e_y`). Hence ``u``
  depends on ``y`` directly: ``feedthrough = True``.
- :math:`\\bar e_{sy}` is ``p``-dimensional and :math:`\\psi_2^{1T}` is ``m x p`` as printed
  (its true value is :math:`[\\psi_2^{1*T}, 0]`, (5.21)).
- :math:`\\bar u_{bl}` and :math:`\\bar x_m`/ :math:`\\bar e_{sy}` use one first-order state per
  signal entry (``chi_u``, ``chi_x``, ``chi_e``; ``\\bar x_m = a_1^1 chi_x``).

The error model (5.23)/(5.24), :math:`\\dot e_{mx} = A^*_{L^*}e_{mx} + B_2^{1*}(\\Lambda^*
\\tilde\\Omega^T\\bar\\xi - \\tilde\\psi_2^{1T}\\bar e_{sy})`, :math:`e_y = C e_{mx}` with
:math:`e_{mx} = e_x - B_2 a_1^1(\\Lambda^*\\tilde\\Omega^T\\bar\\xi
- \\tilde\\psi_2^{1T}\\bar e_{sy} - \\Lambda^*\\bar\\Psi_1^{*T} x_m)` (Lemma 3.3, (3.18); the
thesis only writes :math:`e_x + B_2[\\cdot]`; the :math:`\\bar\\Psi_1^*` term is there because it
enters (5.22) through :math:`B_2^{1*}` directly, not through :math:`B_2\\pi(s)`), is verified
on closed-loop trajectories in ``tests/controller/test_rt_rd2.py``.

Examples
--------
>>> from vfa.controller.plants.vfa_plant import corrected_5_31
>>> from vfa.controller.design.rd2 import design_rd2
>>> law = rd2_law(GainSchedule.fixed(law_matrices_from_record(design_rd2(corrected_5_31()))))
>>> law.parameter_components, law.feedthrough
(('Omega', 'psi'), True)
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from vfa.model.layout import Layout

from .adaptation import parameter_rate
from .config import RD2Config, config_options
from .filters import FirstOrderFilter
from .gains import law_matrices_from_record  # noqa: F401  (doctest)
from .law import Law, LawSymbols
from .names import law_names
from .schedule import GainSchedule

__all__ = ["rd2_law", "crm_rhs_5_9"]


def crm_rhs_5_9(M: dict, x_m, u_bl, pi_psi_e, z_cmd, e_y):
    """(5.9): :math:`A x_m + B_2 u_{bl} + B_2\\pi(s)[\\psi_2^{1T}\\bar e_{sy}] + B_z z_{cmd}
    + L e_y` (``pi_psi_e`` is the already evaluated :math:`\\pi(s)[\\cdot]`)."""
    return (ca.mtimes(M["A"], x_m) + ca.mtimes(M["B"], u_bl + pi_psi_e)
            + ca.mtimes(M["Bz"], z_cmd) + ca.mtimes(M["L"], e_y))


def rd2_law(schedule: GainSchedule, config: RD2Config | None = None, names=None,
            Omega0=None, psi0=None) -> Law:
    """The rd2 law on the schedule's design points (module docstring)."""
    cfg = config or RD2Config()
    ref = schedule.reference
    if len(ref.coeffs) != 2:
        raise ValueError(f"rd2 needs filter coefficients (a_1^1, a_1^0), got {ref.coeffs}")
    if ref.S is None or ref.Rinv is None:
        raise ValueError("rd2 needs S (5.13) and R^-1 (5.14) in the design")
    n, m, p, d = ref.n, ref.m, ref.p, ref.d
    n_xi = m + 2 * n
    sym = LawSymbols(Layout.of([("w_z", d), ("x_m", n), ("chi_u", m), ("chi_x", n),
                                ("chi_e", p), ("Omega", (n_xi, m)), ("psi", (p, m))]), p, d)
    M = schedule.at(sym.sched)
    a1, a0 = M["coeffs"][0, 0], M["coeffs"][0, 1]
    flt = FirstOrderFilter(a1, a0)
    x_m, w_z = sym.part("x_m"), sym.part("w_z")
    chi_u, chi_x, chi_e = sym.part("chi_u"), sym.part("chi_x"), sym.part("chi_e")
    Om, psi = sym.part("Omega"), sym.part("psi")
    e_y = ca.vertcat(sym.y_p, w_z) - ca.mtimes(M["C"], x_m)                   # (5.10)
    e_sy = ca.mtimes(M["Rinv"], ca.mtimes(M["S"], e_y))                        # (5.10)
    u_bl = -ca.mtimes(M["K"], x_m)                                             # (5.6)
    d_chi_u, d_chi_x, d_chi_e = flt.rhs(chi_u, u_bl), flt.rhs(chi_x, x_m), flt.rhs(chi_e, e_sy)
    e_bar = a1 * chi_e                                                         # (5.11)
    xi = ca.vertcat(chi_u, -x_m, -a1 * chi_x)                                  # (5.8)
    v = ca.mtimes(M["S"][:m, :], e_y)
    d_Om = parameter_rate("Omega", Om, -ca.mtimes(xi, v.T), cfg.gamma_omega, cfg)   # (5.25)
    d_psi = parameter_rate("psi", psi, ca.mtimes(e_bar, v.T), cfg.gamma_psi, cfg)
    pi_psi_e = (a1 * (ca.mtimes(d_psi.T, e_bar) + ca.mtimes(psi.T, a1 * d_chi_e))
                + a0 * ca.mtimes(psi.T, e_bar))                                # product rule
    d_x_m = crm_rhs_5_9(M, x_m, u_bl, pi_psi_e, sym.zcmd, e_y)                # (5.9)
    d_xi = ca.vertcat(d_chi_u, -d_x_m, -a1 * d_chi_x)
    u = a1 * (ca.mtimes(d_Om.T, xi) + ca.mtimes(Om.T, d_xi)) + a0 * ca.mtimes(Om.T, xi)  # (5.7)
    rates = {"w_z": sym.z - sym.zcmd, "x_m": d_x_m, "chi_u": d_chi_u, "chi_x": d_chi_x,
             "chi_e": d_chi_e, "Omega": d_Om, "psi": d_psi}
    xc0 = sym.layout.pack({
        "Omega": np.vstack([np.eye(m), np.zeros((2 * n, m))]) if Omega0 is None else Omega0,
        "psi": np.zeros((p, m)) if psi0 is None else psi0}, fill_zero=True)
    return sym.law("rd2", rates, u, xc0=xc0, feedthrough=True, scheduled=schedule.scheduled,
                   schedule_hash=schedule.content_hash(),
                   parameter_components=("Omega", "psi"),
                   adaptive_components=("Omega", "psi"), config=cfg,
                   options=config_options(cfg), **law_names(ref, names))
