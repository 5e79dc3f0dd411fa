"""Parametric uncertainty of the simulated plant, injected as the thesis writes it.

(2.10)/(5.1): :math:`\\dot x_p = A_p x_p + B_p \\Lambda^* [u_p + \\Theta_p^{*T} x_p]`, i.e. the
model's control surfaces are driven by

.. math:: \\delta_{eff} = \\delta_0 + \\Lambda^* (\\delta + \\Theta_p^{*T} (x_p - x_{p0}))

with ``delta`` the actuator output (deviation from the trim deflection ``delta_0``) and
``x_p0`` the reference trim. The thesis values after (5.31)/(6.89) (eta0 = 10 deg,
etadot0 = 0.2 deg/s) are ``THESIS_LAMBDA`` and ``THESIS_THETA`` (rows: inputs u_e, u_a;
columns: V, alpha, theta, q, eta, etadot; the printed 2 x 6 matrix is the one multiplying
``x_p``, i.e. it is :math:`\\Theta_p^{*T}` in the notation of (2.10)). For (4.44):
``Lambda* = 0.1`` and ``Theta*^T = [-31.94, 0.91, 9.1, -9.28, 0]``.

Examples
--------
>>> import numpy as np
>>> u = Uncertainty.from_spec(UncertaintySpec(Lambda=((0.5,),), states=()), m=1,
...                           state_names=("alpha", "q"))
>>> u.effective(np.array([0.2]), np.zeros(2)).tolist()
[0.1]
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .scenario import UncertaintySpec

__all__ = ["Uncertainty", "THESIS_LAMBDA", "THESIS_THETA"]

THESIS_LAMBDA = ((0.91, 0.53), (0.52, 0.79))
THESIS_THETA = ((0.06, -4.52, 0.0, 0.05, 0.041, 1.47), (0.01, 1.83, 0.0, -0.02, -0.035, -0.59))


@dataclass(frozen=True, eq=False)
class Uncertainty:
    """True :math:`\\Lambda^*` (m x m) and :math:`\\Theta^{*T}` (m x n_p) on named plant states.

    Attributes
    ----------
    Lambda : ndarray
        (m, m) effectiveness.
    ThetaT : ndarray
        (m, n_p) matrix multiplying ``x_p - x_p0`` (columns follow ``state_index``).
    state_index : tuple of int
        Positions of the Theta columns' states in the plant state vector.
    """

    Lambda: np.ndarray
    ThetaT: np.ndarray
    state_index: tuple[int, ...]

    @classmethod
    def from_spec(cls, spec: UncertaintySpec, m: int, state_names: tuple[str, ...]) -> Uncertainty:
        """Build from a scenario table; ``state_names`` are the plant's state names."""
        lam = np.eye(m) if spec.Lambda is None else np.array(spec.Lambda, dtype=float)
        if lam.shape == (1, 1) and m > 1:
            lam = lam[0, 0] * np.eye(m)
        missing = [s for s in spec.states if s not in state_names]
        if missing:
            raise ValueError(f"[uncertainty].Theta_states {missing} are not plant states "
                             f"{list(state_names)}")
        idx = tuple(state_names.index(s) for s in spec.states)
        theta = (np.zeros((m, len(idx))) if spec.Theta is None
                 else np.array(spec.Theta, dtype=float))
        return cls(Lambda=lam, ThetaT=theta, state_index=idx)

    def selector(self, n: int) -> np.ndarray:
        """(n_p, n) matrix picking the Theta states from an n-vector."""
        S = np.zeros((len(self.state_index), n))
        for r, c in enumerate(self.state_index):
            S[r, c] = 1.0
        return S

    def effective(self, delta, dx):
        """``Lambda (delta + Theta^T dx_p)``; ``dx`` is the full plant-state deviation
        (numpy or CasADi)."""
        S = self.selector(dx.shape[0])
        if isinstance(dx, (ca.SX, ca.MX)) or isinstance(delta, (ca.SX, ca.MX)):
            return ca.mtimes(ca.DM(self.Lambda), delta + ca.mtimes(ca.DM(self.ThetaT @ S), dx))
        return self.Lambda @ (delta + (self.ThetaT @ S) @ dx)

    def as_dict(self) -> dict:
        """JSON-ready description."""
        return {"Lambda": self.Lambda.tolist(), "ThetaT": self.ThetaT.tolist(),
                "state_index": list(self.state_index)}
