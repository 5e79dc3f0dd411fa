"""The matrices a run-time law needs, taken from a design record (fixed or scheduled).

:class:`LawMatrices` is the run-time view of one design point (thesis notation of the
augmented model (4.4)/(5.3)/(6.46), ``x = [x_p; (actuator states); w_z]``):

- ``A, B, C, Bz`` - design plant; ``B`` is the *control* input path (``B`` of (4.5),
  ``B_2`` of (5.4), ``B_3`` of (6.47));
- ``K`` (m x n) - ``u_bl = -K x_m`` (4.7)/(5.6)/(6.51);
- ``L`` (n x p) - observer/CRM gain (``L_rho`` (4.28) for rd1, ``L`` (5.15)/(6.55));
- ``S`` (p x p), ``Rinv`` (p x p) - output mixing (4.16)/(5.13)/(6.53) and (4.21)/(5.14)/
  (6.54); ``S_m = S[:m]`` is ``S_1`` of (4.11), ``S_2`` of (5.25), ``S_3`` of (6.86)/(6.88);
- ``coeffs`` - zero-adding filter coefficients, highest power first: ``()`` (rd1),
  ``(a_1^1, a_1^0)`` (rd2), ``(a_2^2, a_2^1, a_2^0)`` (rd3);
- ``d`` - number of tracked outputs = integral-error states (the last ``d`` states of ``x``,
  the last ``d`` outputs of ``y``); ``n_p`` - number of plant states ``x_p`` (first ``n_p``
  states: the regressor of (4.9) and the support of :math:`\\Psi_1` (6.65)).

The integral errors are controller states (see :mod:`.interface`), so the structure
``C = [[C_p, 0], [0, I_d]]`` and ``Bz = [0; -I_d]`` of (4.4) is required and checked.

Gain scheduling over several design points: :class:`~.schedule.GainSchedule`.

Examples
--------
>>> import numpy as np
>>> M = LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.array([[1.0], [0.0]]),
...                 C=np.eye(2), Bz=np.array([[0.0], [-1.0]]), K=np.ones((1, 2)),
...                 L=np.eye(2), d=1)
>>> (M.n, M.m, M.p, M.n_p)
(2, 1, 2, 1)
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from vfa.controller.plants.plant import Plant, StateSpaceDims

__all__ = ["LAW_ARRAYS", "LawMatrices", "law_matrices_from_record", "law_matrices_from_dict"]

#: The matrices of a design point that a law uses (and the gain schedule interpolates).
LAW_ARRAYS = ("A", "B", "C", "Bz", "K", "L", "S", "Rinv")


def _arr(x: Any, name: str) -> np.ndarray:
    a = np.array(x, dtype=float)
    if a.ndim != 2 or not np.all(np.isfinite(a)):
        raise ValueError(f"law matrix {name} must be a finite 2-D array, got shape {a.shape}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class LawMatrices(StateSpaceDims):
    """Matrices of one design point (see the module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> M = LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.eye(2)[:, :1], C=np.eye(2),
    ...                 Bz=np.array([[0.0], [-1.0]]), K=np.zeros((1, 2)), L=np.eye(2), d=1)
    >>> M.S_m is None
    True
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Bz: np.ndarray
    K: np.ndarray
    L: np.ndarray
    d: int
    S: np.ndarray | None = None
    Rinv: np.ndarray | None = None
    coeffs: tuple[float, ...] = ()
    n_p: int | None = None
    state_names: tuple[str, ...] | None = None
    y_names: tuple[str, ...] | None = None
    z_names: tuple[str, ...] | None = None
    u_names: tuple[str, ...] | None = None
    bounds: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for k in LAW_ARRAYS:
            v = getattr(self, k)
            if v is not None:
                set_(self, k, _arr(v, k))
        n, m, p, d = self.A.shape[0], self.B.shape[1], self.C.shape[0], int(self.d)
        set_(self, "d", d)
        set_(self, "coeffs", tuple(float(c) for c in self.coeffs))
        want = {"A": (n, n), "B": (n, m), "C": (p, n), "Bz": (n, d), "K": (m, n), "L": (n, p),
                "S": (p, p), "Rinv": (p, p)}
        for k, shp in want.items():
            v = getattr(self, k)
            if v is not None and v.shape != shp:
                raise ValueError(f"law matrix {k} has shape {v.shape}, expected {shp}")
        if not 0 < d <= min(p, n):
            raise ValueError(f"number of tracked outputs d = {d} must be in 1..min(p, n)")
        # (4.4) structure: the last d outputs are the last d states (the integral errors)
        Cw = self.C[p - d:, n - d:]
        if (not np.allclose(Cw, np.eye(d)) or np.any(self.C[p - d:, : n - d] != 0)
                or np.any(self.C[: p - d, n - d:] != 0)):
            raise ValueError("design plant C must be [[C_p, 0], [0, I_d]] (4.4): the integral"
                             " errors are the last d states and outputs")
        if not np.allclose(self.Bz, np.vstack([np.zeros((n - d, d)), -np.eye(d)])):
            raise ValueError("design plant Bz must be [0; -I_d] (4.4)")
        if np.any(self.A[:, n - d:] != 0):
            raise ValueError("integral-error states must not feed back in A (4.4)")
        if self.n_p is None:
            set_(self, "n_p", n - d)
        if not 0 < int(self.n_p) <= n - d:
            raise ValueError(f"n_p = {self.n_p} must be in 1..n-d = {n - d}")
        set_(self, "n_p", int(self.n_p))
        for k, cnt in (("state_names", n), ("y_names", p), ("z_names", d), ("u_names", m)):
            v = getattr(self, k)
            if v is not None:
                v = tuple(str(s) for s in v)
                if len(v) != cnt:
                    raise ValueError(f"{k} has {len(v)} entries, expected {cnt}")
                set_(self, k, v)

    # -- dimensions (n, m, p: StateSpaceDims; p counts y = [y_p; w_z]) ----------------------
    @property
    def S_m(self) -> np.ndarray | None:
        """First ``m`` rows of ``S`` (``S_1`` (4.11), ``S_2`` (5.25), ``S_3`` (6.86))."""
        return None if self.S is None else self.S[: self.m]

    def measured_names(self) -> tuple[str, ...]:
        """Names of the controller's measurement vector ``y = [y_p; z]``."""
        yp = self.y_names[: self.p - self.d] if self.y_names else tuple(
            f"y{i}" for i in range(self.p - self.d))
        return tuple(yp) + self.tracked_names()

    def tracked_names(self) -> tuple[str, ...]:
        """Names of the tracked outputs ``z`` (default: integral-error names without ``w_``)."""
        if self.z_names:
            return self.z_names
        if self.y_names:
            return tuple(s[2:] if s.startswith("w_") else f"d_{s}" for s in
                         self.y_names[self.p - self.d:])
        return tuple(f"z{i}" for i in range(self.d))

    def input_names(self) -> tuple[str, ...]:
        """Names of the control inputs."""
        return self.u_names or tuple(f"u{i}" for i in range(self.m))


def law_matrices_from_record(record: Any, **overrides: Any) -> LawMatrices:
    """Build :class:`LawMatrices` from a D1 (``RD1Design``) or D2 (``RdDesign``) record.

    ``RD1Design`` (``kind == "rd1"``): ``L = record.L_rho`` (4.28), ``S``, ``Rinv``.
    ``RdDesign`` (``r = 2, 3``): ``L``, ``S``, ``Rinv``, ``coeffs``; ``n_p = n - d - (r-1) m``
    (the actuator states of (5.3)/(6.46) sit between ``x_p`` and ``w_z``).
    Any field can be overridden by keyword. A ``LawMatrices`` is returned unchanged
    (with overrides applied).

    Examples
    --------
    >>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
    >>> from vfa.controller.design.spr import design_spr
    >>> d = design_spr(thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10, eps=10,
    ...                shift=0.2, pshift=0.0, QI=80, rho=5)
    >>> M = law_matrices_from_record(d)
    >>> M.n_p, M.measured_names()
    (4, ('q', 'Az'))
    """
    if isinstance(record, LawMatrices):
        return replace(record, **overrides) if overrides else record
    if isinstance(record, dict):
        return law_matrices_from_dict(record, **overrides)
    plant = getattr(record, "plant", None)
    if plant is None:
        raise ValueError(f"design record {type(record).__name__} has no plant")
    d = plant.Bz.shape[1] if plant.Bz is not None else None
    if d is None:
        raise ValueError("design plant has no command path Bz (integral errors (4.4) missing)")
    L = getattr(record, "L_rho", None)
    if L is None:
        L = record.L
    r = int(getattr(record, "r", 1))
    coeffs = tuple(np.ravel(getattr(record, "coeffs", ()))) if r > 1 else ()
    n_p = plant.n - d - (r - 1) * plant.m
    bounds: dict[str, Any] = {}
    for src in (getattr(record, "params", None), getattr(record, "bounds", None)):
        for k in ("Theta_max", "Lambda_max", "Lambda_min", "Psi_max"):
            if isinstance(src, dict) and src.get(k) is not None:
                bounds[k] = float(src[k])
    kw: dict[str, Any] = dict(
        A=plant.A, B=plant.B, C=plant.C, Bz=plant.Bz, K=record.K, L=L, d=d,
        S=getattr(record, "S", None), Rinv=getattr(record, "Rinv", None), coeffs=coeffs,
        n_p=n_p, state_names=plant.state_names, y_names=plant.output_names,
        u_names=plant.input_names, bounds=bounds,
        extras=dict(getattr(record, "extras", {}) or {}),
    )
    kw.update(overrides)
    return LawMatrices(**kw)


def law_matrices_from_dict(d: dict[str, Any], **overrides: Any) -> LawMatrices:
    """:class:`LawMatrices` from a design's JSON OUT dict (``RD1Design.to_dict`` /
    ``RdDesign.to_dict``, e.g. one entry of ``tables.json``).

    Examples
    --------
    >>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
    >>> from vfa.controller.design.spr import design_spr
    >>> rec = design_spr(thesis_plant_4_43(), Q=[1, 1, .01, .01, .01], R=10, eps=10,
    ...                  shift=0.2, pshift=0.0, QI=80, rho=5)
    >>> bool(np.allclose(law_matrices_from_dict(rec.to_dict()).L, rec.L_rho))
    True
    """
    if not isinstance(d, dict) or "plant" not in d or "K" not in d:
        raise ValueError("design dict needs 'plant' and 'K' (a design OUT.json record)")
    plant = Plant.from_dict(d["plant"])

    class _Rec:  # minimal record view for law_matrices_from_record
        pass

    rec = _Rec()
    rec.plant = plant
    rec.K = np.array(d["K"], dtype=float)
    if "L_rho" in d:
        rec.L_rho = np.array(d["L_rho"], dtype=float)
    else:
        rec.L = np.array(d["L"], dtype=float)
    for k in ("S", "Rinv"):
        if d.get(k) is not None:
            setattr(rec, k, np.array(d[k], dtype=float))
    rec.r = int(d.get("r", 1))
    if rec.r > 1:
        rec.coeffs = np.array(d["coeffs"], dtype=float)
    rec.params = dict(d.get("params", {}) or {})
    rec.bounds = dict(d.get("bounds", {}) or {})
    rec.extras = {k: d[k] for k in ("mu_xi", "mu_nu", "gamma") if k in d}
    return law_matrices_from_record(rec, **overrides)
