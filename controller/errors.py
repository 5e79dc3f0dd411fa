"""Typed, user-facing errors of the controller design layer.

Every failure the design procedure can detect is a subclass of :class:`ValueError`
(the CLI dispatcher prints ``vfa CMD: error: MSG`` for those) and its message names
the violated assumption or condition, e.g.
``Assumption 4.4 violated: rank(CB) = 1 < m = 2``.

Examples
--------
>>> from vfa.controller.errors import AssumptionError
>>> e = AssumptionError("4.4", "rank(CB) = 1 < m = 2")
>>> str(e)
'Assumption 4.4 violated: rank(CB) = 1 < m = 2'
>>> e.assumption
'4.4'
"""

from __future__ import annotations


class ControllerError(ValueError):
    """Base class of all controller-layer errors (a ``ValueError``)."""


class PlantError(ControllerError):
    """A plant record is malformed (wrong shapes, non-finite entries, missing keys)."""


class AssumptionError(ControllerError):
    """A thesis assumption (e.g. 4.1-4.6, 5.x, 6.x, 7.x) does not hold for the plant.

    Parameters
    ----------
    assumption : str
        The thesis label, e.g. ``"4.4"``; shown as ``Assumption 4.4 violated: ...``.
    detail : str
        What was measured, e.g. ``"rank(CB) = 1 < m = 2"``.
    value : float or None
        Optional measured number (for programmatic use).
    """

    def __init__(self, assumption: str, detail: str, value: float | None = None):
        self.assumption = str(assumption)
        self.detail = detail
        self.value = value
        super().__init__(f"Assumption {self.assumption} violated: {detail}")


class DesignError(ControllerError):
    """A design step could not produce a valid result (e.g. squaring-up gave unstable
    transmission zeros, a Riccati equation has no stabilising solution, a requested
    parameter violates its bound). ``retryable = False``: a design is deterministic, so a
    campaign does not retry a run refused by it (e.g. the clairvoyant's design on a sampled
    true plant that the design rules cannot certify)."""

    retryable = False


class CertificateError(DesignError):
    """An SPR/KYP certificate was required to verify and did not."""
