"""Which observer gain a design record carries: the one accessor every consumer uses.

``L_rho`` for rd1 (4.28), ``L_v`` for obltr (4.37), ``L`` for rd2, rd3 and rd-r; an LQR
record has none. Kept apart from :mod:`.design_analysis` so that light consumers (the
usability floor, the simulator's defaults) do not load python-control.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["observer_gain"]


def observer_gain(record: Any) -> tuple[np.ndarray, str] | None:
    """``(L, label)`` of the baseline observer of ``record``: ``L_rho`` (rd1), ``L_v``
    (obltr), ``L`` (rd2, rd3, rd); None for an LQR record (no observer).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> observer_gain(SimpleNamespace(kind="lqr", K=np.ones((1, 2)))) is None
    True
    """
    if getattr(record, "L_rho", None) is not None:
        return np.asarray(record.L_rho, dtype=float), "L_rho"
    if getattr(record, "L_v", None) is not None:
        return np.asarray(record.L_v, dtype=float), "L_v"
    if getattr(record, "L", None) is not None:
        return np.asarray(record.L, dtype=float), "L"
    return None
