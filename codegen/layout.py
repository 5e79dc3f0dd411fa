"""Named layouts of flat vectors (states, parameters, exogenous signals, logged signals).

The generated C functions take flat ``double`` arrays. A :class:`Layout` names the
contiguous blocks of such an array, builds the matching CasADi symbols block by block and
packs/unpacks numeric values, so no code indexes a vector with a bare integer.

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


@dataclass(frozen=True)
class Layout:
    """Ordered blocks ``(name, shape)``; matrices are stored row-major."""

    blocks: tuple[tuple[str, tuple[int, ...]], ...]

    @staticmethod
    def of(items: Iterable[tuple[str, int | tuple[int, ...]]]) -> Layout:
        """Build from ``(name, size_or_shape)`` pairs."""
        blocks = []
        for name, shape in items:
            shp = (int(shape),) if np.isscalar(shape) else tuple(int(s) for s in shape)
            blocks.append((name, shp))
        names = [b[0] for b in blocks]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate layout block names in {names}")
        return Layout(tuple(blocks))

    @property
    def names(self) -> tuple[str, ...]:
        """Block names in order."""
        return tuple(b[0] for b in self.blocks)

    def shape(self, name: str) -> tuple[int, ...]:
        """Shape of block ``name``."""
        return dict(self.blocks)[name]

    @property
    def size(self) -> int:
        """Total number of scalars."""
        return sum(int(np.prod(s)) for _, s in self.blocks)

    def slice(self, name: str) -> slice:
        """Slice of block ``name`` in the flat vector."""
        pos = 0
        for n, s in self.blocks:
            k = int(np.prod(s))
            if n == name:
                return slice(pos, pos + k)
            pos += k
        raise KeyError(f"layout has no block {name!r}; blocks: {list(self.names)}")

    def slices(self) -> dict[str, slice]:
        """All blocks' slices."""
        return {n: self.slice(n) for n in self.names}

    def split(self, v) -> dict[str, ca.SX]:
        """Split a symbolic vector into blocks (matrices reshaped row-major)."""
        out = {}
        for n, s in self.blocks:
            part = v[self.slice(n)]
            if len(s) == 2:
                part = ca.reshape(part, s[1], s[0]).T
            out[n] = part
        return out

    def pack(self, values: Mapping[str, object]) -> np.ndarray:
        """Flat numeric vector from a dict of block values (missing blocks raise)."""
        v = np.zeros(self.size)
        for n, s in self.blocks:
            if n not in values:
                raise KeyError(f"value for layout block {n!r} missing")
            a = np.asarray(values[n], dtype=float)
            if a.size != int(np.prod(s)):
                raise ValueError(f"layout block {n!r} needs shape {s}, got {a.shape}")
            v[self.slice(n)] = a.reshape(-1)
        return v

    def unpack(self, v: np.ndarray) -> dict[str, np.ndarray]:
        """Dict of block values (reshaped) from a flat vector (last axis)."""
        v = np.asarray(v)
        return {n: v[..., self.slice(n)].reshape(v.shape[:-1] + s) for n, s in self.blocks}

    def to_json(self) -> list:
        """JSON-ready description ``[[name, shape, start, stop], ...]``."""
        return [[n, list(s), self.slice(n).start, self.slice(n).stop] for n, s in self.blocks]
