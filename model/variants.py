"""The two model variants, ``thesis`` and ``corrected``, as explicit convention switches.

Each field of :class:`Conventions` is one place where the model that reproduces the thesis'
numbers (``thesis``) differs from the physically consistent one (``corrected``); ``True``
selects the corrected form. ``build_model(variant=...)`` uses the presets; a study of one
difference at a time passes ``conventions=`` explicitly and gets ``variant == "custom"``
(never a silent mix).

=====================  ==============================================  ==========================
field                  thesis (False)                                  corrected (True)
=====================  ==============================================  ==========================
``local_qbar_drag``    wing drag of every panel uses vehicle qb        local qb_i
``tail_drag``          no tail drag                                    qb_i S_t (CD0 + kD CLt^2)
``outer_lever``        outer lever l_o = s/2 - (s/3) sin eta           l_o = (s/6) sin eta
``hinge_d1``           d1 = (s/2) m* (wdot ce - w se etadot            d1 = (s/2) m* (wdot ce
                       - (2s/3) ce se etadot^2)                        - (s/3) se ce etadot^2)
``hinge_d2``           d2 = ... - (s/2) m* ce u q                      ... + (s/2) m* ce u q
``hinge_d3``           d3 = I*xx + m* (s^2/4 + (s^2/6) cos(eta^2))     I*xx + m* (s^2/4
                       [sic: cosine of eta squared]                    - (s^2/6) cos^2 eta)
=====================  ==============================================  ==========================

Examples
--------
>>> Conventions.of("thesis").tail_drag
False
>>> Conventions.of("corrected") == Conventions(*[True] * 6)
True
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

VARIANTS: tuple[str, ...] = ("thesis", "corrected")


@dataclass(frozen=True)
class Conventions:
    """Convention switches (``True`` = corrected form); see the module table."""

    local_qbar_drag: bool = False
    tail_drag: bool = False
    outer_lever: bool = False
    hinge_d1: bool = False
    hinge_d2: bool = False
    hinge_d3: bool = False

    @staticmethod
    def of(variant: str) -> Conventions:
        """The preset of ``variant`` (``"thesis"``: all False, ``"corrected"``: all True)."""
        check_variant(variant)
        flag = variant == "corrected"
        return Conventions(**{f.name: flag for f in dataclasses.fields(Conventions)})

    def name(self) -> str:
        """``"thesis"``, ``"corrected"`` or ``"custom"``."""
        for v in VARIANTS:
            if self == Conventions.of(v):
                return v
        return "custom"

    def as_dict(self) -> dict[str, bool]:
        """Plain dict of the switches (for ``meta``)."""
        return dataclasses.asdict(self)


def check_variant(variant: str) -> str:
    """Return ``variant`` if it is ``"thesis"`` or ``"corrected"``, else raise ValueError."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown model variant {variant!r}; expected one of {VARIANTS}")
    return variant
