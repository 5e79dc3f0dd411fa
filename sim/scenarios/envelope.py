"""The flight envelope of a run: which quantities, which limits, and how a violation reads.

A run "diverges" (stops, labelled with the reason) before a step at which a plant state is
non-finite or an envelope quantity is outside ``[lo, hi]``. The nonlinear VFA checks
``|alpha| <= 30 deg``, ``|eta| <= 45 deg``, ``|q| <= 1 rad/s`` and ``10 <= V <= 60 ft/s``
(absolute values); a linear plant checks the states named in the scenario's ``[envelope]``
table (``name = [lo, hi]`` or ``[lo, hi, "unit"]`` in the state's units, or ``name_deg =
[lo, hi]`` in degrees for a state in radians, applied to ``offset + deviation`` with the
``[plant] offsets``), or nothing but finiteness. The limits are run parameters of the
compiled library (``env_lo``, ``env_hi``); the check itself is written twice, in the Python
driver (:func:`Envelope.violation`) and in the C driver, on the same quantities.

Examples
--------
>>> env = Envelope(("q",), (-1.0,), (1.0,), (1.0,), ("rad/s",))
>>> env.violation([1.5])
'|q| = 1.5 rad/s > 1 rad/s'
>>> env.violation([0.5])
''
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["Envelope", "envelope_for", "VFA_ENVELOPE"]

#: The VFA's envelope: (name, lo, hi, display scale, unit).
VFA_ENVELOPE = (("V", 10.0, 60.0, 1.0, "ft/s"),
                ("alpha", -math.radians(30.0), math.radians(30.0), 180.0 / math.pi, "deg"),
                ("q", -1.0, 1.0, 1.0, "rad/s"),
                ("eta", -math.radians(45.0), math.radians(45.0), 180.0 / math.pi, "deg"))
#: Order of the checks in both drivers (first violated limit is reported).
CHECK_ORDER = ("alpha", "eta", "q", "V")


@dataclass(frozen=True)
class Envelope:
    """Envelope quantities, limits and display units."""

    names: tuple[str, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    scale: tuple[float, ...]
    units: tuple[str, ...]

    def __post_init__(self) -> None:
        k = len(self.names)
        if not all(len(v) == k for v in (self.lo, self.hi, self.scale, self.units)):
            raise ValueError("envelope names, limits, scales and units differ in length")
        if any(not lo < hi for lo, hi in zip(self.lo, self.hi, strict=True)):
            raise ValueError(f"envelope limits must satisfy lo < hi: {self.lo}, {self.hi}")

    def violation(self, values: Sequence[float]) -> str:
        """Empty string when every value is finite and inside its limits, else why not."""
        vals = [float(v) for v in values]
        if not all(math.isfinite(v) for v in vals):
            return "non-finite plant state"
        for i in self._order():
            v, lo, hi = vals[i], self.lo[i], self.hi[i]
            if lo <= v <= hi:
                continue
            s = self.scale[i]
            u = f" {self.units[i]}" if self.units[i] else ""
            if math.isclose(lo, -hi):
                return f"|{self.names[i]}| = {abs(v) * s:.4g}{u} > {hi * s:.4g}{u}"
            return f"{self.names[i]} = {v * s:.4g}{u} outside [{lo * s:.4g}, {hi * s:.4g}]{u}"
        return ""

    def _order(self) -> list[int]:
        first = [self.names.index(n) for n in CHECK_ORDER if n in self.names]
        return first + [i for i in range(len(self.names)) if i not in first]


def envelope_for(sc, state_names: Sequence[str]) -> Envelope:
    """The scenario's envelope: the VFA's, or its ``[envelope]`` table for a linear plant."""
    if sc.plant.kind == "nonlinear":
        return Envelope(*(tuple(col) for col in zip(*VFA_ENVELOPE, strict=True)))
    rows = []
    for key, (lo, hi, *unit) in sc.envelope:
        name, deg = (key[:-4], True) if key.endswith("_deg") else (key, False)
        if name not in state_names:
            raise ValueError(f"[envelope].{key}: {name!r} is not a plant state "
                             f"{list(state_names)}")
        k = math.pi / 180.0 if deg else 1.0
        rows.append((name, float(lo) * k, float(hi) * k, 1.0 / k,
                     "deg" if deg else (unit[0] if unit else "")))
    if not rows:
        return Envelope((), (), (), (), ())
    return Envelope(*(tuple(col) for col in zip(*rows, strict=True)))

