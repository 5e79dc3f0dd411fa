"""Parameter update rules shared by the adaptive laws: projection (4.56), sigma-modification
(6.92), freezing, and the sign of the input effectiveness (Assumptions 4.5 / 6.7).

Projection (Lavretsky & Wise 2013, Gibson 2014 App. C). For a parameter column
:math:`\\theta` with bound :math:`\\theta_{max}` and tolerance :math:`\\varepsilon > 0`,

.. math::

    f(\\theta) = \\frac{(1+\\varepsilon)\\|\\theta\\|^2 - \\theta_{max}^2}
                     {\\varepsilon\\,\\theta_{max}^2},\\qquad
    \\mathrm{Proj}_\\Gamma(\\theta, y) = \\begin{cases}
      \\Gamma y - \\Gamma \\dfrac{\\nabla f \\nabla f^T}{\\nabla f^T \\Gamma \\nabla f}
        \\Gamma y\\, f(\\theta) & f > 0,\\; y^T \\Gamma \\nabla f > 0 \\\\
      \\Gamma y & \\text{otherwise}
    \\end{cases}

with :math:`\\Gamma = \\gamma I`, applied column by column (one column per input channel).
Properties checked in ``tests/controller/test_rt_projection.py``: the Lyapunov term of the
unprojected law is not increased for :math:`\\theta^*` in :math:`\\{f \\le 0\\}`, and the set
:math:`\\{f \\le 1\\} = \\{\\|\\theta\\| \\le \\theta_{max}\\}` is invariant.

Thesis note: (4.56) prints ``vartheta = 1e-3 I`` next to ``epsilon = 1e-3``; a norm bound of
1e-3 cannot be meant (the parameters of Fig. 4-12 are O(1-10)). The bounds come from the
design's a-priori bounds or are given explicitly; ``epsilon`` is the tolerance.

Examples
--------
>>> import casadi as ca, numpy as np
>>> th, y = ca.SX.sym("th", 2, 1), ca.SX.sym("y", 2, 1)
>>> f = ca.Function("p", [th, y], [projection_columns(th, y, 1.0, 0.1, 1.0)])
>>> np.round(np.array(f([1.0, 0.0], [1.0, 1.0])).ravel(), 12).tolist()  # radial part removed
[0.0, 1.0]
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["projection_columns", "parameter_rate", "sign_matrix"]


def projection_columns(theta, Y, bound: float, eps: float, gamma: float):
    """Column-wise :math:`\\mathrm{Proj}_{\\gamma I}(\\theta, Y)` of (4.56) (module docstring)."""
    cols = []
    c_f = (1.0 + eps) / (eps * bound**2)
    c_g = 2.0 * (1.0 + eps) / (eps * bound**2)
    for j in range(theta.shape[1]):
        th, y = theta[:, j], Y[:, j]
        gy = gamma * y
        f = c_f * ca.dot(th, th) - 1.0 / eps
        g = c_g * th
        g_gy = ca.dot(g, gy)
        g_gg = gamma * ca.dot(g, g)
        safe = ca.if_else(g_gg > 0, g_gg, 1.0)
        active = ca.logic_and(f > 0, g_gy > 0)
        cols.append(ca.if_else(active, gy - gamma * g * (g_gy / safe) * f, gy))
    return ca.horzcat(*cols)


def parameter_rate(name: str, theta, direction, gamma: float, cfg):
    """Rate of a matrix parameter whose unmodified law is ``gamma * direction``.

    In this order: ``cfg.adapt = False`` or ``gamma = 0`` freezes it; sigma-modification
    (6.92) ``theta_dot = gamma direction - sigma theta``; the column-wise projection (4.56)
    when ``cfg.projection`` has a bound for ``name``.
    """
    if not cfg.adapt or gamma == 0.0:
        return ca.SX.zeros(*theta.shape)
    Y = direction
    if cfg.sigma:
        Y = Y - (cfg.sigma / gamma) * theta
    bound = cfg.projection.get(name)
    if bound is None:
        return gamma * Y
    return projection_columns(theta, Y, float(bound), float(cfg.proj_eps), float(gamma))


def sign_matrix(cfg, m: int) -> np.ndarray:
    """:math:`\\mathrm{sign}(\\Lambda^*)` as a diagonal matrix (Assumptions 4.5 / 6.7).

    Examples
    --------
    >>> from vfa.controller.runtime.config import RD1Config
    >>> sign_matrix(RD1Config(lambda_sign=(1, -1)), 2).tolist()
    [[1.0, 0.0], [0.0, -1.0]]
    """
    s = cfg.lambda_sign
    if s is None:
        return np.eye(m)
    if len(s) != m:
        raise ValueError(f"lambda_sign has {len(s)} entries, expected m = {m}")
    return np.diag(np.asarray(s, dtype=float))
