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
(:class:`TunerR`, (6.80)-(6.83) generalised), for ``r <= 2`` the parameters themselves
(chapters 4, 5: :math:`\\pi(s)` has order <= 1 and :math:`\\dot\\Omega` is the law's rate).
Every :math:`\\pi(s)[P^Tw]` is expanded by the product rule with the tuner's and the
filters' exact derivatives (rd3 choice 5).

Error model (same steps as Lemma 6.9): :math:`\\dot e'' = A^*_{L^*}e'' + B^{1*}(\\Lambda^*
\\tilde\\Omega^T\\bar\\xi + \\tilde\\Phi^T\\bar v)`, :math:`e_y = Ce''` with
:math:`A^* - A = \\sum_k B^{k*}\\Lambda^*\\bar\\Psi_k^{*T}` ((6.72) for any ``r``) and
:math:`B^{1*} - B^1 = \\sum_{j} B^{(1+j)*}\\psi_j^{*T}` (Lemma 7.1).

**Reduction** (tested in ``tests/controller/test_rt_rdr.py``): ``r = 3`` is rd3 term by term
(same components and order of the tuner/parameter blocks; filters named alike, map
:func:`rd3_component_map`); ``r = 2`` is rd2 with ``full_esy=True``; ``r = 1`` is rd1 with
``regressor="x"`` (``Omega = [Lambda; Theta]``, one projection key ``Omega`` instead of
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
>>> from vfa.controller.plants.plant_families import actuated_family
>>> d = design_rd(actuated_family(3, seed=0), 4)
>>> law = rdr_law(GainSchedule.fixed(law_matrices_from_record(d)))
>>> law.kind, law.integrator_counts()["total"] == rdr_integrator_formula(4, **dims_of(d))
('rd4', True)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import comb

import casadi as ca
import numpy as np
from vfa.model.layout import Layout

from .adaptation import parameter_rate, sign_matrix
from .config import RDrConfig, config_options
from .gains import LawMatrices, law_matrices_from_record  # noqa: F401  (doctest)
from .law import ExponentialGroup, Law, LawSymbols
from .names import law_names
from .rd3 import _constant_filter, tuner_mu
from .schedule import GainSchedule

__all__ = ["rdr_law", "make_rdr_builder", "rdr_layout", "rdr_integrator_formula",
           "classical_integrator_formula", "dims_of", "TunerR", "PiFilter",
           "rd3_component_map"]


# -- polynomials (coefficients by power: c[q] multiplies s^q) ----------------------------
def _a(cf, q: int):
    """:math:`a_q` of :math:`\\pi(s)` from ``cf = (a_{r-1}, ..., a_0)``."""
    return cf[len(cf) - 1 - q]


def pi_upper(cf, i: int) -> list:
    """:math:`\\pi^i(s)` by power (degree ``i``): coefficient of :math:`s^q` is
    :math:`a_{r-1-i+q}`."""
    r1 = len(cf) - 1
    return [_a(cf, r1 - i + q) for q in range(i + 1)]


def pi_lower(cf, i: int) -> list:
    """:math:`\\underline\\pi^i(s) = \\sum_{j \\le i} a_j s^j` by power (empty for i < 0)."""
    return [_a(cf, q) for q in range(i + 1)]


def product_derivs(P: list, w: list, poly: list):
    """:math:`\\mathrm{poly}(s)[P^T w]` by the product rule; ``P[l]``, ``w[l]`` the
    ``l``-th derivatives."""
    out = 0
    for q, c in enumerate(poly):
        if isinstance(c, (int, float)) and c == 0:
            continue
        term = 0
        for j in range(q + 1):
            term = term + comb(q, j) * ca.mtimes(P[j].T, w[q - j])
        out = out + c * term
    return out


def product_k(P: list, w: list, k: int):
    """``k``-th derivative of :math:`P^T w` (Leibniz)."""
    return sum((comb(k, j) * ca.mtimes(P[j].T, w[k - j]) for j in range(k + 1)),
               ca.SX.zeros(P[0].shape[1], w[0].shape[1]))


@dataclass(frozen=True)
class PiFilter:
    """``1/pi(s)`` of order ``N = r - 1``: state ``X`` (``(N, k)``, rows
    :math:`\\chi, \\dot\\chi, ..., \\chi^{(N-1)}`), outputs ``num(s)/pi(s) w``.

    Examples
    --------
    >>> import casadi as ca
    >>> f = PiFilter((1.0, 3.0, 3.0, 1.0))   # (s + 1)^3
    >>> X = ca.SX.sym("X", 3, 1)
    >>> ca.Function("r", [X], [f.rhs(X, ca.SX(1.0))])([0, 0, 0]).full().ravel().tolist()
    [0.0, 0.0, 1.0]
    """

    cf: tuple

    @property
    def N(self) -> int:
        return len(self.cf) - 1

    def chis(self, X, w: list, J: int) -> list:
        """:math:`\\chi^{(0..J)}`; :math:`\\chi^{(N+l)}` needs ``w[l]``."""
        N, cf = self.N, self.cf
        ch = [X[j, :].T for j in range(N)]
        for j in range(N, J + 1):
            l = j - N
            ch.append((w[l] - sum(_a(cf, q) * ch[q + l] for q in range(N))) / _a(cf, N))
        return ch

    def out(self, X, w: list, num: list, J: int) -> list:
        """Derivatives ``0..J`` of ``num(s)/pi(s) w`` (``num`` by power)."""
        ch = self.chis(X, w, len(num) - 1 + J)
        return [sum(c * ch[q + j] for q, c in enumerate(num)) for j in range(J + 1)]

    def rhs(self, X, w):
        """:math:`\\frac{d}{dt}X`."""
        ch = self.chis(X, [w], self.N)
        return ca.horzcat(*ch[1:]).T


@dataclass(frozen=True)
class TunerR:
    """Element-wise order-``N`` high-order tuner (6.80)-(6.83), ``N = r - 1``, in deviation
    coordinates :math:`D = X - [\\omega'; 0; ...]` (:mod:`.tuner`):

    .. math::

        \\dot D_i = g D_{i+1} - \\delta_{i1}\\dot\\omega'\\;(i < N),\\quad
        \\dot D_N = g (A_h D)_N,\\quad \\omega = \\omega' + D_1,

    :math:`A_h` the companion matrix of :math:`\\pi(s)/a_{r-1}` (unit DC gain). The output
    derivatives :math:`\\omega^{(l)} = \\sum_i c_{l,i}(g, \\dot g, ...) D_i` come from Lie
    derivatives of a template (exact for time-varying ``g``; ``N = 2`` is :mod:`.tuner`).
    """

    cf: tuple
    mu: float = 0.0
    _coef: ca.Function = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.mu >= 0:
            raise ValueError(f"high-order tuner needs mu >= 0, got {self.mu}")
        N = len(self.cf) - 1
        D, G = ca.SX.sym("D", N), ca.SX.sym("G", N)
        aN = float(_a(self.cf, N))
        last = -sum(float(_a(self.cf, q)) / aN * D[q] for q in range(N))
        fD = ca.vertcat(*[G[0] * D[i + 1] for i in range(N - 1)], G[0] * last)
        fG = ca.vertcat(G[1:], ca.SX(0.0)) if G.numel() > 1 else ca.SX(0.0)
        z, fz = ca.vertcat(D, G), ca.vertcat(fD, fG)
        e, rows = D[0], []
        for _ in range(N):
            e = ca.jtimes(e, z, fz)
            rows.append(ca.jacobian(e, D))
        object.__setattr__(self, "_coef", ca.Function("tuner_coef", [G], [ca.vertcat(*rows)]))

    @property
    def N(self) -> int:
        return len(self.cf) - 1

    @property
    def A_h(self) -> np.ndarray:
        """Companion matrix of :math:`\\pi(s)/a_{r-1}` (the exponential group's ``A``)."""
        N = self.N
        A = np.diag(np.ones(N - 1), 1) if N > 1 else np.zeros((1, 1))
        A[-1, :] = [-float(_a(self.cf, q)) / float(_a(self.cf, N)) for q in range(N)]
        return A

    def gain(self, w):
        """:math:`g = 1 + \\mu w^T w` (6.83)."""
        return 1.0 + self.mu * ca.dot(w, w) if self.mu else ca.SX(1.0)

    def gain_rate(self, w, w_dot):
        """:math:`\\dot g = 2\\mu w^T\\dot w`."""
        return 2.0 * self.mu * ca.dot(w, w_dot) if self.mu else ca.SX(0.0)

    def rhs(self, D: list, target_rate, g) -> list:
        """Rates of the blocks ``D_1..D_N``."""
        N, aN = self.N, _a(self.cf, self.N)
        last = -sum(_a(self.cf, q) / aN * D[q] for q in range(N))
        rates = [g * D[i + 1] for i in range(N - 1)] + [g * last]
        rates[0] = rates[0] - target_rate
        return rates

    def derivatives(self, D: list, target, gders: list) -> list:
        """``[omega, omega', ..., omega^(N)]``; ``gders = [g, g', ...]`` (missing = 0)."""
        N = self.N
        G = list(gders) + [ca.SX(0.0)] * max(0, N - len(gders))
        C = self._coef(ca.vertcat(*G[:N]))
        out = [target + D[0]]
        for l in range(N):
            out.append(sum(C[l, i] * D[i] for i in range(N)))
        return out


# -- structure and dimensions ------------------------------------------------------------
def _n_e(ref: LawMatrices, cfg: RDrConfig) -> int:
    return ref.p if cfg.full_esy else ref.m


def _psi_rows(r: int, n: int, n_p: int) -> list[int]:
    """Rows of ``Psi_1..Psi_r`` in ``Omega``: ``n_p`` for ``k <= r - 2``, ``n`` else."""
    return [n_p if k <= r - 2 else n for k in range(1, r + 1)]


@dataclass
class _Node:
    """One term ``T(i, phi, w)`` of the recursion; ``filt``: filter of ``w``."""

    i: int
    phi: str
    filt: str
    child: str | None = None


def _tree(r: int) -> tuple[list[tuple[str, str, int]], list[_Node]]:
    """Signal filters ``(name, kind, dim-key)`` and the nodes of :math:`F_L, F_{x_m}`
    (depth first, parents first)."""
    filters, nodes = [], []

    def grow(i, phi, filt):
        nd = _Node(i, phi, filt)
        nodes.append(nd)
        if i < r:
            nd.child = f"{filt}{i - 1}{i}"
            filters.append((nd.child, "child", "m"))
            for j in range(1, r - i + 1):
                grow(i + j, f"psi{j}", nd.child)

    if r >= 2:
        filters.append(("chi_e", "e_sy", "e"))
        for j in range(1, r):
            grow(1 + j, f"psi{j}", "chi_e")
    for k in range(1, r - 1):
        name = "chi_w" if k == 1 else f"chi_w{k}"
        filters.append((name, f"omega{k}", "m"))
        grow(k + 1, "Lambda_phi", name)
    return filters, nodes


def _tuned(r: int) -> bool:
    return r >= 3


def rdr_layout(r: int, n: int, m: int, d: int, n_p: int, n_e: int,
               held: tuple[str, ...] = ()) -> Layout:
    """State components of the rd-``r`` law (module docstring)."""
    N = r - 1
    n_xi = m + sum(_psi_rows(r, n, n_p))
    n_v = (r - 1) * n_e + (m if r >= 3 else 0)
    dims = {"e": n_e, "m": m}
    parts: list = [("w_z", d), ("x_m", n)]
    if r >= 2:
        parts += [("chi_u", (N, m)), ("chi_x", (N, n))]
    if r >= 4:
        parts += [("chi_xa", (N, n_p)), ("chi_z1", (N, n_p))]
    filters, _ = _tree(r)
    order = ["chi_e", "chi_e12"]
    named = {f[0]: f for f in filters}
    for nm in order:
        if nm in named:
            parts.append((nm, (N, dims[named[nm][2]])))
    if r >= 3:
        parts.append(("e_y0", n_p))
        parts += [(f"e_y0_{l}", n_p) for l in range(2, r - 1)]
    for nm, _, key in filters:
        if nm not in order:
            parts.append((nm, (N, dims[key])))
    if _tuned(r):
        for w, rows in (("Omega", n_xi), ("Phi", n_v)):
            parts.append((f"{w}_p", (rows, m)))
            parts += [(f"X{i}{'d' if i == 1 else ''}_{w}", (rows, m)) for i in range(1, r)]
    else:
        parts.append(("Omega", (n_xi, m)))
        if n_v:
            parts.append(("Phi", (n_v, m)))
    parts += [(h, 1) for h in held]
    return Layout.of(parts)


def dims_of(record) -> dict[str, int]:
    """``n, m, p, d, n_p`` of a design record as the law sees them."""
    M = law_matrices_from_record(record)
    return {"n": M.n, "m": M.m, "p": M.p, "d": M.d, "n_p": M.n_p}


def rdr_integrator_formula(r: int, n: int, m: int, p: int, d: int, n_p: int,
                           full_esy: bool = False) -> int:
    """Integrators of the rd-``r`` law (held time scales excluded), closed form:

    ``r = 1``: :math:`d + n + m(m + n)`; ``r = 2``: :math:`d + n + (m + n) + n_e + m(m + 2n)
    + m n_e`; ``r >= 3``:

    .. math::

        d + n + (r-1)(m + n) + [r \\ge 4]\\,2(r-1)n_p + (r-2)n_p + (r-1)n_e
        + (r-1)m\\,(r-2) + 2(r-1)m(2^{r-2}-1) + r m n_\\xi + r m n_v

    with :math:`n_\\xi = m + (r-2)n_p + 2n`, :math:`n_v = (r-1)n_e + m`, :math:`n_e = m`
    (``p`` with ``full_esy``). ``r = 3`` gives rd3's ``d + n + n_p + 2(n + 5m) + 3m(m + n_p
    + 2n) + 9m^2``.

    Examples
    --------
    >>> rdr_integrator_formula(3, n=12, m=2, p=3, d=2, n_p=6)
    292
    """
    n_e = p if full_esy else m
    if r == 1:
        return d + n + m * (m + n)
    if r == 2:
        return d + n + (m + n) + n_e + m * (m + 2 * n) + m * n_e
    n_xi = m + (r - 2) * n_p + 2 * n
    n_v = (r - 1) * n_e + m
    return (d + n + (r - 1) * (m + n) + (2 * (r - 1) * n_p if r >= 4 else 0) + (r - 2) * n_p
            + (r - 1) * n_e + (r - 1) * m * (r - 2) + 2 * (r - 1) * m * (2 ** (r - 2) - 1)
            + r * m * n_xi + r * m * n_v)


def classical_integrator_formula(r: int, n: int, m: int, p: int) -> int:
    """An order-of-magnitude classical count (output-feedback MRAC, [14] of the thesis;
    Table 6.1's classical column is not derived in the thesis): two filter banks of order
    ``nu - 1`` (``nu = n``) on the ``m`` inputs and ``p`` outputs, the parameters
    :math:`n_\theta = m(2(\nu-1)m + p + m)`, and an order ``r - 1`` augmented-error filter
    on every parameter's regressor entry:

    .. math::

        N_c = (\nu - 1)(m + p) + r\\,n_\theta

    It grows like :math:`r n m^2`; the thesis' law (:func:`rdr_integrator_formula`) like
    :math:`r m n` plus the tuners and the :math:`2^{r}` recursion filters.

    Examples
    --------
    >>> classical_integrator_formula(1, n=6, m=2, p=2)
    68
    """
    nu = n
    n_theta = m * (2 * (nu - 1) * m + p + m)
    return (nu - 1) * (m + p) + n_theta * r


def rd3_component_map(r: int = 3) -> dict[str, str]:
    """Component of the rd-3 law (general) -> component of :func:`vfa.controller.runtime
    .rd3.rd3_law` (identical names; the map documents it and is checked by the tests)."""
    if r != 3:
        raise ValueError("the rd3 map is for r = 3")
    names = ["w_z", "x_m", "chi_u", "chi_x", "chi_e", "chi_e12", "e_y0", "chi_w", "chi_w12",
             "Omega_p", "X1d_Omega", "X2_Omega", "Phi_p", "X1d_Phi", "X2_Phi"]
    return {k: k for k in names}


# -- the law -------------------------------------------------------------------------------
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
    n_e = _n_e(ref, cfg)
    mu = tuner_mu(schedule, cfg, missing="zero") if _tuned(r) else {"mu_xi": 0.0, "mu_nu": 0.0}
    held = tuple(h for h, k in (("g_Omega", "mu_xi"), ("g_Phi", "mu_nu")) if mu[k] > 0)
    constant = _constant_filter(schedule)
    if _tuned(r) and constant is None:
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
    eq = _Equations(sym, M, cfg, r, (n, m, d, n_p, n_e), cf, mu)
    rates, u = eq.build()
    sizes = _psi_rows(r, n, n_p)
    n_xi, n_v = m + sum(sizes), (r - 1) * n_e + (m if r >= 3 else 0)
    om0 = np.vstack([np.eye(m), np.zeros((n_xi - m, m))]) if Omega0 is None else Omega0
    ph0 = (np.vstack([np.zeros((n_v - m, m)), np.eye(m)]) if r >= 3 else np.zeros((n_v, m))) \
        if Phi0 is None else Phi0
    if _tuned(r):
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


class _Equations:
    """The steps of one evaluation (module docstring), in dependency order."""

    def __init__(self, sym, M, cfg, r, dims, cf, mu):
        self.sym, self.M, self.cfg, self.r, self.cf = sym, M, cfg, r, cf
        self.n, self.m, self.d, self.n_p, self.n_e = dims
        self.flt = PiFilter(cf) if r >= 2 else None
        self.tuners = ({"Omega": TunerR(cf, mu["mu_xi"]), "Phi": TunerR(cf, mu["mu_nu"])}
                       if _tuned(r) else {})
        self.regressor: dict = {}
        self.rows = _psi_rows(r, self.n, self.n_p)

    # -- helpers --
    def part(self, k):
        return self.sym.part(k)

    def omega_block(self, P, k: int):
        """Rows of ``Psi_k`` (``k = 0``: ``Lambda``) in ``Omega``."""
        if k == 0:
            return P[: self.m, :]
        a = self.m + sum(self.rows[: k - 1])
        return P[a: a + self.rows[k - 1], :]

    def phi_block(self, P, key: str):
        if key == "Lambda_phi":
            return P[(self.r - 1) * self.n_e:, :]
        j = int(key[3:])
        return P[(j - 1) * self.n_e: j * self.n_e, :]

    def Apow(self, j):
        out = ca.SX.eye(self.n)
        for _ in range(j):
            out = ca.mtimes(self.M["A"], out)
        return out

    def Bpath(self, i):
        """:math:`B^i = \\pi^{r-i}(A)B` (7.2)."""
        poly = pi_upper(self.cf, self.r - i)
        return sum((c * ca.mtimes(self.Apow(q), self.M["B"]) for q, c in enumerate(poly)),
                   ca.SX.zeros(self.n, self.m))

    def F_op(self, i, x: list):
        """:math:`F^i(x) = B^i x^{(i-1)} + B\\underline\\pi^{i-2}(s)[x]` (7.6)."""
        out = ca.mtimes(self.Bpath(i), x[i - 1])
        for q, c in enumerate(pi_lower(self.cf, i - 2)):
            out = out + c * ca.mtimes(self.M["B"], x[q])
        return out

    def params(self, which: str, gd: list | None, rate=None) -> list:
        """``[P, P', ..., P^(r-1)]`` (tuner) or ``[P, rate]`` (``r <= 2``)."""
        if _tuned(self.r):
            D = [self.part(f"X{i}{'d' if i == 1 else ''}_{which}") for i in range(1, self.r)]
            return self.tuners[which].derivatives(D, self.part(f"{which}_p"), gd)
        P = self.part(which)
        return [P] if rate is None else [P, rate]

    def g(self, which):
        name = f"g_{which}"
        return self.part(name) if name in self.sym.layout.names else ca.SX(1.0)

    # -- the law --
    def build(self):
        sym, M, r, m, n_p = self.sym, self.M, self.r, self.m, self.n_p
        x_m, w_z = self.part("x_m"), self.part("w_z")
        e_y = ca.vertcat(sym.y_p, w_z) - ca.mtimes(M["C"], x_m)
        e_sy = ca.mtimes(M["Rinv"], ca.mtimes(M["S"], e_y))[: self.n_e] if r >= 2 else None
        u_bl = -ca.mtimes(M["K"], x_m)
        vS = ca.mtimes(M["S"][:m, :], e_y)
        Le = ca.mtimes(M["L"], e_y)
        self.e_y, self.vS = e_y, vS
        rates: dict = {"w_z": sym.z - sym.zcmd}
        # accessible split of x_mp (r >= 3)
        lam = self.cfg.ey0_leak
        if r >= 3:
            z = [self.part("e_y0")] + [self.part(f"e_y0_{l}") for l in range(2, r - 1)] \
                + [ca.SX.zeros(n_p, 1)]
            xa = [x_m[:n_p] - z[0]]
            for j in range(1, r - 1):
                xa.append(ca.mtimes(self.Apow(j)[:n_p, :], x_m) - z[j]
                          + (lam * z[0] if j == 1 else 0))
            dz1 = Le[:n_p] + z[1] - lam * z[0]
            z1d = [z[0], dz1]
            d_xmp = ca.mtimes(M["A"][:n_p, :], x_m) + Le[:n_p]     # B, Bz, F vanish on x_p
        # regressor xi_bar (value, derivative)
        blocks = self._xi_blocks(u_bl, x_m, xa if r >= 3 else None, z1d if r >= 3 else None,
                                 d_xmp if r >= 3 else None)
        xi = ca.vertcat(blocks["u"][0], *[-b[0] for b in blocks["psi"]])
        self.regressor["Omega"] = xi
        if _tuned(r):
            xi_d = ca.vertcat(blocks["u"][1], *[-b[1] for b in blocks["psi"]])
            om = self.params("Omega", [self.g("Omega"),
                                       self.tuners["Omega"].gain_rate(xi, xi_d)])
        else:
            d_Om = self._omega_rate(xi)
            om = self.params("Omega", None, d_Om if r == 2 else None)
        # root signals: e_sy and omega_k = s^k[Psi_k^T zbar^[k-1]]
        roots: dict = {}
        if r >= 2:
            roots["chi_e"] = [e_sy]
        for k in range(1, r - 1):
            Pk = [self.omega_block(P, k) for P in om]
            zb = z1d if k == 1 else self.flt.out(self.part("chi_z1"), z1d,
                                                 pi_upper(self.cf, r - k), k)
            roots["chi_w" if k == 1 else f"chi_w{k}"] = [product_k(Pk, zb, k)]
        filters, nodes = _tree(r)
        # Phi regressor v_bar (value, derivative): from the filter states and root values
        vbar = self._v_bar(nodes, roots)
        if vbar is not None:
            self.regressor["Phi"] = vbar[0]
            if _tuned(r):
                ph = self.params("Phi", [self.g("Phi"),
                                         self.tuners["Phi"].gain_rate(vbar[0], vbar[1])])
            else:
                d_Ph = self._phi_rate(vbar[0])
                ph = self.params("Phi", None, d_Ph)
        # the recursion (7.8): F_L + F_xm, child signals
        F = ca.SX.zeros(self.n, 1)
        sig = dict(roots)
        for nd in nodes:
            P = [self.phi_block(Q, nd.phi) for Q in ph]
            wb = self.flt.out(self.part(nd.filt), sig[nd.filt], pi_upper(self.cf, r - nd.i),
                              nd.i - 1)
            x = [product_k(P, wb, q) for q in range(nd.i)]
            F = F + self.F_op(nd.i, x)
            if nd.child is not None:
                sig[nd.child] = [x[nd.i - 1]]
        d_x_m = (ca.mtimes(M["A"], x_m) + ca.mtimes(M["B"], u_bl)
                 + ca.mtimes(M["Bz"], sym.zcmd) + Le + F)
        rates["x_m"] = d_x_m
        # tuner second-and-higher derivatives are already in om/ph; u (7.14)
        u = self._control(om, blocks, u_bl, x_m, d_x_m, xa if r >= 3 else None,
                          z1d if r >= 3 else None, lam, dz1 if r >= 3 else None)
        # filters and the e_y0 chain
        if r >= 2:
            rates["chi_u"] = self.flt.rhs(self.part("chi_u"), u_bl)
            rates["chi_x"] = self.flt.rhs(self.part("chi_x"), x_m)
            for nm, _, _ in filters:
                rates[nm] = self.flt.rhs(self.part(nm), sig[nm][0])
        if r >= 3:
            rates["e_y0"] = dz1
            for l in range(2, r - 1):
                w_l = ca.mtimes(self.Apow(l - 1)[:n_p, :], Le + F)
                rates[f"e_y0_{l}"] = w_l + z[l]
        if r >= 4:
            rates["chi_xa"] = self.flt.rhs(self.part("chi_xa"), xa[0])
            rates["chi_z1"] = self.flt.rhs(self.part("chi_z1"), z[0])
        # adaptive laws (6.86) and tuners
        if _tuned(r):
            for w, reg, rate_fn in (("Omega", xi, self._omega_rate),
                                    ("Phi", self.regressor["Phi"], self._phi_rate)):
                tr = rate_fn(reg)
                D = [self.part(f"X{i}{'d' if i == 1 else ''}_{w}") for i in range(1, r)]
                rates[f"{w}_p"] = tr
                for i, v in enumerate(self.tuners[w].rhs(D, tr, self.g(w)), start=1):
                    rates[f"X{i}{'d' if i == 1 else ''}_{w}"] = v
            for h in ("g_Omega", "g_Phi"):
                if h in sym.layout.names:
                    rates[h] = ca.SX(0.0)
        else:
            rates["Omega"] = d_Om
            if vbar is not None:
                rates["Phi"] = d_Ph
        return rates, u

    def _omega_rate(self, xi):
        cfg, m = self.cfg, self.m
        rate = parameter_rate("Omega", self.part("Omega_p" if _tuned(self.r) else "Omega"),
                              -ca.mtimes(ca.mtimes(xi, self.vS.T), sign_matrix(cfg, m)),
                              cfg.gamma_omega, cfg)
        if cfg.known_wz_zero:   # rd3 choice 9: full-n Psi_k rows on w_z held
            keep = np.ones((xi.numel(), m))
            a = m
            for rows in self.rows:
                if rows == self.n:
                    keep[a + self.n - self.d: a + self.n] = 0.0
                a += rows
            rate = rate * ca.DM(keep)
        return rate

    def _phi_rate(self, v):
        P = self.part("Phi_p" if _tuned(self.r) else "Phi")
        return parameter_rate("Phi", P, -ca.mtimes(v, self.vS.T), self.cfg.gamma_phi, self.cfg)

    def _xi_blocks(self, u_bl, x_m, xa, z1d, d_xmp) -> dict:
        """``(value, derivative)`` of each block of :math:`\\bar\\xi`; the derivative of a
        block that needs :math:`\\dot x_m` (``r <= 2``) is left None (not needed: no tuner)."""
        r, flt, cf = self.r, self.flt, self.cf
        if r == 1:
            return {"u": (u_bl, None), "psi": [(x_m, None)]}
        out = {"u": tuple(flt.out(self.part("chi_u"), [u_bl], [1.0], 1)), "psi": []}
        for k in range(1, r + 1):
            if k == 1 and r <= 2:
                out["psi"].append((x_m, None))
            elif k <= r - 2:
                if k == 1:
                    out["psi"].append((x_m[: self.n_p], d_xmp))
                else:
                    num = pi_upper(cf, r - k)
                    a = flt.out(self.part("chi_xa"), xa, num, 1)
                    e = flt.out(self.part("chi_z1"), z1d, num, 1)
                    out["psi"].append((a[0] + e[0], a[1] + e[1]))
            else:
                o = flt.out(self.part("chi_x"), [x_m], pi_upper(cf, r - k), 1)
                out["psi"].append((o[0], o[1]))
        return out

    def _v_bar(self, nodes, roots):
        """:math:`\\bar v` and its derivative (needs the root signals' values only)."""
        r = self.r
        if r < 2:
            return None
        keys = [f"psi{j}" for j in range(1, r)] + (["Lambda_phi"] if r >= 3 else [])
        val = {k: 0 for k in keys}
        der = {k: 0 for k in keys}
        for nd in nodes:
            w = roots.get(nd.filt, [None])
            J = 1 if _tuned(r) else 0
            o = self.flt.out(self.part(nd.filt), w, pi_upper(self.cf, r - nd.i), J)
            val[nd.phi] = val[nd.phi] + o[0]
            if J:
                der[nd.phi] = der[nd.phi] + o[1]
        v = ca.vertcat(*[-val[k] for k in keys])
        vd = ca.vertcat(*[-der[k] for k in keys]) if _tuned(r) else None
        return v, vd

    def _control(self, om, blocks, u_bl, x_m, d_x_m, xa, z1d, lam, dz1):
        """(7.14): ``u`` with the full derivatives (``r - 1`` of every filtered signal)."""
        r, cf, flt, n_p = self.r, self.cf, self.flt, self.n_p
        pi = pi_lower(cf, r - 1)
        R1 = r - 1
        if r == 1:
            return (ca.mtimes(self.omega_block(om[0], 0).T, u_bl)
                    - ca.mtimes(self.omega_block(om[0], 1).T, x_m))
        ub = flt.out(self.part("chi_u"), [u_bl], [1.0], R1)
        u = product_derivs([self.omega_block(P, 0) for P in om], ub, pi)
        for k in range(1, r + 1):
            Pk = [self.omega_block(P, k) for P in om]
            if k == 1 and r == 2:
                u = u - product_derivs(Pk, [x_m, d_x_m], pi)
            elif k <= r - 2:
                xa_full = list(xa) + [ca.mtimes(self.Apow(r - 2)[:n_p, :], d_x_m)
                                      + (lam * dz1 if r == 3 else 0)]
                if k == 1:
                    xb, zb = xa_full, z1d
                else:
                    num = pi_upper(cf, r - k)
                    xb = flt.out(self.part("chi_xa"), xa_full, num, R1)
                    zb = flt.out(self.part("chi_z1"), z1d, num, k - 1)
                u = u - product_derivs(Pk, xb, pi) - product_derivs(Pk, zb,
                                                                    pi_lower(cf, k - 1))
            else:
                xb = flt.out(self.part("chi_x"), [x_m, d_x_m], pi_upper(cf, r - k), R1)
                u = u - product_derivs(Pk, xb, pi)
        return u
