"""Relative-degree-three adaptive controller (6.50)-(6.66), high-order tuners (6.80)-(6.86),
sigma-modification (6.92).

Notation: :math:`\\pi(s) = \\pi_2^2(s) = a_2^2 s^2 + a_2^1 s + a_2^0`,
:math:`\\pi^1(s) = a_2^2 s + a_2^1`, :math:`\\pi^0 = a_2^2` (6.49) (``coeffs``);
:math:`B_3^2 = A B_3 a_2^2 + B_3 a_2^1` (6.60); :math:`F_3^2(w) = (B_3^2 s + B_3 a_2^0)[w]`,
:math:`F_3^3(w) = B_3\\pi(s)[w]` (6.59); ``y = [y_p; w_z]``, :math:`e_y = y - C x_m`.

.. math::

    u &= u_{bl} + u_{ad},\\quad u_{bl} = -K x_m &(6.50),(6.51)\\\\
    \\dot x_m &= A x_m + B_3 u_{bl} + B_z z_{cmd} + L e_y + F_L + F_{x_m} &(6.52)\\\\
    F_L &= F_3^2(\\psi_3^{1T}\\bar e^{[1]}) + F_3^3(\\psi_3^{1T}\\bar e^{[1][2]})
        + F_3^3(\\psi_3^{2T}\\bar e^{[2]}) &(6.57)\\\\
    F_{x_m} &= F_3^2(\\Lambda_\\phi\\bar\\omega^{[1]}) + F_3^3(\\psi_3^{1T}\\bar\\omega^{[1][2]})
        &(6.58)\\\\
    e_{sy} &= [I_m\\;0] R^{-1} S e_y,\\;
    \\bar e^{[1]} = \\tfrac{\\pi^1}{\\pi} e_{sy},\\; \\bar e^{[2]} = \\tfrac{\\pi^0}{\\pi}e_{sy},\\;
    \\bar e^{[1][2]} = \\tfrac{\\pi^0}{\\pi}\\, s[\\psi_3^{1T}\\bar e^{[1]}] &(6.61)\\\\
    e_{y^0} &= \\textstyle\\int_0^t L_p e_y\\,dt,\\; \\omega = s[\\Psi_1^T e_{y^0}],\\;
    \\bar\\omega^{[1]} = \\tfrac{\\pi^1}{\\pi}\\omega,\\;
    \\bar\\omega^{[1][2]} = \\tfrac{\\pi^0}{\\pi}\\, s[\\Lambda_\\phi\\bar\\omega^{[1]}] &(6.62)\\\\
    u &= \\pi(s)[\\Lambda^T\\bar u_{bl}^{[2]} - \\Psi_2^T\\bar x_m^{[1]} - \\Psi_3^T\\bar x_m^{[2]}]
        - U_{\\Psi_1} &(6.63),(6.66)\\\\
    U_{\\Psi_1} &= \\pi(s)[\\Psi_1^T(x_{mp} - e_{y^0})] + a_2^0\\Psi_1^T e_{y^0}
        = \\pi(s)[\\Psi_1^T x_{mp}] - \\pi^1(s)[\\omega] &(6.63),(E.52),(E.53)\\\\
    \\dot\\Omega' &= -\\Gamma\\bar\\xi e_y^T S_3^T\\mathrm{sign}(\\Lambda^*),\\;
    \\dot\\Phi' = -\\Gamma\\bar v e_y^T S_3^T\\; (-\\sigma\\Omega', -\\sigma\\Phi'
        \\text{ with (6.92)}) &(6.86)

with :math:`\\Omega^T = [\\Lambda^T, \\Psi_1^T, \\Psi_2^T, \\Psi_3^T]`,
:math:`\\bar\\xi = [\\bar u_{bl}^{[2]}; -x_{mp}; -\\bar x_m^{[1]}; -\\bar x_m^{[2]}]`,
:math:`\\Phi^T = [\\psi_3^{1T}, \\psi_3^{2T}, \\Lambda_\\phi]`,
:math:`\\bar v = [-(\\bar e^{[1]} + \\bar e^{[1][2]} + \\bar\\omega^{[1][2]});\\,
-\\bar e^{[2]};\\, -\\bar\\omega^{[1]}]`, and :math:`\\Omega, \\Phi` (with their first and second
derivatives) the outputs of the high-order tuners (:mod:`.tuner`) driven by
:math:`\\Omega', \\Phi'`.

Resulting error model (Lemma 6.9, (6.78), (E.54); verified numerically on closed-loop
trajectories in ``tests/controller/test_rt_rd3.py``):

.. math::

    \\dot e'' = A^*_{L^*} e''
        + B_3^{1*}(\\Lambda^*\\tilde\\Omega^T\\bar\\xi + \\tilde\\Phi^T\\bar v),
    \\qquad e_y = C e''

with :math:`A^*_{L^*} = A^* - L^* C`, :math:`L^* = L + [B_3^{1*} - B_3^1,\\,0] R^{-1} S`,
:math:`\\Omega^{*T} = [\\Lambda^{*-1}, \\bar\\Psi_1^{*T}, \\bar\\Psi_2^{*T}, \\bar\\Psi_3^{*T}]`
((6.72)/(E.42): :math:`A^* - A = B_3^{1*}\\Lambda^*\\bar\\Psi_1^{*T} + B_3^{2*}\\Lambda^*
\\bar\\Psi_2^{*T} + B_3^{3*}\\Lambda^*\\bar\\Psi_3^{*T}`), :math:`\\Phi^{*T} = [\\psi_3^{1*T},
\\psi_3^{2*T}, \\Lambda^*]` ((6.71): :math:`B_3^{1*} - B_3^1 = B_3^{2*}\\psi_3^{1*T} +
B_3^{3*}\\psi_3^{2*T}`).

**Choices where the thesis is ambiguous or inconsistent** (each one is exercised by the
error-model test):

1. *Two different Lambdas.* :math:`\\Lambda` in :math:`\\Omega` estimates
   :math:`\\Lambda^{*-1}` (as in rd1/rd2), the :math:`\\Lambda` of (6.58)/(6.62)/(6.79) inside
   :math:`\\Phi` estimates :math:`\\Lambda^*` itself; we name the latter ``Lambda_phi``.
2. *Sign of the* :math:`e_{y^0}` *terms.* (E.14)/(E.51) use
   :math:`\\Psi_1^T\\dot x_m = \\Psi_1^T(A x_m - L e_y)`, but the CRM (6.52) has
   :math:`+L e_y`. With the CRM as printed, the correction enters ``u`` as
   :math:`+\\pi^1(s)[\\omega]` (not :math:`-`, (E.53)) and :math:`F_{x_m}` enters the CRM
   with ``+`` (not ``-``, (6.52)); :math:`\\bar v` then carries :math:`-\\bar\\omega^{[1][2]},
   -\\bar\\omega^{[1]}` where (6.79) has ``+`` (the two slips cancel in the thesis' algebra).
3. *Accessible part of* :math:`\\ddot x_m`. (6.64) approximates it by
   :math:`A^2 x_m + A B_z z_{cmd} + B_z\\dot z_{cmd} - A L e_y`, dropping
   :math:`A(F_L + F_{x_m})` and :math:`A B_3 u_{bl}`. We use the exact accessible part
   :math:`\\Psi_1^T(\\ddot x_m - L\\dot e_y) = \\Psi_1^T A\\dot x_m` (valid because
   :math:`\\Psi_1^T B_3 = \\Psi_1^T A B_3 = \\Psi_1^T B_z = 0`, checked at construction);
   :math:`\\dot z_{cmd}` is then not needed (:math:`\\Psi_1^T B_z = 0`, :math:`A B_z = 0`).
4. *Tuner derivatives.* (6.82) holds only for :math:`g \\equiv 1`; the exact derivatives of
   the tuner outputs are used (:mod:`.tuner`), :math:`\\dot\\Omega = g X_2`,
   :math:`\\ddot\\Omega = \\dot g X_2 + g^2 (A_h D)_2`, incl. :math:`\\dot g = 2\\mu\\bar\\xi^T
   \\dot{\\bar\\xi}` (which needs :math:`\\dot x_m`: no circularity since :math:`\\dot x_m`
   only needs :math:`\\Phi, \\dot\\Phi, \\ddot\\Phi` and :math:`\\Omega, \\dot\\Omega`).
   :math:`g(\\cdot;\\mu)` is one scalar per tuner (whole :math:`\\bar\\xi` resp. :math:`\\bar v`).
5. *Which derivatives go where.* Every :math:`\\pi(s)[P^T w]` is expanded by the product
   rule :math:`a_2^2(\\ddot P^T w + 2\\dot P^T\\dot w + P^T\\ddot w) + a_2^1(\\dot P^T w +
   P^T\\dot w) + a_2^0 P^T w` with :math:`P, \\dot P, \\ddot P` from the tuner and
   :math:`w, \\dot w, \\ddot w` from the filter states (:mod:`.filters`); the second derivative
   of a ``[1]`` signal uses the filter input's derivative (e.g. :math:`\\ddot{\\bar x}_m^{[1]}
   = \\dot x_m - a_2^0\\dot\\chi_x`). :math:`F_3^2` needs only first derivatives.
6. *Non-square plants.* :math:`\\bar B_3^1 = [B_3^1, B_{s1}]` (pseudo-inputs of relative
   degree one, D2's design), so :math:`L^* - L` lies in the range of :math:`B_3^{2*}, B_3^{3*}`
   only through the first ``m`` entries of :math:`R^{-1}Se_y`: :math:`e_{sy}` is
   ``m``-dimensional and :math:`\\psi_3^{1}, \\psi_3^{2}` are ``m x m`` (the printed
   :math:`e_{sy} = R^{-1}Se_y` is ``p``-dimensional, which does not fit
   :math:`\\psi_3^{1T}\\in\\mathbb{R}^{m\\times m}` when ``p > m``). :math:`F_L` uses
   :math:`B_3` only.
7. *Structure.* :math:`\\Psi_1` is stored on its support only (``n_p x m``, (6.65)), so
   :math:`\\bar\\xi \\in \\mathbb{R}^{m + n_p + 2n}` instead of :math:`m + 3n`; only the ``n_p``
   rows of :math:`e_{y^0}` that :math:`\\Psi_1^T` sees are integrated.
8. :math:`\\bar x_m^{[1]}, \\bar x_m^{[2]}` share one filter of ``2n`` states;
   :math:`\\bar e^{[1]}, \\bar e^{[2]}` one of ``2m``.
9. *Known zeros (option* ``known_wz_zero`` *, default off).* The true
   :math:`\\bar\\Psi_2^*, \\bar\\Psi_3^*` vanish on the integral errors ``w_z`` (the ``w_z``
   columns of :math:`A^* - A` are zero); with the option the corresponding rows of
   :math:`\\Omega'` are not adapted. Without it :math:`|\\bar\\xi|^2` is dominated by the
   (large, slowly growing) integral-error estimates, and with ``mu = 0`` (tuner without
   normalisation, no Theorem 6.2 guarantee) the loop gain :math:`\\gamma|\\bar\\xi|^2`
   destabilises the adaptive loop even when the plant equals the model.
10. *Leak on* :math:`e_{y^0}` *(option* ``ey0_leak`` *= lambda, default 0 = (6.62)).*
    :math:`\\dot e_{y^0} = L_p e_y - \\lambda e_{y^0}`; :math:`\\omega`, the rates of
    :math:`x_{mp} - e_{y^0}` in :math:`U_{\\Psi_1}` use this derivative, so the error model
    (6.78) stays exact. With a persistent :math:`e_y` (nonlinear plant, unmatched
    uncertainty) the pure integral :math:`e_{y^0}` drifts without bound (VFA: ~0.3 ft/s per s on
    the V row) and multiplies :math:`\\dot\\Psi_1, \\ddot\\Psi_1` in ``u``.

11. *Normalised tuner as the theorem states it.* ``mu_xi, mu_nu`` default to (6.84), taken
    from the design (the largest over the schedule's points) and scaled by the law's
    adaptation gain over the design's (:func:`tuner_mu`; :math:`\\mu\\propto\\gamma`). With
    ``mu > 0`` the time scale ``g = 1 + mu |w|^2`` is a held state (``g_Omega``, ``g_Phi``)
    set from :math:`\\bar\\xi, \\bar v` once per integration step by the law's ``sample``
    (both are functions of the controller state only), and the tuner states are declared an
    exponential group: the closed loop integrates :math:`\\dot D = g A_h D` exactly for any
    ``g`` (:func:`vfa.model.integrate.etdrk4`). ``u`` uses the derivatives of (6.80) with the
    time-varying ``g`` (choice 4), so as :math:`h \\to 0` the implemented law is the
    continuous-time law with exact derivatives; the held ``g`` is an :math:`O(h\\dot g)`
    discretisation (:mod:`.tuner`). ``mu = 0``: ``g = 1``, no held state, classical RK4.

Examples
--------
>>> from vfa.controller.plants.vfa_plant import corrected_6_89
>>> from vfa.controller.design.rd3 import design_rd3
>>> law = rd3_law(GainSchedule.fixed(law_matrices_from_record(design_rd3(corrected_6_89()))))
>>> law.held_components, law.n_xc, law.integrator_counts()["total"]
(('g_Omega', 'g_Phi'), 294, 292)
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from vfa.model.layout import Layout

from .adaptation import parameter_rate, sign_matrix
from .config import RD3Config, config_options
from .filters import SecondOrderFilter
from .gains import LawMatrices, law_matrices_from_record  # noqa: F401  (doctest)
from .law import ExponentialGroup, Law, LawSymbols
from .names import law_names
from .schedule import GainSchedule
from .tuner import HighOrderTuner

__all__ = ["rd3_law", "product_pi", "rd3_layout", "tuner_mu"]


def product_pi(cf, P, dP, ddP, w, dw, ddw):
    """:math:`\\pi(s)[P^T w]` by the product rule (choice 5 of the module docstring)."""
    a2, a1, a0 = cf
    return (a2 * (ca.mtimes(ddP.T, w) + 2.0 * ca.mtimes(dP.T, dw) + ca.mtimes(P.T, ddw))
            + a1 * (ca.mtimes(dP.T, w) + ca.mtimes(P.T, dw)) + a0 * ca.mtimes(P.T, w))


def f32_6_59(B32, B3, a0, w, dw):
    """:math:`F_3^2(w) = B_3^2\\dot w + B_3 a_2^0 w` (6.59)."""
    return ca.mtimes(B32, dw) + a0 * ca.mtimes(B3, w)


def rd3_layout(n: int, m: int, d: int, n_p: int, held: tuple[str, ...] = ()) -> Layout:
    """State components of the rd3 law (choices 7, 8, 11 of the module docstring);
    ``held``: the tuner time scales ``g_Omega``, ``g_Phi`` that are present (``mu > 0``)."""
    n_xi, n_v = m + n_p + 2 * n, 3 * m
    return Layout.of([
        ("w_z", d), ("x_m", n),
        ("chi_u", (2, m)), ("chi_x", (2, n)), ("chi_e", (2, m)), ("chi_e12", (2, m)),
        ("e_y0", n_p), ("chi_w", (2, m)), ("chi_w12", (2, m)),
        ("Omega_p", (n_xi, m)), ("X1d_Omega", (n_xi, m)), ("X2_Omega", (n_xi, m)),
        ("Phi_p", (n_v, m)), ("X1d_Phi", (n_v, m)), ("X2_Phi", (n_v, m)),
        *((h, 1) for h in held),
    ])


def tuner_mu(schedule: GainSchedule, cfg: RD3Config, missing: str = "raise"
             ) -> dict[str, float]:
    """``mu_xi, mu_nu`` of the law: the configured values, or (6.84) from the design points
    (the largest over the schedule) scaled to the law's adaptation gains (choice 11):
    :math:`\\mu \\propto 1/\\delta \\propto \\gamma` in (6.84), and the design evaluated it
    at its own ``gamma``. A design without a finite (6.84) value raises (``missing =
    "raise"``) or gives 0 (``"zero"``: the general rd-r law, ``rdr.py`` choice d)."""
    if missing not in ("raise", "zero"):
        raise ValueError(f"missing must be 'raise' or 'zero', got {missing!r}")
    out = {}
    for key, gamma in (("mu_xi", cfg.gamma_omega), ("mu_nu", cfg.gamma_phi)):
        given = getattr(cfg, key)
        if given is not None:
            out[key] = float(given)
            continue
        if not cfg.adapt or gamma == 0.0:
            out[key] = 0.0
            continue
        exs = [p.extras or {} for p in schedule.points]
        if any(ex.get(key) is None or not ex.get("gamma") for ex in exs):
            if missing == "zero":
                out[key] = 0.0
                continue
            raise ValueError(f"(6.84): the design has no {key} / gamma to scale; give "
                             f"{key} explicitly")
        vals = [float(ex[key]) * gamma / float(ex["gamma"]) for ex in exs]
        if not all(np.isfinite(vals)):
            if missing == "zero":
                out[key] = 0.0
                continue
            raise ValueError(f"(6.84): {key} is infinite (lambda_Q <= 0 in (6.85) at some "
                             "design point); give it explicitly")
        out[key] = max(vals)
    return out


def _check_structure(ref: LawMatrices) -> None:
    """Assumption 6.5 / (6.65): B_3, A B_3 and B_z vanish on the support of Psi_1."""
    if len(ref.coeffs) != 3:
        raise ValueError(f"rd3 needs filter coefficients (a_2^2, a_2^1, a_2^0), got "
                         f"{ref.coeffs}")
    if ref.S is None or ref.Rinv is None:
        raise ValueError("rd3 needs S (6.53) and R^-1 (6.54) in the design")
    B3, n_p = ref.B, ref.n_p
    AB3 = ref.A @ B3
    scale = max(1.0, float(np.abs(B3).max()), float(np.abs(AB3).max()))
    if (np.abs(B3[:n_p]).max() > 1e-12 * scale or np.abs(AB3[:n_p]).max() > 1e-12 * scale
            or np.abs(ref.Bz[:n_p]).max() > 0):
        raise ValueError("Assumption 6.5 / (6.65) structure violated: B_3, A B_3 and B_z must"
                         " vanish on the x_p rows (the support of Psi_1)")


def rd3_law(schedule: GainSchedule, config: RD3Config | None = None, names=None,
            Omega0=None, Phi0=None) -> Law:
    """The rd3 law on the schedule's design points (module docstring)."""
    cfg = config or RD3Config()
    ref = schedule.reference
    _check_structure(ref)
    n, m, p, d, n_p = ref.n, ref.m, ref.p, ref.d, ref.n_p
    mu = tuner_mu(schedule, cfg)
    held = tuple(h for h, k in (("g_Omega", "mu_xi"), ("g_Phi", "mu_nu")) if mu[k] > 0)
    constant = _constant_filter(schedule)
    if held and constant is None:
        raise ValueError("rd3 with a normalised tuner (mu > 0) needs the same pi(s) at every "
                         "design point (one constant A_h for the exponential step)")
    sym = LawSymbols(rd3_layout(n, m, d, n_p, held), p, d)
    M = schedule.at(sym.sched)
    if constant is not None:
        M["coeffs"] = ca.DM(constant).T
    rates, u, tuners = _rd3_equations(sym, M, cfg, (n, m, d, n_p), mu["mu_xi"], mu["mu_nu"])
    n_xi = m + n_p + 2 * n
    om0 = np.vstack([np.eye(m), np.zeros((n_xi - m, m))]) if Omega0 is None else Omega0
    ph0 = np.vstack([np.zeros((2 * m, m)), np.eye(m)]) if Phi0 is None else Phi0
    xc0 = sym.layout.pack({"Omega_p": om0, "Phi_p": ph0, **{h: 1.0 for h in held}},
                          fill_zero=True)
    A_h = HighOrderTuner(*ref.coeffs).A_h
    groups = tuple(ExponentialGroup((f"X1d_{w}", f"X2_{w}"), A_h, f"g_{w}")
                   for w in ("Omega", "Phi") if f"g_{w}" in held)
    sample = (sym.sample("rd3_sample", {h: tuners[h][0].gain(tuners[h][1]) for h in held})
              if held else None)
    return sym.law("rd3", rates, u, xc0=xc0, feedthrough=True, scheduled=schedule.scheduled,
                   schedule_hash=schedule.content_hash(),
                   parameter_components=(("Omega_p", "X1d_Omega"), ("Phi_p", "X1d_Phi")),
                   adaptive_components=("Omega_p", "X1d_Omega", "X2_Omega", "Phi_p",
                                        "X1d_Phi", "X2_Phi"),
                   held_components=held, sample=sample, exponential=groups,
                   config=cfg, options={**config_options(cfg), **mu}, **law_names(ref, names))


def _constant_filter(schedule: GainSchedule) -> tuple[float, ...] | None:
    """The coefficients of :math:`\\pi_2^2(s)` if every design point has the same ones
    (then they enter as constants), else None."""
    ref = tuple(float(c) for c in schedule.reference.coeffs)
    same = all(tuple(float(c) for c in p.coeffs) == ref for p in schedule.points)
    return ref if same else None


@dataclass
class _Ctx:
    """Symbols, matrices and helpers shared by the steps of one rd3 evaluation."""

    sym: LawSymbols
    M: dict
    cfg: RD3Config
    n: int
    m: int
    d: int
    n_p: int
    flt: SecondOrderFilter
    tO: HighOrderTuner
    tP: HighOrderTuner

    @property
    def cf(self):
        return self.flt.a2, self.flt.a1, self.flt.a0

    @property
    def n_xi(self) -> int:
        return self.m + self.n_p + 2 * self.n

    def omega_block(self, P, key: str):
        """Rows of ``Lambda, Psi1, Psi2, Psi3`` in :math:`\\Omega` (choice 7)."""
        m, n_p, n = self.m, self.n_p, self.n
        a, b = {"Lambda": (0, m), "Psi1": (m, m + n_p), "Psi2": (m + n_p, m + n_p + n),
                "Psi3": (m + n_p + n, self.n_xi)}[key]
        return P[a:b, :]

    def phi_block(self, P, key: str):
        """Rows of ``psi1, psi2, Lambda_phi^T`` in :math:`\\Phi`."""
        a, b = {"psi1": (0, self.m), "psi2": (self.m, 2 * self.m),
                "LphT": (2 * self.m, 3 * self.m)}[key]
        return P[a:b, :]


def _rd3_equations(sym: LawSymbols, M: dict, cfg: RD3Config, dims, mu_xi: float,
                   mu_nu: float):
    """Rates of every state component, ``u`` of (6.50)-(6.66), (6.80)-(6.86), and the
    sampled tuner time scales (6.83) (``g_Omega``, ``g_Phi``; choice 11)."""
    n, m, d, n_p = dims
    cf = tuple(M["coeffs"][0, j] for j in range(3))
    c = _Ctx(sym, M, cfg, n, m, d, n_p, SecondOrderFilter(*cf), HighOrderTuner(*cf, mu_xi),
             HighOrderTuner(*cf, mu_nu))
    x_m, w_z = sym.part("x_m"), sym.part("w_z")
    e_y = ca.vertcat(sym.y_p, w_z) - ca.mtimes(M["C"], x_m)                 # (6.61)
    e_sy = ca.mtimes(M["Rinv"], ca.mtimes(M["S"], e_y))[:m]                  # choice 6
    u_bl = -ca.mtimes(M["K"], x_m)                                          # (6.51)
    base = _filtered_baseline(c, u_bl, x_m)
    om = _tuner_output(c, "Omega", None)
    err = _error_signals(c, e_y, e_sy, om)
    ph = _tuner_output(c, "Phi", c.tP.gain_rate(err["v"], err["v_d"]))
    ph.update({k: tuple(c.phi_block(Q, k) for Q in ph["vals"]) for k in ("psi1", "psi2",
                                                                         "LphT")})
    d_x_m, rec = _crm_6_52(c, x_m, u_bl, e_y, err, ph)
    om["dd"] = _omega_second_derivative(c, base, om, d_x_m)
    u = _control_6_63(c, base, om, err, x_m, d_x_m)
    rates = {"w_z": sym.z - sym.zcmd, "x_m": d_x_m, **_filter_rates(c, u_bl, x_m, e_sy, err, rec),
             **_adaptive_laws_6_86(c, base["xi"], err["v"], e_y, om, ph)}
    for h in ("g_Omega", "g_Phi"):
        if h in sym.layout.names:
            rates[h] = ca.SX(0.0)
    tuners = {"g_Omega": (c.tO, base["xi"]), "g_Phi": (c.tP, err["v"])}
    return rates, u, tuners


def _filtered_baseline(c: _Ctx, u_bl, x_m) -> dict:
    """(6.66), (6.79): :math:`\\bar u_{bl}^{[2]}` (and two derivatives),
    :math:`\\bar x_m^{[1]}, \\bar x_m^{[2]}` and the regressor :math:`\\bar\\xi`."""
    flt, cu, cx = c.flt, c.sym.part("chi_u"), c.sym.part("chi_x")
    ub = (*flt.rows(cu), flt.chi_ddot(cu, u_bl))
    xb1 = (flt.out1(cx), flt.out1_d1(cx, x_m))
    xb2 = (flt.out2(cx), flt.out2_d1(cx), flt.out2_d2(cx, x_m))
    xi = ca.vertcat(ub[0], -x_m[: c.n_p], -xb1[0], -xb2[0])
    return {"ub": ub, "xb1": xb1, "xb2": xb2, "xi": xi}


def _tuner_output(c: _Ctx, which: str, g_dot) -> dict:
    """(6.80)-(6.83) for :math:`\\Omega` or :math:`\\Phi`: the tuner output and its exact
    derivatives, ``g`` the held time scale (choices 4, 11); ``g_dot = None``: the second
    derivative is left to :func:`_omega_second_derivative`."""
    part = c.sym.part
    tun = c.tO if which == "Omega" else c.tP
    D1, X2, P = part(f"X1d_{which}"), part(f"X2_{which}"), part(f"{which}_p")
    g = part(f"g_{which}") if f"g_{which}" in c.sym.layout.names else ca.SX(1.0)
    vals = tun.derivatives(D1, X2, P, g, ca.SX(0.0) if g_dot is None else g_dot)
    return {"g": g, "D1": D1, "X2": X2, "P": P, "vals": vals, "v": vals[0], "d": vals[1],
            "dd": vals[2]}


def _omega_second_derivative(c: _Ctx, base: dict, om: dict, d_x_m):
    """:math:`\\ddot\\Omega` (choices 4, 5): :math:`\\dot g` needs
    :math:`\\dot{\\bar\\xi}`, hence :math:`\\dot x_m`."""
    xi_d = ca.vertcat(base["ub"][1], -d_x_m[: c.n_p], -base["xb1"][1], -base["xb2"][1])
    return c.tO.derivatives(om["D1"], om["X2"], om["P"], om["g"],
                            c.tO.gain_rate(base["xi"], xi_d))[2]


def _error_signals(c: _Ctx, e_y, e_sy, om: dict) -> dict:
    """(6.61), (6.62): :math:`e_{y^0}` and :math:`\\omega = s[\\Psi_1^T e_{y^0}]`, the
    filtered errors :math:`\\bar e^{[1]}, \\bar e^{[2]}`, :math:`\\bar\\omega^{[1]}` and the
    regressor :math:`\\bar v` with its derivative."""
    flt, sym, cfg = c.flt, c.sym, c.cfg
    e_y0 = sym.part("e_y0")
    de_y0 = ca.mtimes(c.M["L"][: c.n_p, :], e_y) - cfg.ey0_leak * e_y0       # choice 10
    omega = (ca.mtimes(c.omega_block(om["d"], "Psi1").T, e_y0)
             + ca.mtimes(c.omega_block(om["v"], "Psi1").T, de_y0))
    ce, ce12 = sym.part("chi_e"), sym.part("chi_e12")
    cw, cw12 = sym.part("chi_w"), sym.part("chi_w12")
    e1 = (flt.out1(ce), flt.out1_d1(ce, e_sy))
    e2 = (flt.out2(ce), flt.out2_d1(ce), flt.out2_d2(ce, e_sy))
    e12 = (flt.out2(ce12), flt.out2_d1(ce12))
    w1 = (flt.out1(cw), flt.out1_d1(cw, omega))
    w12 = (flt.out2(cw12), flt.out2_d1(cw12))
    v = ca.vertcat(-(e1[0] + e12[0] + w12[0]), -e2[0], -w1[0])              # (6.79)
    v_d = ca.vertcat(-(e1[1] + e12[1] + w12[1]), -e2[1], -w1[1])
    return {"e_y0": e_y0, "de_y0": de_y0, "omega": omega, "e1": e1, "e2": e2, "e12": e12,
            "w1": w1, "w12": w12, "v": v, "v_d": v_d}


def _crm_6_52(c: _Ctx, x_m, u_bl, e_y, err: dict, ph: dict):
    """(6.52), (6.57), (6.58): the CRM with :math:`F_L, F_{x_m}`; also the derivatives of
    the recursive signals :math:`s[\\psi_3^{1T}\\bar e^{[1]}]`, :math:`s[\\Lambda_\\phi
    \\bar\\omega^{[1]}]` that drive their filters."""
    flt, M, cf = c.flt, c.M, c.cf
    A, B3 = M["A"], M["B"]
    B32 = ca.mtimes(A, B3) * cf[0] + B3 * cf[1]                            # (6.60)
    psi1, psi2, LphT = ph["psi1"], ph["psi2"], ph["LphT"]
    e1, w1 = err["e1"], err["w1"]
    s1 = ca.mtimes(psi1[0].T, e1[0])
    s1_d = ca.mtimes(psi1[1].T, e1[0]) + ca.mtimes(psi1[0].T, e1[1])
    e12 = (*err["e12"], flt.out2_d2(c.sym.part("chi_e12"), s1_d))
    s2 = ca.mtimes(LphT[0].T, w1[0])
    s2_d = ca.mtimes(LphT[1].T, w1[0]) + ca.mtimes(LphT[0].T, w1[1])
    w12 = (*err["w12"], flt.out2_d2(c.sym.part("chi_w12"), s2_d))
    F_L = (f32_6_59(B32, B3, cf[2], s1, s1_d) + ca.mtimes(B3, product_pi(cf, *psi1, *e12))
           + ca.mtimes(B3, product_pi(cf, *psi2, *err["e2"])))              # (6.57)
    F_xm = f32_6_59(B32, B3, cf[2], s2, s2_d) + ca.mtimes(B3, product_pi(cf, *psi1, *w12))
    d_x_m = (ca.mtimes(A, x_m) + ca.mtimes(B3, u_bl) + ca.mtimes(M["Bz"], c.sym.zcmd)
             + ca.mtimes(M["L"], e_y) + F_L + F_xm)
    return d_x_m, {"s1_d": s1_d, "s2_d": s2_d}


def _control_6_63(c: _Ctx, base: dict, om: dict, err: dict, x_m, d_x_m):
    """(6.63), (6.66): :math:`u`, with :math:`U_{\\Psi_1}` on :math:`x_{mp} - e_{y^0}` and
    the exact accessible second derivative (choices 3, 4, 10)."""
    cf, n_p = c.cf, c.n_p
    a2, a1, a0 = cf

    def ob(key):
        return tuple(c.omega_block(P, key) for P in (om["v"], om["d"], om["dd"]))

    xb1 = (*base["xb1"], c.flt.out1_d2(c.sym.part("chi_x"), d_x_m))
    x_mp, e_y0, de_y0 = x_m[:n_p], err["e_y0"], err["de_y0"]
    r0, r1 = x_mp - e_y0, d_x_m[:n_p] - de_y0
    r2 = ca.mtimes(c.M["A"][:n_p, :], d_x_m) + c.cfg.ey0_leak * de_y0
    P1, dP1, ddP1 = ob("Psi1")
    U_psi1 = (a2 * (ca.mtimes(ddP1.T, r0) + 2.0 * ca.mtimes(dP1.T, r1) + ca.mtimes(P1.T, r2))
              + a1 * (ca.mtimes(dP1.T, r0) + ca.mtimes(P1.T, r1)) + a0 * ca.mtimes(P1.T, x_mp))
    return (product_pi(cf, *ob("Lambda"), *base["ub"]) - product_pi(cf, *ob("Psi2"), *xb1)
            - product_pi(cf, *ob("Psi3"), *base["xb2"]) - U_psi1)


def _filter_rates(c: _Ctx, u_bl, x_m, e_sy, err: dict, rec: dict) -> dict:
    """Rates of the zero-adding filters (6.61), (6.62), (6.66) and of :math:`e_{y^0}`."""
    flt, part = c.flt, c.sym.part
    return {"chi_u": flt.rhs(part("chi_u"), u_bl), "chi_x": flt.rhs(part("chi_x"), x_m),
            "chi_e": flt.rhs(part("chi_e"), e_sy), "chi_e12": flt.rhs(part("chi_e12"), rec["s1_d"]),
            "e_y0": err["de_y0"], "chi_w": flt.rhs(part("chi_w"), err["omega"]),
            "chi_w12": flt.rhs(part("chi_w12"), rec["s2_d"])}


def _adaptive_laws_6_86(c: _Ctx, xi, v, e_y, om: dict, ph: dict) -> dict:
    """(6.86) with projection / sigma-modification (6.92), and the tuners (6.80)."""
    m, n, n_p, d, cfg = c.m, c.n, c.n_p, c.d, c.cfg
    vS = ca.mtimes(c.M["S"][:m, :], e_y)
    d_OmP = parameter_rate("Omega", om["P"], -ca.mtimes(ca.mtimes(xi, vS.T),
                                                        sign_matrix(cfg, m)),
                           cfg.gamma_omega, cfg)
    if cfg.known_wz_zero:  # choice 9: the Psi2/Psi3 rows on w_z (last d states of x_m) held
        keep = np.ones((c.n_xi, m))
        keep[np.r_[m + n_p + n - d: m + n_p + n, m + n_p + 2 * n - d: c.n_xi]] = 0.0
        d_OmP = d_OmP * ca.DM(keep)
    d_PhP = parameter_rate("Phi", ph["P"], -ca.mtimes(v, vS.T), cfg.gamma_phi, cfg)
    dD1O, dX2O = c.tO.rhs(om["D1"], om["X2"], d_OmP, om["g"])
    dD1P, dX2P = c.tP.rhs(ph["D1"], ph["X2"], d_PhP, ph["g"])
    return {"Omega_p": d_OmP, "X1d_Omega": dD1O, "X2_Omega": dX2O,
            "Phi_p": d_PhP, "X1d_Phi": dD1P, "X2_Phi": dX2P}
