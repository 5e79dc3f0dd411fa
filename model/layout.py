"""Named layouts of flat vectors: controller states, closed-loop states, run parameters, logs.

Every vector that crosses a layer boundary (a controller state ``xc``, the closed-loop state
``X``, the run parameters ``p``, the exogenous signals ``r``, a log row) is flat. A
:class:`Layout` names its contiguous blocks ``(name, shape)`` (matrices row-major), builds
the matching CasADi pieces block by block and packs/unpacks numeric values, so no code
indexes such a vector with a bare integer. One definition, used by the symbolic laws
(``vfa.controller.runtime``), the generated C (``vfa.codegen``) and the simulator.

Examples
--------
>>> lay = Layout.of([("x", 3), ("Lambda", (2, 2))])
>>> lay.size, lay.slice("Lambda")
(7, slice(3, 7, None))
>>> v = lay.pack({"x": [1, 2, 3], "Lambda": [[1, 0], [0, 1]]})
>>> lay.unpack(v)["Lambda"].tolist()
[[1.0, 0.0], [0.0, 1.0]]
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .lazy import lazy_property

__all__ = ["Layout"]


@dataclass(frozen=True)
class Layout:
    """Ordered blocks ``(name, shape)`` of a flat vector; matrices are stored row-major."""

    blocks: tuple[tuple[str, tuple[int, ...]], ...]

    def __post_init__(self) -> None:
        names = [b[0] for b in self.blocks]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate layout block names in {names}")

    @staticmethod
    def of(items: Iterable[tuple[str, int | tuple[int, ...]]]) -> Layout:
        """Build from ``(name, size_or_shape)`` pairs (a scalar size is a vector block).

        Examples
        --------
        >>> Layout.of([("a", 2), ("B", (2, 3))]).shapes
        {'a': (2,), 'B': (2, 3)}
        """
        blocks = []
        for name, shape in items:
            shp = (int(shape),) if np.isscalar(shape) else tuple(int(s) for s in shape)
            blocks.append((str(name), shp))
        return Layout(tuple(blocks))

    # -- geometry ---------------------------------------------------------------------
    @lazy_property
    def _slices(self) -> dict[str, slice]:
        out, pos = {}, 0
        for n, s in self.blocks:
            k = int(np.prod(s)) if s else 1
            out[n] = slice(pos, pos + k)
            pos += k
        return out

    @property
    def names(self) -> tuple[str, ...]:
        """Block names in order."""
        return tuple(b[0] for b in self.blocks)

    @property
    def shapes(self) -> dict[str, tuple[int, ...]]:
        """Block name -> shape."""
        return dict(self.blocks)

    def shape(self, name: str) -> tuple[int, ...]:
        """Shape of block ``name``."""
        return self.shapes[name]

    @property
    def size(self) -> int:
        """Total number of scalars."""
        return sum(sl.stop - sl.start for sl in self._slices.values())

    def slice(self, name: str) -> slice:
        """Slice of block ``name`` in the flat vector."""
        try:
            return self._slices[name]
        except KeyError:
            raise KeyError(f"layout has no block {name!r}; blocks: {list(self.names)}") from None

    def slices(self) -> dict[str, slice]:
        """All blocks' slices (a copy)."""
        return dict(self._slices)

    def sizes(self) -> dict[str, int]:
        """Block name -> number of scalars."""
        return {n: sl.stop - sl.start for n, sl in self._slices.items()}

    def indices(self, names: Iterable[str]) -> np.ndarray:
        """Flat positions of the named blocks, in the order given."""
        parts = [np.arange(self.slice(n).start, self.slice(n).stop) for n in names]
        return np.concatenate(parts) if parts else np.zeros(0, dtype=int)

    # -- symbolic -----------------------------------------------------------------------
    def split(self, v) -> dict:
        """Split a symbolic column vector into blocks (matrices reshaped row-major)."""
        out = {}
        for n, s in self.blocks:
            part = v[self.slice(n)]
            if len(s) == 2:
                part = ca.reshape(part, s[1], s[0]).T
            out[n] = part
        return out

    def join(self, parts: Mapping[str, object]):
        """Inverse of :meth:`split`: one column vector from symbolic blocks (all required)."""
        missing = [n for n in self.names if n not in parts]
        if missing:
            raise KeyError(f"blocks {missing} missing (layout {list(self.names)})")
        cols = []
        for n, s in self.blocks:
            x = parts[n]
            if len(s) == 2:
                if tuple(x.shape) != s:
                    raise ValueError(f"block {n!r} has shape {x.shape}, expected {s}")
                x = ca.reshape(x.T, int(np.prod(s)), 1)
            cols.append(x)
        return ca.vertcat(*cols) if cols else ca.SX(0, 1)

    # -- numeric ------------------------------------------------------------------------
    def pack(self, values: Mapping[str, object], fill_zero: bool = False) -> np.ndarray:
        """Flat numeric vector from a dict of block values.

        A missing block raises, or is zero with ``fill_zero``; a value whose size differs
        from the block raises (a scalar fills the whole block).
        """
        unknown = sorted(set(values) - set(self.names))
        if unknown:
            raise KeyError(f"unknown layout block(s) {unknown}; blocks: {list(self.names)}")
        v = np.zeros(self.size)
        for n, s in self.blocks:
            if n not in values:
                if fill_zero:
                    continue
                raise KeyError(f"value for layout block {n!r} missing")
            a = np.asarray(values[n], dtype=float)
            k = int(np.prod(s)) if s else 1
            if a.size == 1 and k != 1:
                a = np.full(k, float(a.reshape(-1)[0]))
            if a.size != k:
                raise ValueError(f"layout block {n!r} needs shape {s}, got {a.shape}")
            v[self.slice(n)] = a.reshape(-1)
        return v

    def unpack(self, v) -> dict[str, np.ndarray]:
        """Dict of block values (reshaped views) from a flat vector (last axis)."""
        v = np.asarray(v)
        if v.shape[-1] != self.size:
            raise ValueError(f"vector has {v.shape[-1]} entries, the layout {self.size}")
        return {n: v[..., self.slice(n)].reshape(v.shape[:-1] + s) for n, s in self.blocks}

    def to_json(self) -> list:
        """JSON-ready description ``[[name, shape, start, stop], ...]``."""
        return [[n, list(s), self.slice(n).start, self.slice(n).stop] for n, s in self.blocks]
