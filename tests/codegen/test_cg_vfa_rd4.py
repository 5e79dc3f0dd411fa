"""The shipped ``vfa-rd4`` scenario (nonlinear VFA, third-order actuators, relative degree 4)
with the general law ``rd4`` on both backends: the compiled record equals the Python one to
1e-9 on a stable window of the loop.

The window: the scenario with its commands moved to start at 5 s (``conftest.vfa_rd4``) and
40 s long. The full run leaves the envelope 60 s after the first dihedral step
(sim/NOTES.md section 15), so 35 s after the step the loop is still inside it and every
signal and parameter moves; nothing special to r = 4 is used (the scenario's own design,
schedule and options, as ``vfa sim vfa-rd4 --controller rd4``).
"""

from __future__ import annotations

import warnings

import numpy as np
from vfa.sim.controllers import build_controller
from vfa.sim.simulate import simulate

TOL = 1e-9
ARRAYS = ("t", "x", "u", "y", "z", "z_cmd", "params", "delta", "delta_rate", "surf")


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


def test_vfa_rd4_compiled_equals_python(vfa_rd4, build_dir):
    """Both records stay inside the envelope to 40 s and agree to 1e-9 relative per array
    and per end state; the parameter changes agree to 1e-9 relative to their own size; the
    loop is not at rest (the dihedral moves toward the 11 deg command, the parameters
    adapt)."""
    sc, plant = vfa_rd4
    sc = sc.replace(t_final=40.0)
    assert sc.actuators.order == 3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        law = build_controller(sc, "rd4")
        rp = simulate(sc, law, plant=plant)
        rc = simulate(sc, law, plant=plant, backend="compiled", build_dir=build_dir)
    assert law.name.startswith("rd4")
    assert not rp.diverged and not rc.diverged, (rp.reason, rc.reason)
    assert rp.n_steps == rc.n_steps and rp.t[-1] == rc.t[-1] == sc.t_final
    for name in ARRAYS:
        a, b = getattr(rp, name), getattr(rc, name)
        assert a.shape == b.shape, name
        if a.size:
            assert np.all(np.isfinite(a)), name
            assert _rel(a, b) <= TOL, (name, _rel(a, b))
    for name in ("xc0", "x_final", "xc_final"):
        assert _rel(getattr(rp, name), getattr(rc, name)) <= TOL, name
    dp, dc = rp.params - rp.params[0], rc.params - rc.params[0]
    assert np.abs(dp).max() > 1e-4
    assert _rel(dp, dc) <= TOL, _rel(dp, dc)
    assert rp.z[-1, 0] - rp.z[0, 0] > np.radians(0.2)   # eta (rad) moves up (0.44 deg at 40 s)
