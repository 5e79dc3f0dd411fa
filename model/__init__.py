"""vfa.model: the nonlinear 3-wing VFA model (Gibson et al. 2011; Qu 2016 ch. 2).

Public API
----------
>>> import numpy as np
>>> from vfa.model import build_model, trim, linearize
>>> m = build_model(variant="thesis")
>>> tp = trim(m, V0=30.0, h0=40000.0, eta0=np.deg2rad(10), etadot0=0.0)
>>> lin = linearize(m, tp)
>>> lin.mode("phugoid").stable
True
"""

from .atmosphere import density
from .dynamics import (
    DISTURBANCE_NAMES,
    DISTURBANCE_UNITS,
    INPUT_NAMES,
    INPUT_UNITS,
    STATE_NAMES,
    STATE_UNITS,
    VFAModel,
    build_model,
)
from .grid import (
    DEFAULT_ETA0_DEG,
    DEFAULT_ETADOT0_DEG_S,
    GridRecord,
    TrimGridFile,
    load_trim_grid,
    trim_grid,
    write_trim_grid,
)
from .linearize import STATE_NAMES6, Linearization, linearize
from .modes import Mode, identify_modes
from .parameters import VFAParameters
from .trim import (
    DEFAULT_HOLD,
    TRIM_TOL,
    TRIM_VARIABLES,
    TrimBounds,
    TrimInfeasibleError,
    TrimPoint,
    trim,
)
from .variants import VARIANTS, Conventions

__all__ = [
    "DEFAULT_ETA0_DEG", "DEFAULT_ETADOT0_DEG_S", "DEFAULT_HOLD", "DISTURBANCE_NAMES",
    "DISTURBANCE_UNITS", "INPUT_NAMES", "INPUT_UNITS", "STATE_NAMES", "STATE_NAMES6",
    "STATE_UNITS", "TRIM_TOL", "TRIM_VARIABLES", "VARIANTS", "Conventions", "GridRecord",
    "Linearization", "Mode", "TrimBounds", "TrimGridFile", "TrimInfeasibleError", "TrimPoint",
    "VFAModel", "VFAParameters", "build_model", "density", "identify_modes", "linearize",
    "load_trim_grid", "trim", "trim_grid", "write_trim_grid",
]
