"""Typed, user-facing errors of the campaign layer.

Both subclass :class:`ValueError` / :class:`RuntimeError`, so the ``vfa`` dispatcher prints
``vfa campaign: error: MSG`` and exits 2.

Examples
--------
>>> str(CampaignSpecError("parameters.x: unknown dist 'beta'"))
"parameters.x: unknown dist 'beta'"
"""

from __future__ import annotations

__all__ = ["CampaignError", "CampaignSpecError"]


class CampaignSpecError(ValueError):
    """The campaign spec (TOML) is malformed or inconsistent; the message names the key."""


class CampaignError(RuntimeError):
    """The campaign cannot run (e.g. the output directory belongs to another spec)."""
