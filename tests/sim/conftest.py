"""Test helpers for the simulator: an LQG servo written here (independent of the controller
layer) that satisfies the run-time controller interface."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sla


class LQGServo:
    """Observer-based LQR servo on the simulator's own linearization (test helper).

    Controller state ``xc = [w_z, x_hat]``; ``u = -K [x_hat; w_z]``. ``gain`` scales the
    output (``gain < 0`` gives a destabilizing loop for divergence tests).
    """

    feedthrough = False

    def __init__(self, plant, drop=("h",), q_w=1.0, r=10.0, gain=1.0, name="lqg"):
        x0 = plant.x0
        x = ca.SX.sym("x", plant.n_x)
        u = ca.SX.sym("u", plant.m)
        d = ca.SX.sym("d", plant.n_d)
        xdot, _ = plant.f(x, u, d)
        y, _, _ = plant.g(x, d)
        jac = ca.Function("j", [x, u, d], [ca.jacobian(xdot, x), ca.jacobian(xdot, u),
                                           ca.jacobian(y, x)])
        A, B, C = (np.array(v) for v in jac(x0, np.zeros(plant.m), np.zeros(plant.n_d)))
        keep = [i for i, nme in enumerate(plant.state_names) if nme not in drop]
        self.keep = keep
        A, B, C = A[np.ix_(keep, keep)], B[keep], C[:, keep]
        self.x0k = x0[keep]
        zi = list(plant.z_index)
        nz, n = len(zi), len(keep)
        Aa = np.block([[A, np.zeros((n, nz))], [C[zi], np.zeros((nz, nz))]])
        Ba = np.vstack([B, np.zeros((nz, plant.m))])
        Q = np.diag([1.0] * n + [q_w] * nz)
        R = r * np.eye(plant.m)
        P = sla.solve_continuous_are(Aa, Ba, Q, R)
        self.K = np.linalg.solve(R, Ba.T @ P)
        Qo = np.eye(n) + B @ B.T
        Ro = np.eye(C.shape[0])
        Po = sla.solve_continuous_are(A.T, C.T, Qo, Ro)
        self.L = Po @ C.T @ np.linalg.inv(Ro)
        self.A, self.B, self.C = A, B, C
        self.zi, self.nz, self.n = zi, nz, n
        self.n_xc = nz + n
        self.gain = gain
        self.name = name
        self.layout = {"w_z": slice(0, nz), "x_m": slice(nz, nz + n)}
        self.shapes = {"w_z": (nz,), "x_m": (n,)}
        self.y_names, self.z_names, self.u_names = plant.y_names, plant.z_names, plant.u_names

    def initial_state(self):
        return np.zeros(self.n_xc)

    def output(self, t, xc, y, z_cmd, sched):
        w, xh = xc[: self.nz], xc[self.nz:]
        return -self.gain * (self.K @ np.concatenate([xh, w]))

    def derivative(self, t, xc, y, z_cmd, sched):
        xh = xc[self.nz:]
        u = self.output(t, xc, y, z_cmd, sched)
        dxh = self.A @ xh + self.B @ u + self.L @ (y - self.C @ xh)
        dw = y[self.zi] - z_cmd
        return np.concatenate([dw, dxh])

    def adaptive_parameters(self, xc):
        return np.zeros(0)


@pytest.fixture
def lqg_factory():
    return LQGServo
