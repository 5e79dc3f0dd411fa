"""Input groups: named linear combinations of the raw inputs (trim and design inputs).

A group maps one number to the raw input vector, ``u = sum_g value_g w_g``. The standard
groups of a model (thesis 4.3.2: "the 6 tails were divided into two groups ... same
magnitude but opposite sign"; "the 15 engines were also divided into two groups"):

==========  ================================================================
``T``       total thrust shared equally by all engines (lbf)
``de``      all elevators together (rad)
``da``      all ailerons together (rad; only if the model has ailerons)
``T_diff``  differential thrust: + on every left engine, - on every right one (lbf each)
``de_diff`` antisymmetric elevators: + left, - right (rad; rolls right)
==========  ================================================================

:func:`three_wing_groups` gives the 3-wing model's inputs ``T, d_ac, d_ao, d_ec, d_eo``.

Examples
--------
>>> from vfa.model.flex.parameters import three_wing_parameters
>>> from vfa.model.flex.geometry import panel_layout
>>> g = three_wing_groups(panel_layout(three_wing_parameters()))
>>> g["d_ao"].tolist()
[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0]
"""

from __future__ import annotations

import numpy as np

from .geometry import PanelLayout

__all__ = ["standard_groups", "three_wing_groups", "group_matrix", "THREE_WING_INPUTS"]

#: The 3-wing model's inputs in the N = 3 model.
THREE_WING_INPUTS = ("T", "d_ac", "d_ao", "d_ec", "d_eo")


def _weights(lay: PanelLayout, pick) -> np.ndarray:
    """Weight vector with ``pick(kind, side)`` for every raw input ``kind_label``."""
    w = np.zeros(len(lay.input_names))
    for i, name in enumerate(lay.input_names):
        kind, label = name.split("_", 1)
        side = 0 if label == "C" else (1 if label[0] == "R" else -1)
        w[i] = pick(kind, side)
    return w


def standard_groups(lay: PanelLayout) -> dict[str, np.ndarray]:
    """The standard groups of the module table (those the layout supports)."""
    n_eng = sum(n.startswith("T_") for n in lay.input_names)
    out = {}
    if n_eng:
        out["T"] = _weights(lay, lambda k, s: 1.0 / n_eng if k == "T" else 0.0)
        out["T_diff"] = _weights(lay, lambda k, s: -float(s) if k == "T" else 0.0)
    if any(n.startswith("de_") for n in lay.input_names):
        out["de"] = _weights(lay, lambda k, s: 1.0 if k == "de" else 0.0)
        out["de_diff"] = _weights(lay, lambda k, s: -float(s) if k == "de" else 0.0)
    if any(n.startswith("da_") for n in lay.input_names):
        out["da"] = _weights(lay, lambda k, s: 1.0 if k == "da" else 0.0)
    return out


def three_wing_groups(lay: PanelLayout) -> dict[str, np.ndarray]:
    """``T`` (a third per engine), ``d_ac``/``d_ec`` (centre), ``d_ao``/``d_eo`` (outer)."""
    if lay.labels != ("L1", "C", "R1"):
        raise ValueError(f"three_wing_groups needs the 3-panel layout, got panels {lay.labels}")

    def surf(kind, centre):
        return lambda k, s: float(k == kind and (s == 0) == centre)
    return {"T": _weights(lay, lambda k, s: 1.0 / 3.0 if k == "T" else 0.0),
            "d_ac": _weights(lay, surf("da", True)), "d_ao": _weights(lay, surf("da", False)),
            "d_ec": _weights(lay, surf("de", True)), "d_eo": _weights(lay, surf("de", False))}


def group_matrix(groups: dict[str, np.ndarray], names) -> np.ndarray:
    """``(n_u, len(names))`` matrix whose columns are the named groups' weights."""
    missing = [n for n in names if n not in groups]
    if missing:
        raise ValueError(f"unknown input group(s) {missing}; known: {sorted(groups)}")
    return np.column_stack([groups[n] for n in names])
