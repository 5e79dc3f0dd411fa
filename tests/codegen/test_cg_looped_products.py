"""Large constant matrices of a law are looped calls (issue 16): same numbers as the unrolled
product, in the CasADi VM and in the generated C, with a fraction of the instructions."""

from __future__ import annotations

import casadi as ca
import numpy as np
from vfa.codegen.build import build_library
from vfa.codegen.wrapper import CompiledController
from vfa.controller.runtime import LawMatrices, make_controller
from vfa.controller.runtime.products import (
    COLUMN_SUM_MIN_ROWS,
    LOOPED_MIN_NONZEROS,
    product,
)


def _matrices(n: int, p: int = 3, m: int = 2, d: int = 1, seed: int = 4) -> LawMatrices:
    """A random design plant of the structure (4.4), ``n`` states including ``d`` integrals."""
    rng = np.random.default_rng(seed)
    n_p = n - d
    A = np.zeros((n, n))
    A[:n_p, :n_p] = rng.standard_normal((n_p, n_p)) / np.sqrt(n_p) - 2.0 * np.eye(n_p)
    A[n_p:, :n_p] = rng.standard_normal((d, n_p))              # w_z' = C_z x_p - z_cmd
    B = np.vstack([rng.standard_normal((n_p, m)), np.zeros((d, m))])
    C = np.zeros((p + d, n))                                     # [[C_p, 0], [0, I_d]]
    C[:p, :n_p] = rng.standard_normal((p, n_p))
    C[p:, n_p:] = np.eye(d)
    return LawMatrices(A=A, B=B, C=C, Bz=np.vstack([np.zeros((n_p, d)), -np.eye(d)]),
                       K=rng.standard_normal((m, n)), L=rng.standard_normal((n, p + d)), d=d)


def test_product_equals_mtimes_and_is_a_call_only_above_the_threshold():
    """Below the threshold an SX product; above it a call (column loops for tall matrices,
    ``casadi_mtimes`` for wide ones, :data:`COLUMN_SUM_MIN_ROWS`); the same numbers."""
    rng = np.random.default_rng(0)
    for shape in ((20, 40), (40, 40), (12, 120), (4, 400)):   # 800 < threshold <= 1440
        v = ca.SX.sym("v", shape[1])
        x = rng.standard_normal(shape[1])
        M = rng.standard_normal(shape)
        M[:, 3] = 0.0                                  # an empty column is skipped
        f = ca.Function("f", [v], [product(ca.SX(ca.DM(M)), v)])
        got = np.array(f(x)).ravel()
        assert np.abs(got - M @ x).max() <= 1e-14 * np.abs(M).sum(axis=1).max() * 4
        assert (f.n_instructions() < 2 * sum(shape)) == (M.size >= LOOPED_MIN_NONZEROS)
    assert 4 < COLUMN_SUM_MIN_ROWS <= 12  # (12, 120) loops over columns, (4, 400) does not
    s = ca.SX.sym("s")             # a scheduled (non-constant) matrix stays an SX product
    v = ca.SX.sym("v", 40)
    Ms = ca.SX(ca.DM(rng.standard_normal((40, 40)))) * s
    assert ca.Function("g", [v, s], [product(Ms, v)]).n_instructions() > 1600


def test_large_observer_law_equals_numpy_in_the_vm_and_in_generated_c(tmp_path):
    """Baseline law with a 40-state observer (A: 1600 nonzeros, a looped call): the CasADi
    VM and the compiled C give the NumPy derivative (4.8) to round-off."""
    M = _matrices(40)
    law = make_controller("baseline", M)
    assert law.rhs.n_instructions() < M.A.size  # the unrolled A x_m alone needs 1600 products
    rng = np.random.default_rng(1)
    xc = rng.standard_normal(law.n_xc)
    y, z = rng.standard_normal(4), rng.standard_normal(1)        # y = [y_p; z], (4.4)
    lib = build_library("bl40", law, None, tmp_path)
    ctrl = CompiledController(lib.shared, lib.controller_prefix, h=1e-3)
    xdot_c, u_c = ctrl.rhs(xc, y, z, np.zeros(1))
    xdot_vm = law.derivative(xc, y, z, 0.0)
    x_m = xc[1:]
    e_y = np.concatenate([y[:3], xc[:1]]) - M.C @ x_m
    want = M.A @ x_m + M.B @ (-M.K @ x_m) + M.Bz @ z + M.L @ e_y
    scale = np.abs(want).max()
    assert np.abs(np.asarray(xdot_vm)[1:] - want).max() <= 1e-13 * scale
    assert np.abs(np.asarray(xdot_c)[1:] - want).max() <= 1e-13 * scale
    assert np.abs(np.asarray(u_c) + M.K @ x_m).max() <= 1e-13 * np.abs(M.K @ x_m).max()
