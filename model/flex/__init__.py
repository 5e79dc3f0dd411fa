"""vfa.model.flex: the N-panel flexible aircraft (a Vulture-class stand-in, thesis 2.2.2).

A chain of hinged panels (springs and dampers at every hinge) with Gibson's strip
aerodynamics per panel, distributed engines and booms with tail elevators, in 6 degrees of
freedom; exact trims and linearizations at hundreds of states. With N = 3 and symmetric
motion it is the 3-wing model of :mod:`vfa.model` (``corrected``). See ``model/README.md``,
section "The N-panel aircraft".

>>> from vfa.model.flex import build_flex_model, three_wing_parameters
>>> build_flex_model(three_wing_parameters()).n_x
16
"""

from .geometry import RIGID_STATES, PanelLayout, panel_label, panel_layout
from .groups import THREE_WING_INPUTS, group_matrix, standard_groups, three_wing_groups
from .linearize import FlexLinearization, linearize_flex, linearize_point
from .model import FlexModel, build_flex_model
from .parameters import FlexParameters, spread_panels, three_wing_parameters, vulture_parameters
from .trim import FLEX_TRIM_TOL, SHAPES, FlexTrim, trim_flex

__all__ = [
    "FLEX_TRIM_TOL", "RIGID_STATES", "SHAPES", "THREE_WING_INPUTS", "FlexLinearization",
    "FlexModel", "FlexParameters", "FlexTrim", "PanelLayout", "build_flex_model",
    "group_matrix", "linearize_flex", "linearize_point", "panel_label", "panel_layout",
    "spread_panels", "standard_groups", "three_wing_groups", "three_wing_parameters", "trim_flex",
    "vulture_parameters",
]
