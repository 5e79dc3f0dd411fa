"""The continuous-time algebraic Riccati equation of the designs, sized to the plant.

:func:`care` solves :math:`A^T X + X A - X B R^{-1} B^T X + Q = 0` for the stabilising
``X`` (``scipy.linalg.solve_continuous_are``'s convention; ``R`` may be indefinite, as in the
bounded-real equation of :func:`vfa.controller.design.rd_certificate.certificate_P`).

Below :data:`SCHUR_MIN_N` states it *is* ``scipy.linalg.solve_continuous_are`` (QZ of the
balanced extended pencil): every 3-wing design and the flex design model (84 states) are
unchanged to the last bit. From :data:`SCHUR_MIN_N` on, QZ of the ``2n + m`` pencil
dominates the large designs (issue 17: 11 solves = 26.7 s of the rd3 design at n = 320), so
:func:`care` uses Laub's method - the ordered real Schur form of the Hamiltonian
:math:`H = [[A, -G], [-Q, -A^T]]`, :math:`G = B R^{-1} B^T`, ``X = U_21 U_11^-1`` - followed
by one Newton (Kleinman) step, :math:`(A - G X)^T D + D (A - G X) = -\\mathcal R(X)`,
which brings the residual back to QZ's level (n = 322 LQR: 4.0e-14 relative to the terms,
QZ 4.8e-14; 4.3x faster). A stable subspace of the wrong dimension (eigenvalues of ``H`` on
the imaginary axis) means no stabilising solution: ``LinAlgError``, as scipy raises in
those cases (checked on the rd3 certificate search). A singular ``U_11`` or a refined
residual above :data:`RESIDUAL_RTOL`, or a near-singular Newton step, falls back to scipy.

Examples
--------
>>> import numpy as np
>>> X = care(np.array([[0.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]]))
>>> round(float(X[0, 0]), 12)
1.0
"""

from __future__ import annotations

import warnings

import numpy as np
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

__all__ = ["care", "SCHUR_MIN_N", "RESIDUAL_RTOL"]

#: From this many states on, :func:`care` uses the Hamiltonian Schur method.
SCHUR_MIN_N = 128
#: Largest accepted relative residual of the Schur + Newton solution (else scipy's QZ).
RESIDUAL_RTOL = 1e-10


def _residual(A, G, Q, X) -> tuple[np.ndarray, float]:
    """``A^T X + X A - X G X + Q`` and its size relative to the terms."""
    AX = A.T @ X
    XGX = X @ G @ X
    res = AX + AX.T - XGX + Q
    scale = np.linalg.norm(Q, 1) + 2 * np.linalg.norm(AX, 1) + np.linalg.norm(XGX, 1)
    return res, float(np.linalg.norm(res, 1) / max(scale, 1e-300))


def _schur_newton(A, B, Q, R) -> np.ndarray | None:
    """Laub's ordered-Schur solution and one Kleinman step (module docstring), or None."""
    n = A.shape[0]
    G = B @ np.linalg.solve(R, B.T)
    G = 0.5 * (G + G.T)
    H = np.block([[A, -G], [-Q, -A.T]])
    _, U, sdim = sla.schur(H, output="real", sort="lhp")
    if sdim != n:  # eigenvalues on the imaginary axis: no stabilising solution exists
        raise np.linalg.LinAlgError(
            f"Riccati equation: the Hamiltonian has {sdim} stable eigenvalues, not {n} "
            "(eigenvalues on the imaginary axis): no stabilising solution")
    U11, U21 = U[:n, :n], U[n:, :n]
    try:
        X = np.linalg.solve(U11.T, U21.T).T
    except np.linalg.LinAlgError:
        return None
    X = 0.5 * (X + X.T)
    res, _ = _residual(A, G, Q, X)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        D = sla.solve_continuous_lyapunov((A - G @ X).T, -res)
    if caught:  # near-singular Newton operator (closed-loop eigenvalues near the axis)
        return None
    X = X + 0.5 * (D + D.T)
    _, rel = _residual(A, G, Q, X)
    if not np.all(np.isfinite(X)) or rel > RESIDUAL_RTOL:
        return None
    return X


def care(A, B, Q, R) -> np.ndarray:
    """The stabilising solution of the CARE (module docstring).

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
    Q : (n, n) array, symmetric
    R : (m, m) array, symmetric nonsingular

    Returns
    -------
    (n, n) ndarray

    Raises
    ------
    numpy.linalg.LinAlgError, ValueError
        As ``scipy.linalg.solve_continuous_are`` (no stabilising solution).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    if A.shape[0] >= SCHUR_MIN_N:
        with np.errstate(all="ignore"):
            X = _schur_newton(A, B, Q, R)
        if X is not None:
            return X
    return sla.solve_continuous_are(A, B, Q, R)
