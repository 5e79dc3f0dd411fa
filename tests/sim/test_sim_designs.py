"""The simulator's VFA designs are the tables' designs without the margin analysis
(``vfa.sim.loop.controllers.SIM_DESIGN_OVERRIDES``): every gain and certificate the law uses is
the same, and no margins are computed on the ``vfa sim`` path."""

from __future__ import annotations

import numpy as np
import pytest
from vfa.controller.tables import TABLE_PARAMS, design_point
from vfa.sim.loop.controllers import _vfa_point, build_design, sim_design_params
from vfa.sim.scenarios.scenario import load_scenario

#: Every array a law reads from an rd design record.
_GAINS = ("K", "L", "S", "Cbar", "Rinv", "P", "B_s1", "Bbar1", "coeffs")


def test_sim_params_switch_off_only_the_margins():
    assert sim_design_params("rd3") == {"rd3": {"margins": False}}
    assert sim_design_params("rd2") == {"rd2": {"margins": False}}
    assert sim_design_params("rd1") == {"rd1": {}}  # rd1's tables never ask for margins
    assert TABLE_PARAMS["rd3"]["margins"] is True     # the tables keep theirs


@pytest.mark.parametrize("kind", ["rd2", "rd3"])
def test_sim_design_equals_table_design_but_for_the_margins(kind):
    sc = load_scenario("fig6-1b").replace(controller=(("gains", "fixed"),))
    sim = build_design(sc, kind)
    table = design_point(_vfa_point(sc, None), (kind,))[kind]
    for name in _GAINS:
        np.testing.assert_array_equal(getattr(sim, name), getattr(table, name), err_msg=name)
    assert sim.eps == table.eps
    assert sim.spr.certified and sim.spr.to_dict() == table.spr.to_dict()
    assert "gm_db" not in str(sim.extras) and "margins" in str(table.extras)
