"""Signal names of a law, from its design point (``LawMatrices``) with optional overrides.

Examples
--------
>>> import numpy as np
>>> from vfa.controller.runtime.gains import LawMatrices
>>> M = LawMatrices(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.eye(2)[:, :1], C=np.eye(2),
...                 Bz=np.array([[0.0], [-1.0]]), K=np.zeros((1, 2)), L=np.eye(2), d=1,
...                 y_names=("q", "w_Az"), u_names=("delta_e",))
>>> law_names(M)
{'names': ('q', 'Az'), 'z_names': ('Az',), 'u_names': ('delta_e',)}
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from .gains import LawMatrices

__all__ = ["law_names"]


def law_names(ref: LawMatrices, names: Mapping[str, Sequence[str]] | None = None) -> dict:
    """``{"names": y_names, "z_names", "u_names"}``: ``y = [y_p; z]`` from the design's output
    names (integral errors ``w_<z>`` stand for their tracked output ``<z>``), overridable with
    ``names={"y_names": ..., "z_names": ..., "u_names": ...}``."""
    names = dict(names or {})
    unknown = sorted(set(names) - {"y_names", "z_names", "u_names"})
    if unknown:
        raise ValueError(f"unknown name list(s) {unknown}; allowed: y_names, z_names, u_names")
    z = tuple(names.get("z_names") or ref.tracked_names())
    y = tuple(names.get("y_names") or (tuple(ref.measured_names()[: ref.p - ref.d]) + z))
    u = tuple(names.get("u_names") or ref.input_names())
    if len(y) != ref.p or len(z) != ref.d or len(u) != ref.m:
        raise ValueError(f"names {y}, {z}, {u} do not match the design dimensions "
                         f"p = {ref.p}, d = {ref.d}, m = {ref.m}")
    return {"names": y, "z_names": z, "u_names": u}
