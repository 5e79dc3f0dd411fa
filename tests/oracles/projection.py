"""The projection operator of (4.56) (Lavretsky & Wise 2013, Gibson 2014 App. C).

For a parameter vector :math:`\\theta` with bound :math:`\\theta_{max}` and tolerance
:math:`\\varepsilon > 0` define the convex, continuously differentiable function

.. math::

    f(\\theta) = \\frac{(1+\\varepsilon)\\|\\theta\\|^2 - \\theta_{max}^2}
                     {\\varepsilon\\,\\theta_{max}^2},
    \\qquad \\nabla f(\\theta) = \\frac{2(1+\\varepsilon)}{\\varepsilon\\,\\theta_{max}^2}\\,\\theta

so that :math:`\\Omega_0 = \\{f \\le 0\\} =
\\{\\|\\theta\\| \\le \\theta_{max}/\\sqrt{1+\\varepsilon}\\}` and
:math:`\\Omega_1 = \\{f \\le 1\\} = \\{\\|\\theta\\| \\le \\theta_{max}\\}`. The
(Gamma-weighted) projection of the update direction :math:`y` is

.. math::

    \\mathrm{Proj}_\\Gamma(\\theta, y) = \\begin{cases}
      \\Gamma y - \\Gamma \\dfrac{\\nabla f \\nabla f^T}{\\nabla f^T \\Gamma \\nabla f}
        \\Gamma y\\, f(\\theta)
        & f(\\theta) > 0 \\text{ and } y^T \\Gamma \\nabla f > 0 \\\\
      \\Gamma y & \\text{otherwise}
    \\end{cases}

(the law is :math:`\\dot\\theta = \\mathrm{Proj}_\\Gamma(\\theta, y)`; with :math:`\\Gamma = I`
this is Lavretsky's ``Proj(theta, y)``). Its properties, checked in
``tests/controller/test_rt_projection.py``:

1. :math:`(\\theta - \\theta^*)^T \\Gamma^{-1}
   (\\mathrm{Proj}_\\Gamma(\\theta, y) - \\Gamma y) \\le 0` for every
   :math:`\\theta^* \\in \\Omega_0` (the Lyapunov derivative of the unprojected law is not
   increased);
2. :math:`\\nabla f^T \\mathrm{Proj}_\\Gamma(\\theta, y) \\le 0` whenever :math:`f(\\theta) \\ge 1`,
   hence :math:`\\theta(0) \\in \\Omega_1 \\Rightarrow \\theta(t) \\in \\Omega_1`.

Matrices are projected column by column (each column = the parameters of one input channel,
e.g. a column of :math:`\\Theta \\in \\mathbb{R}^{n_p\\times m}` of (4.9)).

Thesis note: (4.56) prints ``proj[Theta; vartheta, epsilon; ...]`` with
``vartheta = 1e-3 I`` and ``epsilon = 1e-3 I``. A norm bound of 1e-3 cannot be meant (the
adapted parameters of Fig. 4-12 are O(1-10)); we read ``vartheta`` as not being the bound
and take the bound from the design's a-priori bounds (Assumptions 4.5/4.6, e.g. Theta_max),
keeping ``epsilon`` as the boundary-layer tolerance.

Examples
--------
>>> import numpy as np
>>> proj(np.array([0.1, 0.0]), np.array([1.0, 0.0]), theta_max=1.0, eps=0.1).tolist()
[1.0, 0.0]
>>> th = np.array([1.0, 0.0])          # on the outer boundary f = 1
>>> np.round(proj(th, np.array([1.0, 1.0]), theta_max=1.0, eps=0.1), 12).tolist()  # radial gone
[-0.0, 1.0]
"""

from __future__ import annotations

import numpy as np

__all__ = ["convex_f", "grad_f", "proj", "proj_columns"]


def convex_f(theta: np.ndarray, theta_max: float, eps: float) -> float:
    """The convex function :math:`f(\\theta)` defining the projection sets.

    Examples
    --------
    >>> convex_f(np.array([2.0]), theta_max=2.0, eps=0.5)
    1.0
    """
    th = np.asarray(theta, dtype=float).ravel()
    return float(((1.0 + eps) * th @ th - theta_max**2) / (eps * theta_max**2))


def grad_f(theta: np.ndarray, theta_max: float, eps: float) -> np.ndarray:
    """Gradient :math:`\\nabla f = 2(1+\\varepsilon)\\theta / (\\varepsilon\\theta_{max}^2)`.

    Examples
    --------
    >>> grad_f(np.array([1.0]), theta_max=1.0, eps=1.0).tolist()
    [4.0]
    """
    th = np.asarray(theta, dtype=float).ravel()
    return 2.0 * (1.0 + eps) / (eps * theta_max**2) * th


def proj(
    theta: np.ndarray,
    y: np.ndarray,
    theta_max: float,
    eps: float,
    Gamma: np.ndarray | float | None = None,
) -> np.ndarray:
    """Gamma-weighted projection :math:`\\mathrm{Proj}_\\Gamma(\\theta, y)` (returns the rate).

    Parameters
    ----------
    theta : ndarray
        Current parameter vector.
    y : ndarray
        Unprojected update direction (the law is ``theta_dot = Gamma y`` without projection).
    theta_max : float
        Norm bound (radius of :math:`\\Omega_1`), > 0.
    eps : float
        Boundary-layer tolerance, > 0.
    Gamma : ndarray or float, optional
        Symmetric positive definite adaptation gain (default identity).

    Returns
    -------
    ndarray
        :math:`\\dot\\theta`, same shape as ``theta``.

    Examples
    --------
    >>> proj(np.zeros(2), np.ones(2), 1.0, 0.1, Gamma=2.0).tolist()
    [2.0, 2.0]
    """
    th = np.asarray(theta, dtype=float)
    shape = th.shape
    th = th.ravel()
    yv = np.asarray(y, dtype=float).ravel()
    if Gamma is None:
        Gy = yv
        G = None
    else:
        G = np.asarray(Gamma, dtype=float)
        Gy = G * yv if G.ndim == 0 else G @ yv
    f = convex_f(th, theta_max, eps)
    g = grad_f(th, theta_max, eps)
    if f > 0.0 and float(g @ Gy) > 0.0:
        Gg = g if G is None else (G * g if G.ndim == 0 else G @ g)
        Gy = Gy - Gg * (float(g @ Gy) / float(g @ Gg)) * f
    return Gy.reshape(shape)


def proj_columns(
    Theta: np.ndarray,
    Y: np.ndarray,
    theta_max: float,
    eps: float,
    Gamma: np.ndarray | float | None = None,
) -> np.ndarray:
    """Column-wise projection of a matrix law ``Theta_dot = Proj_Gamma(Theta, Y)``.

    Each column ``j`` is projected onto ``||Theta[:, j]|| <= theta_max``.

    Examples
    --------
    >>> bool(np.allclose(proj_columns(np.eye(2), np.eye(2), theta_max=1.0, eps=0.1), 0.0))
    True
    """
    Th = np.asarray(Theta, dtype=float)
    Yv = np.asarray(Y, dtype=float)
    out = np.empty_like(Th)
    for j in range(Th.shape[1]):
        out[:, j] = proj(Th[:, j], Yv[:, j], theta_max, eps, Gamma)
    return out
