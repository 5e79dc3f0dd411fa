"""Linear plant families of uniform relative degree ``r`` (chapter 7, (7.1)): an airframe
with actuators of order ``k = r - 1`` in front (Appendix D/E classes generalised), written as
design plants (4.5) / PLANT.json.

Actuator of order ``k`` (per input, unlimited): :math:`(s/\\omega_a + 1)^k\\,\\delta = u`,
states :math:`[\\delta; \\dot\\delta; ...; \\delta^{(k-1)}]` (blocks of ``m``, one block per
derivative order), so ``B`` enters the last block, :math:`A^jB` the block ``k-1-j`` and
:math:`A^kB = \\omega_a^k[B_p; *; D_{pz}]` the airframe: :math:`(A^qB)_p = 0` for
``q <= r - 2`` (Assumption 7.5's structure, what :func:`vfa.controller.runtime.rdr.rdr_law`
checks). ``k = 1, 2`` are first / second-order actuators (``omega_a = 1/tau``; order two with
``zeta = 1``).

Matched uncertainty of the class: :math:`A^* = A + B_1\\Theta^{*T}` (``B_1 = [B_p; 0; D_pz]``
the airframe input path, :math:`\\Theta^*` on the airframe states) and :math:`B^* = B\\Lambda^*`
(:func:`matched_truth`); then :math:`A^* - A` lies in the span of :math:`B, ..., A^{r-1}B`
and decomposes as (6.72) for any ``r``.

A second-order actuator with a first-order sensor lag also has relative degree four, but its
uncertainty :math:`B_1\\Theta^{*T}` is then seen through :math:`A^2B` (the airframe rows),
which violates Assumption 7.5 for ``Psi_1, Psi_2``; the run-time law refuses it (measured in
``tests/controller/test_rt_rdr.py``), so the shipped families use higher-order actuators.

Examples
--------
>>> P = actuated_family(3, seed=0)
>>> P.n, P.m, P.p, relative_degree(P)
(6, 1, 2, 4)
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from math import comb
from pathlib import Path

import numpy as np
from vfa.controller.design.system_invariants import transmission_zeros
from vfa.controller.errors import PlantError
from vfa.controller.plants.actuated import actuated_plant, actuator_params
from vfa.controller.plants.plant import Plant, augment_integral_error

__all__ = ["actuator_chain_k", "actuated_family", "relative_degree", "matched_truth",
           "sensor_lag_family", "write_family", "RandomClassPlant", "random_class_plant",
           "random_airframe"]


def actuator_chain_k(m: int, k: int, omega: float = 4.0):
    """``(A_a, B_a, C_a)`` of ``m`` actuators :math:`(s/\\omega + 1)^k\\delta = u`."""
    if k < 1:
        raise ValueError(f"actuator order must be >= 1, got {k}")
    Aa = np.zeros((k * m, k * m))
    for j in range(k - 1):
        Aa[j * m:(j + 1) * m, (j + 1) * m:(j + 2) * m] = np.eye(m)
    # delta^(k) = -sum_j C(k, j) omega^(k-j) delta^(j) + omega^k u
    for j in range(k):
        Aa[(k - 1) * m:, j * m:(j + 1) * m] = -comb(k, j) * omega ** (k - j) * np.eye(m)
    Ba = np.zeros((k * m, m))
    Ba[(k - 1) * m:] = omega ** k * np.eye(m)
    Ca = np.hstack([np.eye(m), np.zeros((m, (k - 1) * m))])
    return Aa, Ba, Ca


def _airframe(rng: np.random.Generator, n_p: int, m: int):
    """A random stable-or-mildly-unstable airframe with full-rank input and output paths."""
    while True:
        Ap = rng.normal(size=(n_p, n_p))
        Ap = Ap - (np.max(np.linalg.eigvals(Ap).real) + rng.uniform(-1.0, 0.3)) * np.eye(n_p)
        Bp = rng.normal(size=(n_p, m))
        Cp = rng.normal(size=(1, n_p))
        Cpz = rng.normal(size=(m, n_p))
        if (np.linalg.matrix_rank(Cpz @ Bp) == m and np.linalg.cond(Cpz @ Bp) < 50
                and np.all(np.abs(np.linalg.eigvals(Ap)) < 5)):
            return Ap, Bp, Cp, Cpz


def actuated_family(k: int, seed: int = 0, m: int = 1, n_p: int = 2, omega: float = 4.0,
                    Ap=None, Bp=None, Cp=None, Cpz=None) -> Plant:
    """Design plant (4.5) of an airframe (``n_p`` states, ``m`` inputs, one extra measurement,
    ``m`` tracked outputs; random from ``seed`` unless given) with order-``k`` actuators
    (``k = 0``: none, the relative-degree-one class of chapter 4): relative degree
    ``k + 1``; states ``[x_p; actuator blocks; w_z]``, outputs ``[y_p; w_z]``,
    ``B1 = [B_p; 0; 0]``."""
    rng = np.random.default_rng(seed)
    if Ap is None:
        Ap, Bp, Cp, Cpz = _airframe(rng, n_p, m)
    Ap, Bp, Cp, Cpz = (np.asarray(a, dtype=float) for a in (Ap, Bp, Cp, Cpz))
    n_p, m = Bp.shape
    if k == 0:   # no actuator: the airframe itself, relative degree one (chapter 4)
        Aa, Ba, Ca = np.zeros((0, 0)), np.zeros((0, m)), np.zeros((m, 0))
    else:
        Aa, Ba, Ca = actuator_chain_k(m, k, omega)
    na = Aa.shape[0]
    A = np.block([[Ap, Bp @ Ca], [np.zeros((na, n_p)), Aa]])
    B = np.vstack([Bp if k == 0 else np.zeros((n_p, m)), Ba])
    Cy = np.hstack([Cp, np.zeros((Cp.shape[0], na))])
    Cz = np.hstack([Cpz, np.zeros((m, na))])
    xs = tuple(f"x{i}" for i in range(n_p)) + tuple(
        f"d{j}_{i}" for j in range(k) for i in range(m))
    zs = tuple(f"z{i}" for i in range(m))
    P = augment_integral_error(A, B, Cy, Cz, np.zeros((m, m)),
                               state_names=xs + tuple(f"w_{z}" for z in zs),
                               input_names=tuple(f"u{i}" for i in range(m)),
                               output_names=tuple(f"y{i}" for i in range(Cp.shape[0]))
                               + tuple(f"w_{z}" for z in zs),
                               name=f"airframe with order-{k} actuators (r = {k + 1})")
    B1 = np.vstack([Bp, np.zeros((na + m, m))])
    return Plant(**{**P.__dict__, "B1": B1})


def sensor_lag_family(seed: int = 0, m: int = 1, n_p: int = 2, omega: float = 4.0,
                      tau_s: float = 0.1) -> Plant:
    """Second-order actuators and a first-order lag on every measured output (``y_p`` and
    ``z``): relative degree four, states ``[x_p; s; actuators; w_z]`` (module docstring:
    outside the structure the run-time law needs)."""
    rng = np.random.default_rng(seed)
    Ap, Bp, Cp, Cpz = _airframe(rng, n_p, m)
    Aa, Ba, Ca = actuator_chain_k(m, 2, omega)
    na, ns = Aa.shape[0], 1 + m
    Cs = np.vstack([Cp, Cpz])
    n1 = n_p + ns
    A = np.zeros((n1 + na, n1 + na))
    A[:n_p, :n_p] = Ap
    A[:n_p, n1:] = Bp @ Ca
    A[n_p:n1, :n_p] = Cs / tau_s
    A[n_p:n1, n_p:n1] = -np.eye(ns) / tau_s
    A[n1:, n1:] = Aa
    B = np.vstack([np.zeros((n1, m)), Ba])
    Sel = np.hstack([np.zeros((ns, n_p)), np.eye(ns), np.zeros((ns, na))])
    P = augment_integral_error(A, B, Sel[:1], Sel[1:], np.zeros((m, m)),
                               name="airframe, 2nd-order actuators, sensor lag (r = 4)")
    B1 = np.vstack([Bp, np.zeros((ns + na + m, m))])
    return Plant(**{**P.__dict__, "B1": B1})


def relative_degree(P: Plant, tol: float = 1e-9) -> int:
    """Smallest ``j`` with ``C A^{j-1} B != 0`` (uniform relative degree of ``{A, B, C}``)."""
    Q = P.B
    for j in range(1, P.n + 1):
        if np.abs(P.C @ Q).max() > tol:
            return j
        Q = P.A @ Q
    raise ValueError("C (sI - A)^-1 B is zero")


def matched_truth(P: Plant, Theta, Lam):
    """``(A*, B*)`` = ``(A + B_1 Theta^T, B Lambda*)`` of the family's matched uncertainty
    (module docstring); ``Theta``: ``(n, m)`` (nonzero on the airframe states only)."""
    Theta = np.asarray(Theta, dtype=float)
    return P.A + P.B1 @ Theta.T, P.B @ np.asarray(Lam, dtype=float)


def write_family(out: str | Path, ks=(1, 2, 3, 4), seed: int = 0) -> list[Path]:
    """PLANT.json files ``rd<k+1>_plant.json`` of :func:`actuated_family` for each order."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for k in ks:
        f = out / f"rd{k + 1}_plant.json"
        f.write_text(json.dumps(actuated_family(k, seed=seed).to_dict(), indent=1))
        files.append(f)
    return files


# ------------------------------------------------------------------ random plants of the class
@dataclass(frozen=True)
class RandomClassPlant:
    """One sampled plant of the class (2.2) with actuators in front (:func:`random_class_plant`).

    Attributes
    ----------
    Ap, Bp, Cp, Cpz : ndarray
        The airframe ``x_p' = A_p x_p + B_p s``, measured ``y_p = C_p x_p`` (the first ``m``
        rows are the tracked outputs ``z = C_pz x_p``), no direct term.
    order : int
        Actuator order ``r - 1`` (:data:`~vfa.controller.plants.actuated.ACTUATOR_KINDS`).
    actuator : dict
        The actuator constants (:func:`~vfa.controller.plants.actuated.actuator_params`).
    Lambda, Theta : ndarray
        True ``Lambda*`` (``m x m`` diagonal) and ``Theta*`` (``m x n_p``, on the airframe
        states): the surfaces see ``s = Lambda* (delta + Theta*^T x_p)``.
    seed : int
    """

    Ap: np.ndarray
    Bp: np.ndarray
    Cp: np.ndarray
    Cpz: np.ndarray
    order: int
    actuator: dict
    Lambda: np.ndarray
    Theta: np.ndarray
    seed: int

    @property
    def m(self) -> int:
        """Inputs."""
        return self.Bp.shape[1]

    @property
    def relative_degree(self) -> int:
        """``r = order + 1``."""
        return self.order + 1

    @property
    def state_names(self) -> tuple[str, ...]:
        """Airframe states ``x0..``."""
        return tuple(f"x{i}" for i in range(self.Ap.shape[0]))

    def design_plant(self, order: int | None = None) -> Plant:
        """The augmented design plant (4.5) with actuators of ``order`` (default the true
        order) in front: :func:`~vfa.controller.plants.actuated.actuated_plant` of the nominal
        airframe (``Lambda = I, Theta = 0``)."""
        return self._plant(self.Ap, self.Bp, self.order if order is None else order)

    def true_plant(self, Lambda=None, Theta=None) -> Plant:
        """The same with the true uncertainty folded in: ``A_p + B_p Lambda* Theta*``,
        ``B_p Lambda*`` (what a clairvoyant designer knows; ``Lambda, Theta``: other values
        than the draw's)."""
        lam = self.Lambda if Lambda is None else np.asarray(Lambda, dtype=float)
        theta = self.Theta if Theta is None else np.asarray(Theta, dtype=float)
        BL = self.Bp @ lam
        return self._plant(self.Ap + BL @ theta, BL, self.order)

    def _plant(self, Ap, Bp, order: int) -> Plant:
        p = self.Cp.shape[0]
        return actuated_plant(Ap, Bp, self.Cp, self.Cpz, order=order,
                              state_names=self.state_names,
                              output_names=tuple(f"y{i}" for i in range(p)),
                              name=f"random plant of the class (2.2), seed {self.seed}, "
                                   f"r = {order + 1}", **self.actuator)

    def to_dict(self) -> dict:
        """JSON-ready record (run metadata)."""
        return {"Ap": self.Ap.tolist(), "Bp": self.Bp.tolist(), "Cp": self.Cp.tolist(),
                "order": self.order, "actuator": dict(self.actuator),
                "Lambda": np.diag(self.Lambda).tolist(), "Theta": self.Theta.tolist(),
                "seed": self.seed}


def random_airframe(rng: np.random.Generator, n_p: int, m: int, p: int,
                    zero_margin: float = 0.1, max_tries: int = 10_000):
    """``(A_p, B_p, C_p)`` of a random minimum-phase airframe (distribution: module docstring
    of :func:`random_class_plant`); the tracked outputs are the first ``m`` rows of ``C_p``."""
    if not (1 <= m <= p and m <= n_p):
        raise PlantError(f"random plant: need 1 <= inputs m <= outputs p and m <= states n_p, "
                         f"got m = {m}, p = {p}, n_p = {n_p}")
    for _ in range(max_tries):
        Ap = rng.normal(size=(n_p, n_p)) / np.sqrt(n_p)
        Ap = Ap - (np.max(np.linalg.eigvals(Ap).real) + rng.uniform(-1.0, 0.3)) * np.eye(n_p)
        Bp = rng.normal(size=(n_p, m))
        Cp = rng.normal(size=(p, n_p))
        CB = Cp[:m] @ Bp
        if (np.linalg.matrix_rank(CB) < m or np.linalg.cond(CB) > 50
                or np.max(np.abs(np.linalg.eigvals(Ap))) >= 5):
            continue
        z = transmission_zeros(Ap, Bp, Cp[:m])
        if z.size == 0 or np.max(z.real) <= -zero_margin:
            return Ap, Bp, Cp
    raise PlantError(f"random plant: no minimum-phase airframe in {max_tries} draws")


def random_class_plant(order: int, seed: int, *, states: int = 4, inputs: int = 2,
                       outputs: int = 3, lambda_low: float = 0.2, lambda_high: float = 1.0,
                       theta_std: float = 0.5, zero_margin: float = 0.1,
                       **actuator: float) -> RandomClassPlant:
    """A random plant of the class (2.2) with actuators of ``order`` (relative degree
    ``order + 1``), from ``seed``.

    Distribution (every draw from ``numpy.random.default_rng(seed)``, in this order):

    * airframe: ``A_p = N / sqrt(n_p) - (max Re eig(N / sqrt(n_p)) + c) I`` with ``N``
      standard normal ``n_p x n_p`` and ``c ~ U[-1, 0.3]`` (the slowest mode between
      stable at -0.3 and unstable at +1); ``B_p`` (``n_p x m``), ``C_p`` (``p x n_p``)
      standard normal; accepted when ``C_pz B_p`` (the first ``m`` rows of ``C_p``) has
      condition number <= 50, every eigenvalue of ``A_p`` has modulus < 5, and the
      transmission zeros of ``(A_p, B_p, C_pz)`` have real part <= ``-zero_margin``
      (minimum phase; rejection sampling: the law is the conditional one);
    * ``Lambda* = diag(U[lambda_low, lambda_high])`` per input;
    * ``Theta*`` (``m x n_p``) normal with standard deviation ``theta_std`` (matched: it
      enters through the airframe's input path).

    ``actuator``: the constants of the actuators of ``order``
    (:func:`~vfa.controller.plants.actuated.actuator_params`, the rest nominal); they are known to
    the designer (the class's uncertainty is ``Lambda*, Theta*``).

    Examples
    --------
    >>> rp = random_class_plant(2, seed=4, omega_n=3.0)
    >>> P = rp.design_plant()
    >>> relative_degree(P), P.m, rp.Lambda.shape
    (3, 2, (2, 2))
    """
    if not 0.0 < lambda_low <= lambda_high:
        raise PlantError(f"random plant: need 0 < lambda_low <= lambda_high, got "
                         f"[{lambda_low}, {lambda_high}]")
    params = actuator_params(order, **actuator) if order else {}
    if order == 0 and actuator:
        raise PlantError(f"random plant: order 0 (no actuators) takes no actuator constants, "
                         f"got {sorted(actuator)}")
    rng = np.random.default_rng(seed)
    Ap, Bp, Cp = random_airframe(rng, states, inputs, outputs, zero_margin)
    lam = np.diag(rng.uniform(lambda_low, lambda_high, size=inputs))
    theta = rng.normal(scale=theta_std, size=(inputs, states))
    return RandomClassPlant(Ap=Ap, Bp=Bp, Cp=Cp, Cpz=Cp[:inputs].copy(), order=order,
                            actuator=params, Lambda=lam, Theta=theta, seed=int(seed))
