"""NumPy oracle of the baseline observer-based controller (4.7)-(4.8)."""

from __future__ import annotations

import numpy as np

from .base import ControllerBase, StateLayout

__all__ = ["BaselineController", "observer_rhs_4_8", "baseline_control_4_7"]


def baseline_control_4_7(K: np.ndarray, x_m: np.ndarray) -> np.ndarray:
    """:math:`u_{bl} = -K x_m` (4.7)."""
    return -K @ x_m


def observer_rhs_4_8(M, x_m, u_bl, z_cmd, e_y) -> np.ndarray:
    """:math:`\\dot x_m = A x_m + B u_{bl} + B_z z_{cmd} + L e_y` (4.8)."""
    return M.A @ x_m + M.B @ u_bl + M.Bz @ z_cmd + M.L @ e_y


class BaselineController(ControllerBase):
    """Observer-based (gain-scheduled or fixed) baseline controller (4.7)-(4.8)."""

    name = "baseline"
    feedthrough = False
    parameter_components: tuple[str, ...] = ()

    def __init__(self, gains, names=None):
        ref = gains.reference
        layout = StateLayout((("w_z", (ref.d,)), ("x_m", (ref.n,))))
        super().__init__(gains, layout, names)

    def initial_parts(self):
        return {}

    def evaluate(self, t, xc, y, z_cmd, sched):
        """Return ``(u, xc_dot)``; ``y`` may be None when only ``u`` is needed."""
        M = self.gains.at(sched)
        s = self.unpack(xc)
        u_bl = baseline_control_4_7(M.K, s["x_m"])
        if y is None:
            return u_bl, None
        y_p, z = self.split_measurements(y)
        z_cmd = np.asarray(z_cmd, dtype=float).ravel()
        e_y = self.augmented_output(y_p, s["w_z"]) - M.C @ s["x_m"]
        dx = observer_rhs_4_8(M, s["x_m"], u_bl, z_cmd, e_y)
        return u_bl, self.pack({"w_z": z - z_cmd, "x_m": dx})

    def output(self, t, xc, y, z_cmd, sched):
        """``u = -K x_m`` (no feedthrough: ``y`` is not used)."""
        M = self.gains.at(sched)
        return baseline_control_4_7(M.K, self.unpack(xc)["x_m"])
