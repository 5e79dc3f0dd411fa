"""The plant record: a linear plant of the class (2.2) / augmented form (4.5).

.. math::

    \\dot x = A x + B \\Lambda^* [u + \\Theta^{*T} x] + B_z z_{cmd}, \\quad
    y = C x, \\quad z = C_z x + D_z \\Lambda^* [u + \\Theta^{*T} x]

``B`` is always the *control input path*. ``B1`` is an optional second input path
(e.g. the uncertainty path :math:`B_1 \\Psi_1^{*T} x` of chapters 5-6); ``Theta``
(:math:`\\Theta^*`, shape ``(n, m)``) and ``Lambda`` (:math:`\\Lambda^*`, ``(m, m)``)
are the *true* uncertainties used for analysis/certificates only (the design never
reads them).

The JSON format (PLANT.json) is a dict with keys ``"A", "B", "C"`` and optionally
``"B1", "Bz", "Cz", "Dz", "Theta", "Lambda"`` (nested lists, row major),
``"state_names", "input_names", "output_names"`` (lists of str) and ``"name"``.
``"Lambda"`` may be a scalar, a list (the diagonal) or a matrix; ``"Theta"`` may be a
flat list of length ``n`` when ``m = 1``.

Examples
--------
>>> from vfa.controller.plants.plant import Plant
>>> P = Plant.from_dict({"A": [[0, 1], [-2, -3]], "B": [[0], [1]], "C": [[1, 0], [0, 1]]})
>>> (P.n, P.m, P.p)
(2, 1, 2)
>>> Plant.from_dict(P.to_dict()).B.tolist()
[[0.0], [1.0]]
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from vfa.controller.errors import PlantError

__all__ = ["Plant", "augment_integral_error", "as_matrix", "to_jsonable", "load_plant_file",
           "tracked_names"]


def as_matrix(x: Any, name: str, shape: tuple[int | None, int | None] | None = None) -> np.ndarray:
    """Return ``x`` as a finite, read-only 2-D float array; check ``shape`` (None = any).

    Parameters
    ----------
    x : array_like
        The data.
    name : str
        Used in error messages.
    shape : tuple, optional
        Expected ``(rows, cols)``; ``None`` entries are not checked.

    Examples
    --------
    >>> as_matrix([[1, 2]], "C", (1, 2)).shape
    (1, 2)
    """
    try:
        a = np.array(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PlantError(f"plant matrix {name} is not numeric: {exc}") from None
    if a.ndim == 0:
        a = a.reshape(1, 1)
    if a.ndim == 1:
        a = a.reshape(-1, 1) if (shape is not None and shape[1] == 1) else a.reshape(1, -1)
    if a.ndim != 2:
        raise PlantError(f"plant matrix {name} must be 2-D, got {a.ndim}-D")
    if not np.all(np.isfinite(a)):
        raise PlantError(f"plant matrix {name} has non-finite entries")
    if shape is not None:
        for axis, (want, got) in enumerate(zip(shape, a.shape, strict=True)):
            if want is not None and want != got:
                raise PlantError(
                    f"plant matrix {name} has shape {a.shape}, expected "
                    f"{tuple('*' if s is None else s for s in shape)} (axis {axis})"
                )
    a.setflags(write=False)
    return a


def to_jsonable(x: Any) -> Any:
    """Convert arrays / numpy scalars (recursively) into JSON-ready Python values.

    Non-finite floats become ``None`` (+inf, -inf and nan are not valid JSON);
    readers map ``None`` back with :func:`from_jsonable_float`.

    Examples
    --------
    >>> to_jsonable({"a": np.eye(2), "b": float("inf")})
    {'a': [[1.0, 0.0], [0.0, 1.0]], 'b': None}
    """
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "biu" or (x.dtype.kind == "f" and np.isfinite(x).all()):
            return x.tolist()  # already Python bools, ints and finite floats
        return to_jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if np.isfinite(v) else None
    if isinstance(x, complex):
        return [x.real, x.imag]
    return x


def from_jsonable_float(x: Any, default: float = float("inf")) -> float:
    """Inverse of :func:`to_jsonable` for a float that may have been non-finite."""
    return default if x is None else float(x)


def _names(x: Any, count: int, what: str) -> tuple[str, ...] | None:
    if x is None:
        return None
    names = tuple(str(s) for s in x)
    if len(names) != count:
        raise PlantError(f"{what} has {len(names)} entries, expected {count}")
    return names


class StateSpaceDims:
    """``n``, ``m``, ``p`` of a record with state-space matrices ``A``, ``B``, ``C``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @property
    def n(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Number of control inputs (columns of ``B``)."""
        return self.B.shape[1]

    @property
    def p(self) -> int:
        """Number of measured outputs (rows of ``C``)."""
        return self.C.shape[0]


@dataclass(frozen=True, eq=False)
class Plant(StateSpaceDims):
    """Linear plant of the class (2.2) in the augmented form (4.5).

    Parameters
    ----------
    A, B, C : ndarray
        ``(n, n)``, ``(n, m)`` control input path, ``(p, n)`` measured outputs.
    B1 : ndarray, optional
        ``(n, m1)`` second input path (uncertainty path of ch. 5-7); ``None`` = ``B``.
    Bz : ndarray, optional
        ``(n, d)`` command input path (4.4).
    Cz, Dz : ndarray, optional
        ``(d, n)``, ``(d, m)`` tracking output (4.4).
    Theta : ndarray, optional
        True :math:`\\Theta^*` of shape ``(n, m)`` (uncertain A is ``A + B Lambda Theta^T``).
    Lambda : ndarray, optional
        True :math:`\\Lambda^*` ``(m, m)`` (diagonal per Assumption 4.5).
    state_names, input_names, output_names : tuple of str, optional
        Names (no magic indices).
    name : str
        Free text label.

    Examples
    --------
    >>> import numpy as np
    >>> P = Plant(A=-np.eye(2), B=np.ones((2, 1)), C=np.eye(2))
    >>> P.uncertain_A().tolist()  # no uncertainty given: the nominal A
    [[-1.0, 0.0], [0.0, -1.0]]
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    B1: np.ndarray | None = None
    Bz: np.ndarray | None = None
    Cz: np.ndarray | None = None
    Dz: np.ndarray | None = None
    Theta: np.ndarray | None = None
    Lambda: np.ndarray | None = None
    state_names: tuple[str, ...] | None = None
    input_names: tuple[str, ...] | None = None
    output_names: tuple[str, ...] | None = None
    name: str = field(default="")

    def __post_init__(self) -> None:
        A = as_matrix(self.A, "A")
        n = A.shape[0]
        if A.shape != (n, n):
            raise PlantError(f"plant matrix A must be square, got shape {A.shape}")
        B = as_matrix(self.B, "B", (n, None))
        m = B.shape[1]
        C = as_matrix(self.C, "C", (None, n))
        if n == 0 or m == 0 or C.shape[0] == 0:
            raise PlantError("plant must have at least one state, input and output")
        set_ = object.__setattr__
        set_(self, "A", A)
        set_(self, "B", B)
        set_(self, "C", C)
        if self.B1 is not None:
            set_(self, "B1", as_matrix(self.B1, "B1", (n, None)))
        d = None
        if self.Cz is not None:
            Cz = as_matrix(self.Cz, "Cz", (None, n))
            d = Cz.shape[0]
            set_(self, "Cz", Cz)
        if self.Dz is not None:
            Dz = as_matrix(self.Dz, "Dz", (d, m))
            d = Dz.shape[0]
            set_(self, "Dz", Dz)
        if self.Bz is not None:
            set_(self, "Bz", as_matrix(self.Bz, "Bz", (n, d)))
        if self.Theta is not None:
            set_(self, "Theta", as_matrix(self.Theta, "Theta", (n, m)))
        if self.Lambda is not None:
            lam = np.asarray(self.Lambda, dtype=float)
            if lam.ndim == 0:
                lam = lam * np.eye(m)
            elif lam.ndim == 1:
                lam = np.diag(lam)
            set_(self, "Lambda", as_matrix(lam, "Lambda", (m, m)))
        set_(self, "state_names", _names(self.state_names, n, "state_names"))
        set_(self, "input_names", _names(self.input_names, m, "input_names"))
        set_(self, "output_names", _names(self.output_names, C.shape[0], "output_names"))

    @property
    def has_uncertainty(self) -> bool:
        """True when ``Theta`` or ``Lambda`` is given."""
        return self.Theta is not None or self.Lambda is not None

    # --- uncertain plant --------------------------------------------------------------
    def lambda_star(self) -> np.ndarray:
        """:math:`\\Lambda^*` (identity when not given)."""
        return np.eye(self.m) if self.Lambda is None else np.asarray(self.Lambda)

    def theta_star(self) -> np.ndarray:
        """:math:`\\Theta^*` ``(n, m)`` (zeros when not given)."""
        return np.zeros((self.n, self.m)) if self.Theta is None else np.asarray(self.Theta)

    def uncertain_A(self) -> np.ndarray:
        """:math:`A + B \\Lambda^* \\Theta^{*T}` (4.44)."""
        return self.A + self.B @ self.lambda_star() @ self.theta_star().T

    def uncertain_B(self) -> np.ndarray:
        """:math:`B \\Lambda^*` (4.44)."""
        return self.B @ self.lambda_star()

    def nominal(self) -> Plant:
        """Copy without ``Theta``/``Lambda``."""
        return replace(self, Theta=None, Lambda=None)

    # --- serialization ----------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict in the PLANT.json format (optional keys only when set)."""
        out: dict[str, Any] = {"A": self.A, "B": self.B, "C": self.C}
        for key in ("B1", "Bz", "Cz", "Dz", "Theta", "Lambda"):
            val = getattr(self, key)
            if val is not None:
                out[key] = val
        for key in ("state_names", "input_names", "output_names"):
            val = getattr(self, key)
            if val is not None:
                out[key] = list(val)
        if self.name:
            out["name"] = self.name
        return to_jsonable(out)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Plant:
        """Build from a PLANT.json dict; raises :class:`PlantError` on missing keys or
        inconsistent shapes."""
        if not isinstance(d, dict):
            raise PlantError(f"plant description must be a JSON object, got {type(d).__name__}")
        missing = [k for k in ("A", "B", "C") if k not in d]
        if missing:
            raise PlantError(f"plant description lacks required key(s) {missing}")
        known = {
            "A", "B", "C", "B1", "Bz", "Cz", "Dz", "Theta", "Lambda",
            "state_names", "input_names", "output_names", "name", "meta",
        }
        unknown = sorted(set(d) - known)
        if unknown:
            raise PlantError(f"plant description has unknown key(s) {unknown}")
        A = as_matrix(d["A"], "A")
        B = as_matrix(d["B"], "B", (A.shape[0], 1) if np.ndim(d["B"]) == 1 else None)
        theta = d.get("Theta")
        if theta is not None and np.ndim(theta) == 1:
            theta = np.reshape(np.asarray(theta, dtype=float), (-1, 1))
        return cls(
            A=A, B=B, C=d["C"], B1=d.get("B1"), Bz=d.get("Bz"), Cz=d.get("Cz"),
            Dz=d.get("Dz"), Theta=theta, Lambda=d.get("Lambda"),
            state_names=d.get("state_names"), input_names=d.get("input_names"),
            output_names=d.get("output_names"), name=str(d.get("name", "")),
        )


def augment_integral_error(
    Ap: Any, Bp: Any, Cp: Any, Cpz: Any, Dpz: Any | None = None, **names: Any
) -> Plant:
    """Step 4.2: add integral-error states :math:`w_{pz} = \\int (z - z_{cmd})` (4.4).

    .. math::

        A = \\begin{bmatrix} A_p & 0 \\\\ C_{pz} & 0 \\end{bmatrix},\\;
        B = \\begin{bmatrix} B_p \\\\ D_{pz} \\end{bmatrix},\\;
        B_z = \\begin{bmatrix} 0 \\\\ -I \\end{bmatrix},\\;
        C = \\begin{bmatrix} C_p & 0 \\\\ 0 & I \\end{bmatrix},\\;
        C_z = [C_{pz}\\; 0],\\; D_z = D_{pz}

    Parameters
    ----------
    Ap, Bp, Cp, Cpz, Dpz : array_like
        The plant (4.1); ``Dpz`` defaults to zero.
    **names
        Passed to :class:`Plant` (``state_names``, ``name``, ...).

    Examples
    --------
    >>> P = augment_integral_error([[-1.0]], [[1.0]], [[1.0]], [[2.0]])
    >>> P.A.tolist(), P.C.tolist()
    ([[-1.0, 0.0], [2.0, 0.0]], [[1.0, 0.0], [0.0, 1.0]])
    """
    Ap = as_matrix(Ap, "Ap")
    npp = Ap.shape[0]
    Bp = as_matrix(Bp, "Bp", (npp, None))
    m = Bp.shape[1]
    Cp = as_matrix(Cp, "Cp", (None, npp))
    Cpz = as_matrix(Cpz, "Cpz", (None, npp))
    d = Cpz.shape[0]
    Dpz = np.zeros((d, m)) if Dpz is None else as_matrix(Dpz, "Dpz", (d, m))
    pp = Cp.shape[0]
    A = np.block([[Ap, np.zeros((npp, d))], [Cpz, np.zeros((d, d))]])
    B = np.vstack([Bp, Dpz])
    C = np.block([[Cp, np.zeros((pp, d))], [np.zeros((d, npp)), np.eye(d)]])
    Bz = np.vstack([np.zeros((npp, d)), -np.eye(d)])
    Cz = np.hstack([Cpz, np.zeros((d, d))])
    return Plant(A=A, B=B, C=C, Bz=Bz, Cz=Cz, Dz=Dpz, **names)


def load_plant_file(path: str | Path) -> Plant:
    """Read a PLANT.json (:meth:`Plant.from_dict`); a missing file, invalid JSON or a
    malformed plant raises :class:`PlantError` naming the file.

    Examples
    --------
    >>> import json, os, tempfile
    >>> f = os.path.join(tempfile.mkdtemp(), "P.json")
    >>> _ = open(f, "w").write(json.dumps({"A": [[-1.0]], "B": [[1.0]], "C": [[1.0]]}))
    >>> load_plant_file(f).n
    1
    """
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except FileNotFoundError:
        raise PlantError(f"plant file {path} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PlantError(f"{path}: not a readable PLANT.json ({exc})") from None
    try:
        return Plant.from_dict(d)
    except PlantError as exc:
        raise PlantError(f"{path}: {exc}") from None


def tracked_names(plant: Plant) -> tuple[str, ...]:
    """Names of the tracked outputs ``z`` of an augmented (4.5) plant: the integral-error
    outputs ``w_<z>`` (the last ``d`` outputs) without their ``w_`` prefix.

    Examples
    --------
    >>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
    >>> tracked_names(thesis_plant_4_43())
    ('Az',)
    """
    if plant.Cz is None:
        raise PlantError("the plant has no tracked outputs (Cz of the augmented form (4.5))")
    d = plant.Cz.shape[0]
    outs = plant.output_names or tuple(f"y{i}" for i in range(plant.p))
    return tuple(s[2:] if s.startswith("w_") else f"z_{s}" for s in outs[plant.p - d:])
