"""The 3-wing model inside the N = 3 panel model: the maps of symmetric motion.

With :func:`~.parameters.three_wing_parameters` and symmetric motion (``beta = p = r = phi
= psi = 0``, equal hinge angles) the N-panel model is the 3-wing model of :mod:`vfa.model`
(``corrected``). The maps between the two:

* states: ``x_flex = E x_3`` (``V, alpha, h, theta, q`` to the same rigid states, ``eta`` to
  both hinges, ``etadot`` to both hinge rates);
* inputs: ``u_flex = G u_3`` (:func:`~.groups.three_wing_groups`: a third of ``T`` per
  engine, ``d_ao``/``d_eo`` on both outer panels);
* gusts: ``(u_g, w_g)`` to ``(u_g, 0, w_g)``.

The 3-wing model has no ``x_N`` state; its row in the N-panel model is ``x_N' = V cos gamma``.

Examples
--------
>>> from vfa.model.flex.model import build_flex_model
>>> from vfa.model.flex.parameters import three_wing_parameters
>>> E, G, Gd = three_wing_maps(build_flex_model(three_wing_parameters()))
>>> E.shape, G.shape, Gd.shape
((16, 7), (9, 5), (3, 2))
"""

from __future__ import annotations

import math

import numpy as np
from vfa.model.dynamics import INPUT_NAMES, STATE_NAMES
from vfa.model.trim import DEFAULT_HOLD

from .groups import group_matrix, three_wing_groups
from .model import FlexModel
from .trim import FlexTrim, trim_flex

__all__ = ["three_wing_maps", "three_wing_trim"]


def three_wing_maps(m: FlexModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(E, G, Gd)`` of the module docstring for the N = 3 model ``m``."""
    E = np.zeros((m.n_x, len(STATE_NAMES)))
    for j, name in enumerate(STATE_NAMES):
        if name in ("eta", "etadot"):
            prefix = "eta_" if name == "eta" else "etadot_"
            for side in ("L1", "R1"):
                E[m.index(prefix + side), j] = 1.0
        else:
            E[m.index(name), j] = 1.0
    G = group_matrix(three_wing_groups(m.layout), INPUT_NAMES)
    Gd = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    return E, G, Gd


def three_wing_trim(m: FlexModel, eta0: float = math.radians(10.0), V0: float = 30.0,
                    h0: float = 40_000.0) -> FlexTrim:
    """The 3-wing model's trim rule on the N = 3 model ``m``: both hinges held at ``eta0``
    (rad), ``alpha`` and ``d_ac`` held at :data:`vfa.model.trim.DEFAULT_HOLD`, ``T, d_ao,
    d_ec, d_eo`` free (the same point as ``vfa.model.trim(build_model("corrected"), V0, h0,
    eta0)``).

    Examples
    --------
    >>> from vfa.model.flex.model import build_flex_model
    >>> from vfa.model.flex.parameters import three_wing_parameters
    >>> tp = three_wing_trim(build_flex_model(three_wing_parameters()))
    >>> tp.residual < 1e-9
    True
    """
    if m.params.n_panels != 3:
        raise ValueError(f"the 3-wing trim needs the 3-panel model, got {m.params.n_panels} "
                         "panels")
    return trim_flex(m, V0, h0, groups=three_wing_groups(m.layout),
                     free=("T", "d_ao", "d_ec", "d_eo"), hold=dict(DEFAULT_HOLD),
                     eta=[eta0] * 2, shape="held")
