"""sigma-modification (6.92) of an adaptive law.

.. math::

    \\dot\\Omega'(t) = -\\Gamma \\bar\\xi e_y^T S^T \\mathrm{sign}(\\Lambda^*)
        - \\sigma \\Omega'(t), \\qquad
    \\dot\\Phi'(t) = -\\Gamma \\bar v e_y^T S^T - \\sigma \\Phi'(t)

i.e. a leakage term :math:`-\\sigma\\theta` added to the nominal rate of every adapted
parameter. The thesis uses :math:`\\sigma = 0.001` (Section 6.4) and leaks towards zero
(not towards the nominal values, e.g. :math:`\\Lambda = I`); we follow it literally
(``center`` lets a caller leak towards another point, default zero).

Examples
--------
>>> import numpy as np
>>> sigma_modified(np.array([1.0]), np.array([2.0]), sigma=0.5).tolist()
[0.0]
"""

from __future__ import annotations

import numpy as np

__all__ = ["sigma_modified"]


def sigma_modified(
    rate: np.ndarray, theta: np.ndarray, sigma: float, center: np.ndarray | float = 0.0
) -> np.ndarray:
    """Return ``rate - sigma (theta - center)`` (6.92); ``sigma = 0`` gives ``rate``.

    Examples
    --------
    >>> sigma_modified(np.ones(2), np.ones(2), 0.0).tolist()
    [1.0, 1.0]
    """
    if sigma == 0.0:
        return np.asarray(rate, dtype=float)
    return np.asarray(rate, dtype=float) - sigma * (np.asarray(theta, dtype=float) - center)
