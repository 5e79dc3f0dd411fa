"""Shared machinery of the run-time controllers: state layout, measurement split, config.

Examples
--------
>>> lay = StateLayout((("w_z", (2,)), ("Theta", (3, 2))))
>>> lay.n, lay.slices["Theta"], lay.shapes["Theta"]
(8, slice(2, 8, None), (3, 2))
>>> x = lay.pack({"w_z": [1, 2], "Theta": [[1, 2], [3, 4], [5, 6]]})
>>> lay.unpack(x)["Theta"][2].tolist()
[5.0, 6.0]
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .gains import FixedMatrices, LawMatrices, ScheduledMatrices

__all__ = ["StateLayout", "ControllerBase", "as_schedule"]


@dataclass(frozen=True)
class StateLayout:
    """Contiguous named components of a controller state (row-major matrices).

    Examples
    --------
    >>> StateLayout((("a", (2, 2)),)).n
    4
    """

    components: tuple[tuple[str, tuple[int, ...]], ...]

    def __post_init__(self) -> None:
        slices, shapes, sizes, pos = {}, {}, {}, 0
        for name, shape in self.components:
            if name in slices:
                raise ValueError(f"duplicate controller state component {name!r}")
            size = int(np.prod(shape)) if shape else 1
            slices[name] = slice(pos, pos + size)
            shapes[name] = tuple(int(s) for s in shape)
            sizes[name] = size
            pos += size
        object.__setattr__(self, "_slices", slices)
        object.__setattr__(self, "_shapes", shapes)
        object.__setattr__(self, "_sizes", sizes)
        object.__setattr__(self, "_n", pos)

    @property
    def slices(self) -> dict[str, slice]:
        """Component name -> slice into ``xc``."""
        return dict(self._slices)

    @property
    def shapes(self) -> dict[str, tuple[int, ...]]:
        """Component name -> shape."""
        return dict(self._shapes)

    @property
    def n(self) -> int:
        """Total number of states."""
        return self._n

    def unpack(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        """Views of ``xc`` reshaped per component."""
        xc = np.asarray(xc, dtype=float)
        if xc.shape != (self._n,):
            raise ValueError(f"controller state has shape {xc.shape}, expected ({self._n},)")
        sh = self._shapes
        return {k: xc[sl].reshape(sh[k]) for k, sl in self._slices.items()}

    def pack(self, parts: Mapping[str, Sequence | np.ndarray]) -> np.ndarray:
        """Flatten components (missing ones are zero) into one state vector."""
        unknown = set(parts) - set(self._slices)
        if unknown:
            raise ValueError(f"unknown controller state component(s) {sorted(unknown)}")
        chunks = []
        for k, size in self._sizes.items():
            v = parts.get(k)
            if v is None:
                chunks.append(np.zeros(size))
            else:
                a = np.asarray(v, dtype=float)
                chunks.append(np.broadcast_to(a, self._shapes[k]).ravel() if a.size != size
                              else a.ravel())
        return np.concatenate(chunks) if chunks else np.zeros(0)


def as_schedule(design_or_tables) -> FixedMatrices | ScheduledMatrices:
    """Wrap a ``LawMatrices`` / schedule / D1-D2 record into an object with ``at(sched)``."""
    from .gains import law_matrices_from_record

    if isinstance(design_or_tables, (FixedMatrices, ScheduledMatrices)):
        return design_or_tables
    if hasattr(design_or_tables, "at") and hasattr(design_or_tables, "reference"):
        return design_or_tables
    return FixedMatrices(law_matrices_from_record(design_or_tables))


class ControllerBase:
    """Common parts: names, layout, measurement split ``y = [y_p; z]``.

    Subclasses define ``name``, ``_layout`` (a :class:`StateLayout`), ``feedthrough``,
    ``initial_parts()`` and ``evaluate(t, xc, y, z_cmd, sched) -> (u, xc_dot)``.
    """

    name = "controller"
    feedthrough = False

    def __init__(self, gains: FixedMatrices | ScheduledMatrices, layout: StateLayout,
                 names: Mapping[str, Sequence[str]] | None = None):
        self.gains = gains
        ref: LawMatrices = gains.reference
        self._ref = ref
        self._layout = layout
        names = dict(names or {})
        self.z_names = tuple(names.get("z_names") or ref.tracked_names())
        yp = ref.measured_names()[: ref.p - ref.d]
        self.y_names = tuple(names.get("y_names") or (tuple(yp) + self.z_names))
        self.u_names = tuple(names.get("u_names") or ref.input_names())
        if len(self.y_names) != ref.p or len(self.z_names) != ref.d:
            raise ValueError("controller names do not match the design dimensions")
        if self.gains.scheduled:
            self.name = f"{self.name}+sched"

    # -- interface attributes -----------------------------------------------------------
    @property
    def layout(self) -> dict[str, slice]:
        """Named components of ``xc``."""
        return self._layout.slices

    @property
    def shapes(self) -> dict[str, tuple[int, ...]]:
        """Shapes of the components."""
        return self._layout.shapes

    @property
    def n_xc(self) -> int:
        """Controller state dimension."""
        return self._layout.n

    def unpack(self, xc: np.ndarray) -> dict[str, np.ndarray]:
        """Named views of a controller state."""
        return self._layout.unpack(xc)

    def pack(self, parts: Mapping[str, np.ndarray]) -> np.ndarray:
        """Controller state from named parts."""
        return self._layout.pack(parts)

    def initial_state(self) -> np.ndarray:
        """``xc(0)``: observer and filters at zero, parameters at their initial values."""
        return self._layout.pack(self.initial_parts())

    def initial_parts(self) -> dict[str, np.ndarray]:  # pragma: no cover - overridden
        return {}

    # -- measurements ---------------------------------------------------------------------
    def split_measurements(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``y = [y_p; z]`` -> ``(y_p, z)``."""
        y = np.asarray(y, dtype=float).ravel()
        if y.shape != (self._ref.p,):
            raise ValueError(f"measurement y has {y.size} entries, expected {self._ref.p}"
                             f" ({', '.join(self.y_names)})")
        k = self._ref.p - self._ref.d
        return y[:k], y[k:]

    @staticmethod
    def augmented_output(y_p: np.ndarray, w_z: np.ndarray) -> np.ndarray:
        """The thesis' augmented measurement ``y = C x = [y_p; w_z]`` (4.4)."""
        return np.concatenate([y_p, w_z])

    # -- interface methods ----------------------------------------------------------------
    def derivative(self, t, xc, y, z_cmd, sched):
        """``d xc/dt`` (pure)."""
        return self.evaluate(t, xc, y, z_cmd, sched)[1]

    def output(self, t, xc, y, z_cmd, sched):
        """``u`` (pure)."""
        return self.evaluate(t, xc, y, z_cmd, sched)[0]

    def evaluate(self, t, xc, y, z_cmd, sched):  # pragma: no cover - overridden
        raise NotImplementedError

    def adaptive_parameters(self, xc: np.ndarray) -> np.ndarray:
        """Flattened adaptive parameters (components listed in ``parameter_components``)."""
        parts = self.unpack(xc)
        comps = getattr(self, "parameter_components", ())
        if not comps:
            return np.zeros(0)
        return np.concatenate([parts[k].ravel() for k in comps])

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name}: n_xc={self.n_xc}>"


def parameter_rate(name: str, theta: np.ndarray, direction: np.ndarray, gamma: float,
                   cfg, *, zeros=np.zeros_like, project=None) -> np.ndarray:
    """Rate of a matrix parameter ``theta`` whose unmodified law is ``gamma * direction``.

    Applies, in this order, sigma-modification (6.92) (``direction - (sigma/gamma) theta``,
    i.e. ``theta_dot = gamma direction - sigma theta``) and, when ``cfg.projection`` has a
    bound for ``name``, the column-wise projection (4.56); ``cfg.adapt = False`` or
    ``gamma = 0`` freezes the parameter. ``zeros`` and ``project`` supply the array
    primitives (NumPy by default; ``vfa.codegen`` passes its CasADi ones).

    Examples
    --------
    >>> from vfa.controller.runtime.config import RD1Config
    >>> parameter_rate("Theta", np.ones((1, 1)), np.ones((1, 1)), 2.0,
    ...                RD1Config(sigma=1.0)).tolist()
    [[1.0]]
    """
    if project is None:
        from .projection import proj_columns as project

    if not cfg.adapt or gamma == 0.0:
        return zeros(theta)
    Y = direction
    if cfg.sigma:
        Y = Y - (cfg.sigma / gamma) * theta
    bound = cfg.projection.get(name)
    if bound is None:
        return gamma * Y
    return project(theta, Y, float(bound), float(cfg.proj_eps), float(gamma))


def sign_matrix(cfg, m: int) -> np.ndarray:
    """``sign(Lambda*)`` as a diagonal matrix (Assumptions 4.5 / 6.7)."""
    s = cfg.lambda_sign
    if s is None:
        return np.eye(m)
    if len(s) != m:
        raise ValueError(f"lambda_sign has {len(s)} entries, expected m = {m}")
    return np.diag(s)
