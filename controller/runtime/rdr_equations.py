"""The equations of one evaluation of the relative-degree-``r`` law, in dependency order.

:class:`RdrEquations` builds the rates and the control of :func:`~.rdr.rdr_law` (its module
docstring states them): the filters (7.9), the CRM (6.52) with :math:`F_L, F_{x_m}`
(7.8), (7.10)-(7.13), the accessible split of :math:`x_{mp}` ((7.15)-(7.17) made exact),
the regressors, the adaptive laws (6.86) through the high-order tuners, and the control
(7.14) expanded by the product rule.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .adaptation import parameter_rate, sign_matrix
from .rdr_filters import PiFilter, TunerR, pi_lower, pi_upper, product_derivs, product_k
from .rdr_layout import is_tuned, psi_rows, term_tree

__all__ = ["RdrEquations"]


class RdrEquations:
    """The steps of one evaluation (module docstring), in dependency order."""

    def __init__(self, sym, M, cfg, r, dims, cf, mu):
        self.sym, self.M, self.cfg, self.r, self.cf = sym, M, cfg, r, cf
        self.n, self.m, self.d, self.n_p, self.n_e = dims
        self.flt = PiFilter(cf) if r >= 2 else None
        self.tuners = ({"Omega": TunerR(cf, mu["mu_xi"]), "Phi": TunerR(cf, mu["mu_nu"])}
                       if is_tuned(r) else {})
        self.regressor: dict = {}
        self.rows = psi_rows(r, self.n, self.n_p)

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
        if is_tuned(self.r):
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
        if is_tuned(r):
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
        filters, nodes = term_tree(r)
        # Phi regressor v_bar (value, derivative): from the filter states and root values
        vbar = self._v_bar(nodes, roots)
        if vbar is not None:
            self.regressor["Phi"] = vbar[0]
            if is_tuned(r):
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
        if is_tuned(r):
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
        rate = parameter_rate("Omega", self.part("Omega_p" if is_tuned(self.r) else "Omega"),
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
        P = self.part("Phi_p" if is_tuned(self.r) else "Phi")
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
            J = 1 if is_tuned(r) else 0
            o = self.flt.out(self.part(nd.filt), w, pi_upper(self.cf, r - nd.i), J)
            val[nd.phi] = val[nd.phi] + o[0]
            if J:
                der[nd.phi] = der[nd.phi] + o[1]
        v = ca.vertcat(*[-val[k] for k in keys])
        vd = ca.vertcat(*[-der[k] for k in keys]) if is_tuned(r) else None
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
