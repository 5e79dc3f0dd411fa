"""Relative-degree-``r`` adaptive controller (7.8)-(7.17), one definition for any ``r >= 1``.

Notation (``controller/design/rd_operators.py``): :math:`\\pi(s) = \\pi_{r-1}^{r-1}(s) =
\\sum_{q=0}^{r-1} a_q s^q` (``coeffs = (a_{r-1}, ..., a_0)``, highest power first; ``r = 1``:
:math:`\\pi = 1`), :math:`\\pi^i(s) = \\sum_{j=0}^{i} a_{r-1-j} s^{i-j}` (degree ``i``, the
(6.49) reading of (7.5)), :math:`\\underline\\pi^i(s) = \\sum_{j=0}^{i} a_j s^j`, so that
:math:`\\pi = \\pi^{r-1-k} s^k + \\underline\\pi^{k-1}` (7.5);
:math:`B^i = \\pi^{r-i}(A) B` (7.2), :math:`F^i(x) = B^i x^{(i-1)} + B\\,\\underline
\\pi^{i-2}(s)[x]` (7.6), so that :math:`F^i(x) \\equiv B\\pi(s)[x]` and
:math:`B^{i*} w \\equiv B\\pi^{r-i}(s)[w]` in the error model (Lemma 3.3); filtered signals
:math:`\\bar w^{[i]} = \\tfrac{\\pi^{r-1-i}}{\\pi} w` (7.9), :math:`\\bar u_{bl} =
\\tfrac{1}{\\pi} u_{bl}`.

.. math::

    u &= \\pi(s)[\\Lambda^T\\bar u_{bl}] - \\sum_{k \\ge r-1}\\pi(s)[\\Psi_k^T\\bar x_m^{[k-1]}]
        - \\sum_{k=1}^{r-2}\\big(\\pi(s)[\\Psi_k^T\\bar\\xi_a^{[k-1]}]
        + \\underline\\pi^{k-1}(s)[\\Psi_k^T\\bar z^{[k-1]}]\\big) &(7.14)\\\\
    \\dot x_m &= A x_m + B u_{bl} + B_z z_{cmd} + L e_y + F_L + F_{x_m} &(6.52)\\\\
    F_L &= \\sum_{j=1}^{r-1} T(1+j, \\psi_j, e_{sy}),\\quad
    F_{x_m} = \\sum_{k=1}^{r-2} T(k+1, \\Lambda_\\phi, \\omega_k) &(7.12),(7.13)\\\\
    T(i, \\phi, w) &= F^i(\\phi^T\\bar w^{[i-1]})
        + \\sum_{j=1}^{r-i} T\\big(i+j, \\psi_j, s^{i-1}[\\phi^T\\bar w^{[i-1]}]\\big) &(7.8),(7.10)

with :math:`e_y = [y_p; w_z] - C x_m`, :math:`e_{sy} = [I\\;0]R^{-1}Se_y` (``m`` rows, rd3
choice 6; ``full_esy``: all ``p`` rows, rd2), :math:`\\omega_k = s^k[\\Psi_k^T
\\bar z^{[k-1]}]`, and the *accessible split* of the plant-state estimate
:math:`x_{mp} = \\xi_a + z_1` ((7.15)-(7.17) made exact): a chain of ``r - 2`` integrators

.. math::

    \\dot z_l = (A^{l-1})_p (L e_y + F) + z_{l+1},\\; z_{r-1} \\equiv 0,\\qquad
    \\xi_a^{(j)} = (A^j)_p x_m - z_{j+1}\\;(j \\le r-2),\\quad
    \\xi_a^{(r-1)} = (A^{r-2})_p\\dot x_m

(exact because :math:`(A^q B)_p = 0` for :math:`q \\le r-2` and :math:`(A^q B_z)_p = 0`:
Assumption 7.5 / (6.65) with the actuator states between ``x_p`` and ``w_z``, checked at
construction). :math:`\\xi_a` has ``r - 1`` accessible derivatives, :math:`z_1` one; the
part of :math:`\\pi(s)[\\Psi_k^T\\bar z^{[k-1]}]` that needs more,
:math:`\\pi^{r-1-k}(s)[\\omega_k] \\equiv B^{(k+1)*}\\Lambda^*\\omega_k`, is the one the CRM
removes with :math:`F_{x_m}` (the ``e_y0`` of rd3 is :math:`z_1`). Parameters:
:math:`\\Omega^T = [\\Lambda^T, \\Psi_1^T, ..., \\Psi_r^T]` (:math:`\\Psi_k` on the ``n_p``
plant states for ``k <= r - 2``, on all ``n`` states otherwise), regressor
:math:`\\bar\\xi = [\\bar u_{bl}; -\\bar x^{[0]}; ...; -\\bar x^{[r-1]}]`;
:math:`\\Phi^T = [\\psi_1^T, ..., \\psi_{r-1}^T, \\Lambda_\\phi]` (``Lambda_phi`` for
``r >= 3``), regressor :math:`\\bar v` = minus the sum of the :math:`\\bar w^{[i-1]}` each
block multiplies in the tree. Adaptive laws (6.86) with projection / sigma-modification
(:mod:`.adaptation`): :math:`\\dot\\Omega' = -\\Gamma\\bar\\xi e_y^TS_m^T\\mathrm{sign}
(\\Lambda^*)`, :math:`\\dot\\Phi' = -\\Gamma\\bar v e_y^TS_m^T`; for ``r >= 3``
:math:`\\Omega, \\Phi` are the outputs of the order ``r - 1`` high-order tuners
(:class:`~.rdr_filters.TunerR`, (6.80)-(6.83) generalised), for ``r <= 2`` the parameters themselves
(chapters 4, 5: :math:`\\pi(s)` has order <= 1 and :math:`\\dot\\Omega` is the law's rate).
Every :math:`\\pi(s)[P^Tw]` is expanded by the product rule with the tuner's and the
filters' exact derivatives (rd3 choice 5).

Error model (same steps as Lemma 6.9): :math:`\\dot e'' = A^*_{L^*}e'' + B^{1*}(\\Lambda^*
\\tilde\\Omega^T\\bar\\xi + \\tilde\\Phi^T\\bar v)`, :math:`e_y = Ce''` with
:math:`A^* - A = \\sum_k B^{k*}\\Lambda^*\\bar\\Psi_k^{*T}` ((6.72) for any ``r``) and
:math:`B^{1*} - B^1 = \\sum_{j} B^{(1+j)*}\\psi_j^{*T}` (Lemma 7.1).

**Reduction** (tested in ``tests/controller/test_rt_rdr.py``): ``r = 3`` is rd3 term by term
(same components and order of the tuner/parameter blocks; filters named alike, map
:func:`~.rdr_layout.rd3_component_map`); ``r = 2`` is rd2 with ``full_esy=True``; ``r = 1``
is rd1 with ``regressor="x"`` (``Omega = [Lambda; Theta]``, one projection key ``Omega`` instead of
``Theta``/``Lambda``, one gain).

**Choices beyond rd3** (``r >= 4``): (a) the thesis' (7.14)-(7.17) split only ``L e_y``
(like the printed (6.64)); the chain above also carries :math:`(A^{l-1})_p F`, without which
:math:`\\dot F` (inaccessible) would enter :math:`\\xi_a^{(r-1)}`; (b) with ``mu > 0`` the tuner
output derivatives use the exact :math:`\\dot g` and :math:`g^{(l)} = 0` for ``l >= 2``
(:math:`\\ddot g` needs :math:`\\ddot x_{mp}`, i.e. :math:`\\dot e_y`: not accessible);
(c) ``ey0_leak`` only for ``r <= 3`` (a leak on a chain of ``r - 2 >= 2`` integrators
breaks the split); (d) ``mu`` defaults to (6.84) when the design carries it (rd3 tables),
else 0 (``design_rd`` for general ``r`` does not compute (6.84)). With ``mu = 0`` the
adaptive loop is *not* covered by Theorem 6.2: linearised at its ideal equilibrium it is
unstable once :math:`\\gamma|\\bar\\xi|^2` passes a threshold (the order ``r - 1`` tuner's lag
on the SPR error model; ``r <= 2`` have no tuner), measured in
``tests/controller/test_rt_rdr.py`` (``test_mu_zero_tuner_destabilises_the_ideal_equilibrium``).

Examples
--------
>>> from vfa.controller.design.rd_general import design_rd
>>> from vfa.controller.runtime.rdr_layout import dims_of, rdr_integrator_formula
>>> from vfa.controller.plants.plant_families import actuated_family
>>> d = design_rd(actuated_family(3, seed=0), 4)
>>> law = rdr_law(GainSchedule.fixed(law_matrices_from_record(d)))
>>> law.kind, law.integrator_counts()["total"] == rdr_integrator_formula(4, **dims_of(d))
('rd4', True)
"""

from __future__ import annotations

import numpy as np

from .config import RDrConfig, config_options
from .gains import LawMatrices, law_matrices_from_record  # noqa: F401  (doctest)
from .law import ExponentialGroup, Law, LawSymbols
from .names import law_names
from .rd3 import _constant_filter, tuner_mu
from .rdr_equations import RdrEquations
from .rdr_layout import is_tuned, n_error_rows, psi_rows, rdr_layout
from .schedule import GainSchedule

__all__ = ["rdr_law", "make_rdr_builder"]


def _check_structure(ref: LawMatrices, r: int) -> None:
    """(6.65) / Assumption 7.5: ``A^q B`` (``q <= r - 2``) and ``B_z`` vanish on ``x_p``."""
    if len(ref.coeffs) != max(r, 1) and not (r == 1 and ref.coeffs == ()):
        raise ValueError(f"rd{r} needs {r} filter coefficients (a_{r - 1}^{r - 1}..a_{r - 1}^0)"
                         f", got {ref.coeffs}")
    if ref.S is None or (r >= 2 and ref.Rinv is None):
        raise ValueError(f"rd{r} needs S and R^-1 in the design")
    if r < 3:
        return
    n_p, Q = ref.n_p, ref.B
    for q in range(r - 1):
        scale = max(1.0, float(np.abs(Q).max()))
        if np.abs(Q[:n_p]).max() > 1e-12 * scale:
            raise ValueError(f"Assumption 7.5 / (6.65) structure violated: A^{q} B must vanish "
                             f"on the x_p rows (the support of Psi_1..Psi_{r - 2}) for rd{r}")
        Q = ref.A @ Q
    if np.abs(ref.Bz[:n_p]).max() > 0:
        raise ValueError("B_z must vanish on the x_p rows")


def rdr_law(schedule: GainSchedule, config: RDrConfig | None = None, names=None,
            Omega0=None, Phi0=None, *, r: int | None = None) -> Law:
    """The relative-degree-``r`` law (module docstring); ``r`` defaults to the design's
    (``len(coeffs)``, 1 for a design without filter coefficients)."""
    cfg = config or RDrConfig()
    ref = schedule.reference
    r = int(r if r is not None else max(len(ref.coeffs), 1))
    if r < 1:
        raise ValueError(f"relative degree must be >= 1, got {r}")
    _check_structure(ref, r)
    if cfg.ey0_leak and r != 3:
        raise ValueError(f"ey0_leak is defined for r = 3 only (choice c), got r = {r}")
    n, m, p, d, n_p = ref.n, ref.m, ref.p, ref.d, ref.n_p
    n_e = n_error_rows(ref, cfg)
    mu = tuner_mu(schedule, cfg, missing="zero") if is_tuned(r) else {"mu_xi": 0.0, "mu_nu": 0.0}
    held = tuple(h for h, k in (("g_Omega", "mu_xi"), ("g_Phi", "mu_nu")) if mu[k] > 0)
    constant = _constant_filter(schedule)
    if is_tuned(r) and constant is None:
        raise ValueError(f"rd{r} needs the same pi(s) at every design point (one constant "
                         "tuner A_h)")
    sym = LawSymbols(rdr_layout(r, n, m, d, n_p, n_e, held), p, d)
    M = schedule.at(sym.sched)
    if r == 1:
        cf = (1.0,)
    elif constant is not None:
        cf = constant
    else:
        cf = tuple(M["coeffs"][0, j] for j in range(r))
    eq = RdrEquations(sym, M, cfg, r, (n, m, d, n_p, n_e), cf, mu)
    rates, u = eq.build()
    sizes = psi_rows(r, n, n_p)
    n_xi, n_v = m + sum(sizes), (r - 1) * n_e + (m if r >= 3 else 0)
    om0 = np.vstack([np.eye(m), np.zeros((n_xi - m, m))]) if Omega0 is None else Omega0
    ph0 = (np.vstack([np.zeros((n_v - m, m)), np.eye(m)]) if r >= 3 else np.zeros((n_v, m))) \
        if Phi0 is None else Phi0
    if is_tuned(r):
        init = {"Omega_p": om0, "Phi_p": ph0, **{h: 1.0 for h in held}}
        Dn = [f"X{i}{'d' if i == 1 else ''}" for i in range(1, r)]
        params = (("Omega_p", "X1d_Omega"), ("Phi_p", "X1d_Phi"))
        adaptive = tuple(c for w in ("Omega", "Phi") for c in (f"{w}_p", *(f"{x}_{w}" for x in Dn)))
        groups = tuple(ExponentialGroup(tuple(f"{x}_{w}" for x in Dn), eq.tuners[w].A_h, f"g_{w}")
                       for w in ("Omega", "Phi") if f"g_{w}" in held)
        sample = (sym.sample(f"rd{r}_sample", {f"g_{w}": eq.tuners[w].gain(eq.regressor[w])
                                               for w in ("Omega", "Phi") if f"g_{w}" in held})
                  if held else None)
    else:
        init = {"Omega": om0, **({"Phi": ph0} if n_v else {})}
        params = ("Omega", "Phi") if n_v else ("Omega",)
        adaptive = params
        groups, sample = (), None
    xc0 = sym.layout.pack(init, fill_zero=True)
    return sym.law(f"rd{r}", rates, u, xc0=xc0, feedthrough=r >= 2,
                   scheduled=schedule.scheduled, schedule_hash=schedule.content_hash(),
                   parameter_components=params, adaptive_components=adaptive,
                   held_components=held, sample=sample, exponential=groups, config=cfg,
                   options={**config_options(cfg), **mu, "r": r}, **law_names(ref, names))


def make_rdr_builder(r: int):
    """``build(schedule, config, names, **initial)`` of the kind ``rd<r>`` (registry)."""
    def build(schedule, config=None, names=None, Omega0=None, Phi0=None):
        got = max(len(schedule.reference.coeffs), 1)
        if got != r:
            raise ValueError(f"rd{r} needs a relative-degree-{r} design ({r} filter "
                             f"coefficients), got one with r = {got}")
        return rdr_law(schedule, config, names, Omega0, Phi0, r=r)
    build.__name__ = f"rd{r}_general_law"
    build.__doc__ = f"The general law (:func:`rdr_law`) with r = {r}."
    return build
