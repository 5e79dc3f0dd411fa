"""The one registry of run-time controller kinds.

A kind names its law builder, its configuration record, the initial-value options it takes,
the adaptation gains a scenario's common ``gamma`` sets, and what the design must provide
(the relative degree of the design plant, which fixes the filters). Everything that lists
controller kinds (factory, CLI choices, simulator, code generation, campaigns) reads
:data:`KINDS`.

Examples
--------
>>> list(KINDS)
['baseline', 'rd1', 'rd2', 'rd3', 'rd4', 'rd5', 'clairvoyant']
>>> KINDS["rd3"].gamma_fields
('gamma_omega', 'gamma_phi')
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .baseline import baseline_law, clairvoyant_law
from .config import RD1Config, RD2Config, RD3Config, RDrConfig
from .rd1 import rd1_law
from .rd2 import rd2_law
from .rd3 import rd3_law
from .rdr import make_rdr_builder

__all__ = ["LawKind", "KINDS", "kind_names", "register_kind"]


@dataclass(frozen=True)
class LawKind:
    """One controller kind.

    Attributes
    ----------
    name : str
    build : callable
        ``build(schedule, config, names, **initial_values) -> Law``.
    config : type or None
        Frozen configuration record (None: the law takes no options).
    initial_values : tuple of str
        Keyword options with initial parameter values (e.g. ``Omega0``).
    gamma_fields : tuple of str
        Configuration fields set by a common adaptation gain ``gamma``.
    relative_degree : int or None
        Relative degree of the design plant the law is written for (None: any design with
        ``K`` and ``L``, the baseline).
    description : str
    """

    name: str
    build: Callable
    config: type | None
    initial_values: tuple[str, ...] = ()
    gamma_fields: tuple[str, ...] = ()
    relative_degree: int | None = None
    description: str = ""


KINDS: dict[str, LawKind] = {}


def register_kind(kind: LawKind) -> None:
    """Add a controller kind (its name must be new)."""
    if kind.name in KINDS:
        raise ValueError(f"controller kind {kind.name!r} is already registered")
    KINDS[kind.name] = kind


def kind_names() -> tuple[str, ...]:
    """Registered kinds, in registration order."""
    return tuple(KINDS)


register_kind(LawKind("baseline", baseline_law, None,
                      description="observer-based LQR servo (4.7)-(4.8)"))
register_kind(LawKind("rd1", rd1_law, RD1Config, ("Theta0", "Lambda0"),
                      ("gamma_theta", "gamma_lambda"), 1,
                      "relative degree one, SPR/LTR (4.6)-(4.11), projection (4.56)"))
register_kind(LawKind("rd2", rd2_law, RD2Config, ("Omega0", "psi0"),
                      ("gamma_omega", "gamma_psi"), 2,
                      "relative degree two (5.5)-(5.11), (5.25)"))
register_kind(LawKind("rd3", rd3_law, RD3Config, ("Omega0", "Phi0"),
                      ("gamma_omega", "gamma_phi"), 3,
                      "relative degree three (6.50)-(6.66), high-order tuners (6.80)-(6.86)"))
for _r in (4, 5):  # the general law (7.8)-(7.17); any r via make_rdr_builder / rdr_law
    register_kind(LawKind(f"rd{_r}", make_rdr_builder(_r), RDrConfig, ("Omega0", "Phi0"),
                          ("gamma_omega", "gamma_phi"), _r,
                          f"relative degree {_r}, general law (7.8)-(7.17), tuners of order "
                          f"{_r - 1}"))
register_kind(LawKind("clairvoyant", clairvoyant_law, None,
                      description="the baseline's law and design procedure on the run's true "
                                  "plant (a reference; designed by vfa.sim.loop.clairvoyant)"))
