"""rd3 as Theorem 6.2 states it (mu of (6.84), the exponential tuner step) on the matched
linear plant: the chapter-6 design plant (6.89) of the reference trim as the true plant
with a matched input uncertainty Lambda* = diag(0.5, 0.8) (Assumption 6.7: diagonal, known
sign), the chapter-6 command profile (issue 13, "Gamma = 1e3 on the matched linear plant").

Measured (600 s, compiled backend): gamma = 100 bounded at 5 and 1 ms (identical), max
|e_y| 1.3e-3 (0-100 s) -> 6.2e-6 (100-300 s); gamma = 1e3 diverges at 76.9 s with 5 ms and
stays bounded with 1 ms, e_y 5.9e-7 in 100-300 s; gamma = 1e4 diverges with 5 ms (44.7 s)
and 1 ms (115 s) and stays bounded with 0.25 ms and 0.1 ms (the two agree to 4 digits),
e_y 5.6e-8. So the theorem's conditions keep the loop bounded with e_y -> 0 (faster with
larger gamma), at a step that shrinks like 1/gamma.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from vfa.controller.design.designs import DESIGNS
from vfa.controller.plants.vfa_plant import corrected_6_89
from vfa.controller.runtime import make_controller
from vfa.controller.tables import table_params
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario

SCENARIO = """name = "matched-linear-rd3"
t_final = {t_final}
seed = 1
[plant]
kind = "linear"
file = "P.json"
[actuators]
order = 0
[envelope]
q = [-1.0, 1.0, "rad/s"]
eta = [-0.8, 0.8, "rad"]
[uncertainty]
Lambda = [[0.5, 0.0], [0.0, 0.8]]
[commands]
shaping_tau = 2.0
[commands.eta]
steps = [[30.0, 0.017453], [180.0, 0.034907], [360.0, 0.017453], [480.0, 0.0]]
[commands.Az]
steps = [[90.0, 0.5], [130.0, 0.0], [240.0, -0.5], [290.0, 0.0], [400.0, 0.5], [440.0, 0.0],
         [530.0, -0.5], [570.0, 0.0]]
"""


@pytest.fixture(scope="module")
def matched(tmp_path_factory):
    """``(design, scenario(t_final))``: the rd3 table design of (6.89) and its own plant."""
    P = corrected_6_89()
    d = DESIGNS["rd3"](P, **table_params("rd3", P))
    root = tmp_path_factory.mktemp("matched")
    (root / "P.json").write_text(json.dumps(d.plant.to_dict()))

    def scenario(t_final: float):
        f = root / f"S{t_final:g}.toml"
        f.write_text(SCENARIO.format(t_final=t_final))
        return load_scenario(f)

    return d, scenario


def _e_y(law, d, res) -> np.ndarray:
    """``e_y = [y_p; w_z] - C x_m`` along the run (from the logged controller states)."""
    n_p = len(law.y_names) - len(law.z_names)
    parts = [law.unpack(xc) for xc in res.xc]
    return np.array([np.concatenate([y[:n_p], p["w_z"]]) - d.plant.C @ p["x_m"]
                     for y, p in zip(res.y, parts, strict=True)])


def test_faithful_rd3_gamma_100_bounded_and_e_y_decays(matched):
    """gamma = 100, dt = 5 ms, 300 s: bounded, the tuner time scale reaches ~1e10 and is
    integrated exactly, e_y falls by > 100x from the first command segments to 100-300 s."""
    d, scenario = matched
    law = make_controller("rd3", d, gamma=100.0)
    assert law.options["mu_xi"] == pytest.approx(d.extras["mu_xi"] * 100.0 / d.extras["gamma"])
    res = simulate(scenario(300.0), law, log_dt=0.5)
    assert not res.diverged
    ey = np.abs(_e_y(law, d, res)).max(axis=1)
    early, late = ey[res.t < 100.0].max(), ey[res.t >= 100.0].max()
    assert early > 1e-4 and late < early / 100.0
    g = res.xc[:, law.layout.slice("g_Omega")][:, 0]
    assert g.max() > 1e8                                     # far beyond RK4's reach at 5 ms


def test_faithful_rd3_gamma_1e3_needs_a_smaller_step(matched, tmp_path):
    """gamma = 1e3: with dt = 5 ms the loop leaves the envelope (before 100 s); with 1 ms it
    stays bounded for the whole 600 s profile and e_y -> 0 between the command changes
    (compiled backend)."""
    d, scenario = matched
    law = make_controller("rd3", d, gamma=1e3)
    sc = scenario(600.0)
    coarse = simulate(sc.replace(t_final=120.0), law, backend="compiled", log_dt=0.5,
                      build_dir=tmp_path)
    assert coarse.diverged and coarse.t_end < 100.0
    fine = simulate(sc, law, backend="compiled", dt=1e-3, log_dt=0.5, build_dir=tmp_path)
    assert not fine.diverged and fine.t_end == pytest.approx(600.0)
    ey = np.abs(_e_y(law, d, fine)).max(axis=1)
    quiet = (fine.t > 200.0) & (fine.t < 240.0)               # 20-60 s after a change
    assert ey[quiet].max() < 1e-5 and ey[fine.t < 100.0].max() > 1e-4
