"""Closed loop of a run-time controller with a *linear* plant of the class (2.2) (tests,
cross-checks, the codegen equality check) - fixed-step RK4 of ``[x_p; xc]``.

The plant is the thesis' augmented model with its integral errors removed (they are
controller states): from true augmented matrices ``A_t`` (e.g. :math:`A + B\\Lambda^*
\\Theta^{*T}`), ``B_t`` (e.g. :math:`B\\Lambda^*`) and ``C`` with ``d`` integral errors,

.. math::

    \\dot x_p = A_t^{pp} x_p + B_t^p u,\\quad y_p = C^{pp} x_p,\\quad
    z = A_t^{wp} x_p + B_t^w u

(``p`` = first ``n - d`` rows/cols, ``w`` = last ``d`` rows) - so that
:math:`[x_p; w_z]` obeys exactly (4.5)/(5.4)/(6.47).

Examples
--------
>>> import numpy as np
>>> P = LinearPlant.from_augmented(np.array([[-1.0, 0.0], [1.0, 0.0]]), np.array([[1.0], [0.0]]),
...                                np.eye(2), d=1)
>>> P.measure(np.array([2.0]), np.array([0.5])).tolist()   # [y_p; z]
[2.0, 2.0]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .etd import etdrk4_step, sampling

__all__ = ["LinearPlant", "simulate"]


@dataclass(frozen=True, eq=False)
class LinearPlant:
    """``x' = A x + B u``, measurements ``[y_p; z] = Cy x + Dy u``.

    Examples
    --------
    >>> P = LinearPlant(-np.eye(1), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)))
    >>> P.rhs(np.ones(1), np.zeros(1)).tolist()
    [-1.0]
    """

    A: np.ndarray
    B: np.ndarray
    Cy: np.ndarray
    Dy: np.ndarray

    @classmethod
    def from_augmented(cls, A_t, B_t, C, d: int) -> LinearPlant:
        """Physical plant from the augmented (true) matrices (module docstring)."""
        A_t, B_t, C = (np.asarray(a, dtype=float) for a in (A_t, B_t, C))
        n, p = A_t.shape[0], C.shape[0]
        k, q = n - d, p - d
        if np.any(A_t[:, k:] != 0):
            raise ValueError("integral-error states must not feed back (4.4)")
        Cy = np.vstack([C[:q, :k], A_t[k:, :k]])
        Dy = np.vstack([np.zeros((q, B_t.shape[1])), B_t[k:]])
        return cls(A_t[:k, :k], B_t[:k], Cy, Dy)

    @property
    def has_feedthrough(self) -> bool:
        """Whether the measurements depend on ``u`` directly."""
        return bool(np.any(self.Dy != 0))

    def rhs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``A x + B u``."""
        return self.A @ x + self.B @ u

    def measure(self, x: np.ndarray, u: np.ndarray | None) -> np.ndarray:
        """``[y_p; z]``; ``u=None`` only allowed without feedthrough."""
        y = self.Cy @ x
        if u is None:
            if self.has_feedthrough:
                raise ValueError("plant measurement depends on u but u is not available "
                                 "(controller with feedthrough on a plant with feedthrough)")
            return y
        return y + self.Dy @ u


def simulate(controller, plant: LinearPlant, z_cmd, T: float, dt: float,
             x0: np.ndarray | None = None, xc0: np.ndarray | None = None, sched=0.0,
             extra_rhs=None, extra0: np.ndarray | None = None):
    """Fixed-step RK4 of plant and controller; returns a dict of arrays.

    Parameters
    ----------
    controller : Controller
    plant : LinearPlant
    z_cmd : callable ``t -> ndarray`` (commands) or ndarray (constant)
    T, dt : float
        Horizon and step.
    x0, xc0 : ndarray, optional
        Initial plant / controller states (default zero / ``initial_state()``).
    sched : float or callable ``(t, x) -> float``
        Scheduling variable.
    extra_rhs, extra0 : callable, ndarray, optional
        An extra state ``e`` integrated jointly (same RK4 stages), e.g. an analysis model
        driven by the loop: ``de/dt = extra_rhs(t, x, xc, y, u, e)``.

    Returns
    -------
    dict
        ``t`` (N+1,), ``x`` (N+1, n_x), ``xc`` (N+1, n_xc), ``u`` (N+1, m), ``y`` (N+1, p),
        ``extra`` (N+1, n_e) when ``extra_rhs`` is given.
    """
    if callable(z_cmd):
        zc = z_cmd
    else:
        const = np.asarray(z_cmd, dtype=float)

        def zc(t):
            return const

    sc = sched if callable(sched) else (lambda t, x, _s=float(sched): _s)
    nx = plant.A.shape[0]
    x = np.zeros(nx) if x0 is None else np.asarray(x0, dtype=float).copy()
    xc = controller.initial_state() if xc0 is None else np.asarray(xc0, dtype=float).copy()

    def io(t, x, xc):
        s = sc(t, x)
        if controller.feedthrough:
            y = plant.measure(x, None)
            u, dxc = controller.evaluate(t, xc, y, zc(t), s)
        else:
            u = controller.output(t, xc, None, zc(t), s)
            y = plant.measure(x, u)
            dxc = controller.derivative(t, xc, y, zc(t), s)
        return u, y, dxc

    e = np.zeros(0) if extra_rhs is None else np.asarray(extra0, dtype=float).copy()

    def f(t, x, xc, e):
        u, y, dxc = io(t, x, xc)
        de = np.zeros(0) if extra_rhs is None else extra_rhs(t, x, xc, y, u, e)
        return plant.rhs(x, u), dxc, de

    N = int(round(T / dt))
    ts = np.arange(N + 1) * dt
    X = np.empty((N + 1, nx))
    XC = np.empty((N + 1, xc.size))
    E = np.empty((N + 1, e.size))
    u0, y0, _ = io(0.0, x, xc)
    U = np.empty((N + 1, u0.size))
    Y = np.empty((N + 1, y0.size))
    sample, groups = sampling(controller)
    for k in range(N + 1):
        t = ts[k]
        u, y, _ = io(t, x, xc)
        X[k], XC[k], U[k], Y[k], E[k] = x, xc, u, y, e
        if k == N:
            break
        if sample is not None or groups:  # held time scales, exponential groups (oracles.etd)
            x, xc, e = _etd_step(f, t, dt, x, sample(xc) if sample else xc, e, groups)
            continue
        k1 = f(t, x, xc, e)
        k2 = f(t + dt / 2, x + dt / 2 * k1[0], xc + dt / 2 * k1[1], e + dt / 2 * k1[2])
        k3 = f(t + dt / 2, x + dt / 2 * k2[0], xc + dt / 2 * k2[1], e + dt / 2 * k2[2])
        k4 = f(t + dt, x + dt * k3[0], xc + dt * k3[1], e + dt * k3[2])
        x = x + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        xc = xc + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        e = e + dt / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
    out = {"t": ts, "x": X, "xc": XC, "u": U, "y": Y}
    if extra_rhs is not None:
        out["extra"] = E
    return out


def _etd_step(f, t, dt, x, xc, e, groups):
    """One ETDRK4 step of the loop (``oracles.etd``) with the groups' rates read from ``xc``."""
    nx, nc = x.size, xc.size

    def fj(j, v):
        parts = f(t + (0.0, 0.5 * dt, dt)[j], v[:nx], v[nx:nx + nc], v[nx + nc:])
        return np.concatenate(parts)

    s = etdrk4_step(fj, np.concatenate([x, xc, e]), dt,
                    [(idx + nx, A, float(xc[r])) for idx, A, r in groups])
    return s[:nx], s[nx:nx + nc], s[nx + nc:]


def closed_loop_jacobian(controller, plant: LinearPlant, z_cmd=None, sched: float = 0.0,
                         x0: np.ndarray | None = None, xc0: np.ndarray | None = None,
                         h: float = 1e-6) -> np.ndarray:
    """Central-difference Jacobian of the joint right-hand side ``[x_p; xc]`` at a point
    (exact up to round-off for a linear closed loop, e.g. an adaptive law with adaptation off).

    Examples
    --------
    >>> import numpy as np
    >>> from vfa.controller.runtime.gains import LawMatrices, FixedMatrices
    >>> from vfa.controller.runtime.baseline import BaselineController
    >>> M = LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.array([[1.0], [0.0]]),
    ...                 C=np.eye(2), Bz=np.array([[0.0], [-1.0]]), K=np.array([[1.0, 1.0]]),
    ...                 L=np.eye(2), d=1)
    >>> J = closed_loop_jacobian(BaselineController(FixedMatrices(M)),
    ...                          LinearPlant.from_augmented(M.A, M.B, M.C, 1))
    >>> J.shape
    (4, 4)
    """
    nx = plant.A.shape[0]
    x0 = np.zeros(nx) if x0 is None else np.asarray(x0, dtype=float)
    xc0 = controller.initial_state() if xc0 is None else np.asarray(xc0, dtype=float)
    d = len(controller.z_names)
    zc = np.zeros(d) if z_cmd is None else np.asarray(z_cmd, dtype=float)

    def f(s):
        x, xc = s[:nx], s[nx:]
        if controller.feedthrough:
            y = plant.measure(x, None)
            u, dxc = controller.evaluate(0.0, xc, y, zc, sched)
        else:
            u = controller.output(0.0, xc, None, zc, sched)
            dxc = controller.derivative(0.0, xc, plant.measure(x, u), zc, sched)
        return np.concatenate([plant.rhs(x, u), dxc])

    s0 = np.concatenate([x0, xc0])
    J = np.empty((s0.size, s0.size))
    for i in range(s0.size):
        e = np.zeros(s0.size)
        e[i] = h
        J[:, i] = (f(s0 + e) - f(s0 - e)) / (2 * h)
    return J
