"""Names and defaults of the scenario format shared by the record
(:mod:`vfa.sim.scenarios.scenario`)
and the declared file schema (:mod:`vfa.sim.scenarios.scenario_schema`).

Examples
--------
>>> PLANT_KINDS, "clairvoyant" in DESIGN_KINDS
(('nonlinear', 'linear', 'random'), False)
"""

from __future__ import annotations

from vfa.controller.runtime import KINDS

__all__ = ["DEFAULT_DT", "PLANT_KINDS", "LINEAR_KINDS", "DESIGN_KINDS", "VFA_TRACKED",
           "VFA_OUTPUTS", "THETA_STATES_DEFAULT", "SIGNAL_UNITS", "GUST_CHANNELS",
           "AZ_OUTPUTS"]

#: Default RK4 step (s). The stiffest closed-loop modes measured on the linearizations of the
#: rd1..rd3 designs are reported in ``sim/README.md``; RK4 is stable for |lambda dt| < 2.78.
DEFAULT_DT = 0.005
PLANT_KINDS = ("nonlinear", "linear", "random")
#: Plant kinds simulated as a linear plant of the class (2.2) in deviation variables.
LINEAR_KINDS = ("linear", "random")
#: Keys of a [design] table: the law kinds with a design of their own (the clairvoyant runs
#: the baseline's design procedure, so a [design].clairvoyant table would be ignored).
DESIGN_KINDS = tuple(k for k in KINDS if k != "clairvoyant")
#: Command channels of the nonlinear VFA (a linear plant's are its tracked outputs).
VFA_TRACKED = ("eta_deg", "az")
#: Measured outputs of the nonlinear VFA (what ``[sensors].outputs`` names).
VFA_OUTPUTS = ("q", "eta", "Az")
THETA_STATES_DEFAULT = ("V", "alpha", "theta", "q", "eta", "etadot")
#: Units of the noise and sine amplitudes on angle channels.
SIGNAL_UNITS = ("deg", "rad")
#: Disturbance channels of a gust (ft/s).
GUST_CHANNELS = ("u_g", "w_g")
#: The tracked A_z of the VFA: the linear row at the trim or the nonlinear acceleration.
AZ_OUTPUTS = ("linear", "nonlinear")
