"""The flex closed loop's step: ETDRK4 on the plant's modes and the observer, RK4 elsewhere.

The full-order evaluation model has eigenvalues up to ~1e5 1/s and the certified observer
``A - B K - L_rho C`` up to ~1e4-1e5 1/s: classical RK4 (the simulator's integrator) would
need steps of ~1e-5 s. The step here is the exponential Runge-Kutta method of Cox & Matthews
(2002) that :func:`vfa.model.integrate.etdrk4` implements (the same formulas, stage for
stage), with two kinds of linear part ``L``:

* the plant's modes (:mod:`.modal`): ``L`` block diagonal, 1 x 1 real or 2 x 2 pairs, whose
  phi-functions are complex scalars (a pair ``[[s, w], [-w, s]]`` acts on ``x1 + j x2`` as
  multiplication by ``s - j w``) - :func:`vfa.model.integrate.etdrk4` handles only real
  spectra;
* the observer states ``x_m`` of the law: ``L = A - B K - L_rho C`` (dense), whose
  phi-functions are computed once with ``scipy.linalg.expm`` of the augmented matrix.

Everything else (actuators, integral errors, adaptive parameters, ignorable states) is
classical RK4. The phi-function coefficients are computed for one step ``h`` and compiled
in; :func:`etd_step` records ``h`` and :func:`check_h` refuses any other. ``N = f - L x`` is
evaluated without forming ``L x``: the plant model has ``modal_linear=False`` and the law
gives its observer's rate without ``A_o x_m`` (:meth:`vfa.controller.runtime.law.Law.rest_law`;
``A_o x_m`` computed and subtracted again would cost two dense products per stage and cancel
digits).

Examples
--------
>>> import numpy as np
>>> c = scalar_phis(np.array([-2.0 + 0j, 1e-6 + 0j]))
>>> bool(np.allclose(c[1][0], (np.exp(-2.0) - 1) / -2.0))
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg as sla
from vfa.controller.runtime.products import product

from .modal import ModalForm

__all__ = ["scalar_phis", "matrix_phis", "ETDGroups", "etd_step", "check_h", "COEFFS"]

COEFFS = ("E2", "Q", "E", "F1", "F2", "F3")


def scalar_phis(z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``phi_0 .. phi_3`` of complex ``z`` (series for ``|z| < 0.5``, else closed forms)."""
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 0.5
    zs = np.where(small, 1.0, z)
    e = np.exp(z)
    p1 = (e - 1) / zs
    p2 = (e - 1 - z) / zs**2
    p3 = (e - 1 - z - z * z / 2) / zs**3
    out = [e, p1, p2, p3]
    for k in (1, 2, 3):
        ser = sum(z**i / math.factorial(i + k) for i in range(25))
        out[k] = np.where(small, ser, out[k])
    return tuple(out)


def _combos(phi_half, phi_full, h: float) -> dict:
    p0h, p1h = phi_half[0], phi_half[1]
    p0, p1, p2, p3 = phi_full
    return {"E2": p0h, "Q": 0.5 * h * p1h, "E": p0, "F1": h * (p1 - 3 * p2 + 4 * p3),
            "F2": h * (p2 - 2 * p3), "F3": h * (4 * p3 - p2)}


def matrix_phis(A: np.ndarray, h: float) -> dict[str, np.ndarray]:
    """The six ETDRK4 matrices of ``A`` for step ``h`` (``phi_k(Z)`` from the first block row
    of ``expm([[Z, I, 0, 0], [0, 0, I, 0], [0, 0, 0, I], [0, 0, 0, 0]])``, Saad 1992)."""
    n = A.shape[0]

    def phis(Z):
        M = np.zeros((4 * n, 4 * n))
        M[:n, :n] = Z
        for k in range(3):
            M[k * n:(k + 1) * n, (k + 1) * n:(k + 2) * n] = np.eye(n)
        E = sla.expm(M)
        return tuple(E[:n, k * n:(k + 1) * n] for k in range(4))
    return _combos(phis(0.5 * h * A), phis(h * A), h)


@dataclass(frozen=True, eq=False)
class ETDGroups:
    """Where the linear parts act in the closed-loop state and their coefficients.

    Attributes
    ----------
    real_idx, pair_idx : ndarray of int
        State positions of the real modes and of the first entry of each pair.
    real_c, pair_c : dict
        Complex coefficient arrays per :data:`COEFFS` (real modes: real part used).
    dense_idx : ndarray of int
        Positions of the observer states; ``dense_c`` its matrices, ``dense_L`` its ``L``.
    h : float
    real_lam, pair_lam : ndarray
        The modes' eigenvalues (pairs: ``s + j w`` of the block ``[[s, w], [-w, s]]``).
    """

    real_idx: np.ndarray
    pair_idx: np.ndarray
    real_c: dict
    pair_c: dict
    dense_idx: np.ndarray
    dense_c: dict
    dense_L: np.ndarray
    h: float
    real_lam: np.ndarray
    pair_lam: np.ndarray

    @staticmethod
    def build(mf: ModalForm, offset: int, dense_idx, dense_L: np.ndarray, h: float) -> ETDGroups:
        """Groups of a plant in modal form whose modes start at ``offset`` in the state."""
        real = [b for b in mf.blocks if b.kind == "real"]
        pair = [b for b in mf.blocks if b.kind == "pair"]

        def coeffs(lams):
            lam = np.array(lams, dtype=complex)
            return _combos(scalar_phis(0.5 * h * lam), scalar_phis(h * lam), h)
        return ETDGroups(
            real_idx=offset + np.array([b.index for b in real], dtype=int),
            pair_idx=offset + np.array([b.index for b in pair], dtype=int),
            real_c=coeffs([b.lam.real for b in real]),
            pair_c=coeffs([np.conj(b.lam) for b in pair]),
            dense_idx=np.asarray(dense_idx, dtype=int),
            dense_c=matrix_phis(dense_L, h) if len(dense_idx) else {},
            dense_L=dense_L, h=float(h), real_lam=np.array([b.lam.real for b in real]),
            pair_lam=np.array([b.lam for b in pair], dtype=complex))


def _apply(g: ETDGroups, key: str, v):
    """``{positions: values}`` of coefficient ``key`` applied to ``v`` on every group."""
    out = []
    if g.real_idx.size:
        out.append((g.real_idx, ca.DM(g.real_c[key].real) * v[g.real_idx.tolist()]))
    if g.pair_idx.size:
        c = g.pair_c[key]
        x1, x2 = v[g.pair_idx.tolist()], v[(g.pair_idx + 1).tolist()]
        cr, ci = ca.DM(c.real), ca.DM(c.imag)
        out.append((g.pair_idx, cr * x1 - ci * x2))
        out.append((g.pair_idx + 1, cr * x2 + ci * x1))
    if g.dense_idx.size:
        out.append((g.dense_idx, product(ca.DM(g.dense_c[key]), v[g.dense_idx.tolist()])))
    return out


def _combine(g: ETDGroups, base, terms):
    """``base`` with every group entry replaced by ``sum_key M_key v`` over ``terms``."""
    out = base
    parts: dict = {}
    for key, v in terms:
        for idx, val in _apply(g, key, v):
            k = tuple(idx.tolist())
            parts[k] = val if k not in parts else parts[k] + val
    for k, val in parts.items():
        out[list(k)] = val
    return out


def etd_step(rhs_N: ca.Function, n_x: int, g: ETDGroups) -> ca.Function:
    """``step(X, r0, rh, r1, n, p, h) -> (X_next, k1)`` of the module docstring.

    ``rhs_N(X, r, n, p)`` is the closed-loop derivative without the linear part of any
    group (the plant's modes and the observer's ``L x_m``); ``k1`` is the full derivative at
    ``X`` (the simulator's divergence check)."""
    nr, nn, npar = (rhs_N.size1_in(i) for i in (1, 2, 3))
    X = ca.SX.sym("X", n_x)
    r0, rh, r1 = (ca.SX.sym(f"r{j}", nr) for j in ("0", "h", "1"))
    n, p, hs = ca.SX.sym("n", nn), ca.SX.sym("p", npar), ca.SX.sym("h")
    dense = g.dense_idx.tolist()
    Ld = ca.DM(g.dense_L)

    def lin_all(v):
        out = ca.SX.zeros(n_x)
        parts = [(idx, val) for idx, val in _lin_modes(g, v)]
        if dense:
            parts.append((g.dense_idx, product(Ld, v[dense])))
        for idx, val in parts:
            out[idx.tolist()] = val
        return out

    def N(v, r):
        return rhs_N(v, r, n, p)

    h = g.h
    k1 = N(X, r0)
    xa = _combine(g, X + 0.5 * h * k1, [("E2", X), ("Q", k1)])
    k2 = N(xa, rh)
    xb = _combine(g, X + 0.5 * h * k2, [("E2", X), ("Q", k2)])
    k3 = N(xb, rh)
    xc = _combine(g, X + h * k3, [("E2", xa), ("Q", 2.0 * k3 - k1)])
    k4 = N(xc, r1)
    xn = _combine(g, X + (((k2 + k3) * 2.0 + k1) + k4) * (h / 6.0),
                  [("E", X), ("F1", k1), ("F2", 2.0 * (k2 + k3)), ("F3", k4)])
    return ca.Function("cl_step", [X, r0, rh, r1, n, p, hs], [ca.cse(xn), ca.cse(k1 + lin_all(X))],
                       ["X", "r0", "rh", "r1", "n", "p", "h"], ["X_next", "k1"])


def _lin_modes(g: ETDGroups, v):
    """The plant's modal ``L v`` (for the full derivative ``k1``)."""
    out = []
    if g.real_idx.size:
        out.append((g.real_idx, ca.DM(g.real_lam) * v[g.real_idx.tolist()]))
    if g.pair_idx.size:
        s, w = ca.DM(g.pair_lam.real), ca.DM(g.pair_lam.imag)
        x1, x2 = v[g.pair_idx.tolist()], v[(g.pair_idx + 1).tolist()]
        out.append((g.pair_idx, s * x1 + w * x2))
        out.append((g.pair_idx + 1, -w * x1 + s * x2))
    return out


def check_h(g: ETDGroups, h: float) -> None:
    """Refuse a run whose step differs from the one the coefficients were built for."""
    if not math.isclose(h, g.h, rel_tol=1e-12):
        raise ValueError(f"the flex closed loop's exponential coefficients are for dt = {g.h} s,"
                         f" not {h} s; rebuild it for this dt")
