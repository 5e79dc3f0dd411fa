"""Test helpers for the simulator: an LQG servo written here (independent of the controller
design code) as a run-time law (a CasADi :class:`vfa.controller.runtime.Law` built with
:class:`~vfa.controller.runtime.law.LawSymbols`), a zero law, and a hand-written linear
PLANT.json plant with its scenario."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sla
from vfa.controller.runtime.law import LawSymbols
from vfa.model.layout import Layout


def plant_jacobians(plant, drop=("h",)):
    """``(A, B, C, keep)``: the simulator plant linearized at its reference state (own
    assembly from ``plant.f``, ``plant.g``; states in ``drop`` removed)."""
    x = ca.SX.sym("x", plant.n_x)
    u = ca.SX.sym("u", plant.m)
    d = ca.SX.sym("d", plant.n_d)
    xdot, _ = plant.f(x, u, d)
    y = plant.g(x, d)[0]
    jac = ca.Function("j", [x, u, d], [ca.jacobian(xdot, x), ca.jacobian(xdot, u),
                                       ca.jacobian(y, x)])
    A, B, C = (np.array(v) for v in jac(plant.x0, np.zeros(plant.m), np.zeros(plant.n_d)))
    keep = [i for i, nme in enumerate(plant.state_names) if nme not in drop]
    return A[np.ix_(keep, keep)], B[keep], C[:, keep], keep


class LQGServo:
    """Observer-based LQR servo on the simulator's own linearization (test helper).

    Controller state ``xc = [w_z, x_hat]`` (``w_z = int (z - z_cmd)`` of the measured ``z``,
    ``x_hat`` a Kalman-type observer of the plant + actuator deviation state from every
    measurement); ``u = -gain K [x_hat; w_z]``. ``gain`` scales the output (``gain < 0``
    gives a destabilizing loop for divergence tests). The run-time law is :attr:`law`; the
    design matrices stay attributes for tests that assemble the loop themselves.
    """

    def __init__(self, plant, drop=("h",), q_w=1.0, r=10.0, gain=1.0, name="lqg"):
        A, B, C, keep = plant_jacobians(plant, drop)
        self.keep = keep
        self.x0k = plant.x0[keep]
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
        self.law = self._law(plant)

    def _law(self, plant):
        sym = LawSymbols(Layout.of([("w_z", self.nz), ("x_m", self.n)]), len(plant.y_names),
                         self.nz)
        w, xh = sym.part("w_z"), sym.part("x_m")
        u = -self.gain * ca.mtimes(ca.DM(self.K), ca.vertcat(xh, w))
        dxh = (ca.mtimes(ca.DM(self.A), xh) + ca.mtimes(ca.DM(self.B), u)
               + ca.mtimes(ca.DM(self.L), sym.y - ca.mtimes(ca.DM(self.C), xh)))
        dw = sym.y[self.zi] - sym.zcmd
        return sym.law(self.name, {"w_z": dw, "x_m": dxh}, u, xc0=np.zeros(self.n_xc),
                       names=plant.y_names, z_names=plant.z_names, u_names=plant.u_names)

    # the pre-refactor NumPy equations, kept as the reference of the law above
    def output(self, xc, y, z_cmd, sched):
        w, xh = xc[: self.nz], xc[self.nz:]
        return -self.gain * (self.K @ np.concatenate([xh, w]))

    def derivative(self, xc, y, z_cmd, sched):
        xh = xc[self.nz:]
        u = self.output(xc, y, z_cmd, sched)
        dxh = self.A @ xh + self.B @ u + self.L @ (y - self.C @ xh)
        dw = np.asarray(y)[self.zi] - z_cmd
        return np.concatenate([dw, dxh])


def zero_law(plant, name="zero"):
    """``u = 0``, no controller state (a law without effect on the plant)."""
    sym = LawSymbols(Layout.of([]), len(plant.y_names), len(plant.z_names))
    return sym.law(name, {}, ca.SX.zeros(plant.m, 1), xc0=np.zeros(0), names=plant.y_names,
                   z_names=plant.z_names, u_names=plant.u_names)


@pytest.fixture
def lqg_factory():
    """``lqg_factory(plant, **kw) -> LQGServo`` (its law: ``.law``)."""
    return LQGServo


@pytest.fixture
def zero_factory():
    """``zero_factory(plant) -> Law`` with ``u = 0``."""
    return zero_law


# ------------------------------------------------------------------ a linear PLANT.json plant
#: Hand-written plant of the class (2.2): x_p = [x1, x2, x3], u = [u1, u2], measured
#: y_p = x1, tracked z = [x2 + 0.3 s1, x3 - 0.2 s2] (D term), s = Lambda* (delta + Theta*^T x_p).
AP = [[-1.0, 0.5, 0.0], [0.2, -2.0, 1.0], [0.0, -0.3, -0.5]]
BP = [[1.0, 0.0], [0.0, 1.0], [0.5, -0.4]]
CP = [[1.0, 0.0, 0.0]]
CPZ = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
DPZ = [[0.3, 0.0], [0.0, -0.2]]
#: Its augmented form (4.5), written out: w_z = int (z - z_cmd) are the last two states.
P5_JSON = {
    "name": "hand-written 5-state, 2-input test plant, augmented form (4.5)",
    "state_names": ["x1", "x2", "x3", "w_z1", "w_z2"],
    "input_names": ["u1", "u2"],
    "output_names": ["y1", "w_z1", "w_z2"],
    "A": [[-1.0, 0.5, 0.0, 0.0, 0.0],
          [0.2, -2.0, 1.0, 0.0, 0.0],
          [0.0, -0.3, -0.5, 0.0, 0.0],
          [0.0, 1.0, 0.0, 0.0, 0.0],
          [0.0, 0.0, 1.0, 0.0, 0.0]],
    "B": [[1.0, 0.0], [0.0, 1.0], [0.5, -0.4], [0.3, 0.0], [0.0, -0.2]],
    "C": [[1.0, 0.0, 0.0, 0.0, 0.0],
          [0.0, 0.0, 0.0, 1.0, 0.0],
          [0.0, 0.0, 0.0, 0.0, 1.0]],
    "Bz": [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [-1.0, 0.0], [0.0, -1.0]],
    "Cz": [[0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0]],
    "Dz": [[0.3, 0.0], [0.0, -0.2]],
}
#: Scenario of the plant ("{file}": the plant file, relative to the scenario file).
P5_TOML = """\
name = "p5"
t_final = 1.0
[plant]
kind = "linear"
file = "{file}"
eta0_deg = 3.0
angle_outputs = ["y1"]
angle_inputs = ["u1", "u2"]
offsets = {{ x1_deg = 5.0, x2 = 0.5 }}
[envelope]
x1_deg = [-10.0, 20.0]
x3 = [-1.0, 1.0]
[uncertainty]
Lambda = [[0.8, 0.1], [0.0, 0.6]]
Theta = [[0.1, -0.2], [0.3, 0.4]]
Theta_states = ["x1", "x3"]
[actuators]
order = {order}
tau = 0.25
max_deflection_deg = 10.0
[commands.z1]
steps = [[0.5, 1.0]]
[commands.z2]
initial = 0.0
"""
P5_LAMBDA = np.array([[0.8, 0.1], [0.0, 0.6]])
#: Theta*^T on the full x_p (columns x1, x2, x3).
P5_THETA_T = np.array([[0.1, 0.0, -0.2], [0.3, 0.0, 0.4]])


@pytest.fixture
def p5():
    """The hand-written plant's data: ``Ap, Bp, Cp, Cpz, Dpz``, ``json``, ``toml``,
    ``Lambda``, ``ThetaT`` (on the full x_p)."""
    from types import SimpleNamespace

    return SimpleNamespace(Ap=np.array(AP), Bp=np.array(BP), Cp=np.array(CP),
                           Cpz=np.array(CPZ), Dpz=np.array(DPZ), json=P5_JSON, toml=P5_TOML,
                           Lambda=P5_LAMBDA, ThetaT=P5_THETA_T)


@pytest.fixture
def linear_case(tmp_path):
    """``linear_case(name, plant=P5_JSON, toml=P5_TOML, order=0, **fmt) -> path`` of a
    scenario in ``tmp_path/cases`` whose plant file is ``tmp_path/plants/<name>.json``
    (referenced as ``../plants/<name>.json``). Use a new ``name`` per file: PLANT.json files
    are read once per process and path."""
    import json

    (tmp_path / "plants").mkdir(exist_ok=True)
    (tmp_path / "cases").mkdir(exist_ok=True)

    def write(name="p5", plant=None, toml=P5_TOML, order=0, **fmt):
        (tmp_path / "plants" / f"{name}.json").write_text(
            json.dumps(P5_JSON if plant is None else plant))
        f = tmp_path / "cases" / f"{name}.toml"
        f.write_text(toml.format(file=f"../plants/{name}.json", order=order, **fmt))
        return f

    return write
