"""State layout and integrator counts of the relative-degree-``r`` law (chapter 7).

The tree of terms :math:`T(i, \\phi, w)` of :math:`F_L, F_{x_m}` ((7.8), (7.10)-(7.13);
:func:`term_tree`), the rows of :math:`\\Psi_1, ..., \\Psi_r` in :math:`\\Omega`
(:func:`psi_rows`), the state components of the law (:func:`rdr_layout`) and the closed
forms of its integrator count (:func:`rdr_integrator_formula`) and of the classical
realisation's (:func:`classical_integrator_formula`); :func:`rd3_component_map` names the
``r = 3`` components after rd3's.

Examples
--------
>>> psi_rows(4, n=10, n_p=6)
[6, 6, 10, 10]
"""

from __future__ import annotations

from dataclasses import dataclass

from vfa.model.layout import Layout

from .config import RDrConfig
from .gains import LawMatrices, law_matrices_from_record

__all__ = ["psi_rows", "is_tuned", "term_tree", "TermNode", "n_error_rows", "rdr_layout",
           "dims_of", "rdr_integrator_formula", "classical_integrator_formula",
           "rd3_component_map"]


def n_error_rows(ref: LawMatrices, cfg: RDrConfig) -> int:
    return ref.p if cfg.full_esy else ref.m


def psi_rows(r: int, n: int, n_p: int) -> list[int]:
    """Rows of ``Psi_1..Psi_r`` in ``Omega``: ``n_p`` for ``k <= r - 2``, ``n`` else."""
    return [n_p if k <= r - 2 else n for k in range(1, r + 1)]


@dataclass
class TermNode:
    """One term ``T(i, phi, w)`` of the recursion; ``filt``: filter of ``w``."""

    i: int
    phi: str
    filt: str
    child: str | None = None


def term_tree(r: int) -> tuple[list[tuple[str, str, int]], list[TermNode]]:
    """Signal filters ``(name, kind, dim-key)`` and the nodes of :math:`F_L, F_{x_m}`
    (depth first, parents first)."""
    filters, nodes = [], []

    def grow(i, phi, filt):
        nd = TermNode(i, phi, filt)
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


def is_tuned(r: int) -> bool:
    return r >= 3


def rdr_layout(r: int, n: int, m: int, d: int, n_p: int, n_e: int,
               held: tuple[str, ...] = ()) -> Layout:
    """State components of the rd-``r`` law (module docstring)."""
    N = r - 1
    n_xi = m + sum(psi_rows(r, n, n_p))
    n_v = (r - 1) * n_e + (m if r >= 3 else 0)
    dims = {"e": n_e, "m": m}
    parts: list = [("w_z", d), ("x_m", n)]
    if r >= 2:
        parts += [("chi_u", (N, m)), ("chi_x", (N, n))]
    if r >= 4:
        parts += [("chi_xa", (N, n_p)), ("chi_z1", (N, n_p))]
    filters, _ = term_tree(r)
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
    if is_tuned(r):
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
