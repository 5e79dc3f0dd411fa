"""Delay margin by bisection (:mod:`vfa.sim.analysis.delay_margin`) on a loop whose margin is known,
and the noise scaling of the noise response (:mod:`vfa.sim.analysis.noise_response`)."""

from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np
import pytest
from vfa.controller.runtime.law import LawSymbols
from vfa.model.layout import Layout
from vfa.sim.analysis.delay_margin import bisect_delay, with_input_delay
from vfa.sim.analysis.noise_response import (
    REFERENCE_SENSOR_STD,
    scaled_sensor_noise,
    surface_rate_rms,
)
from vfa.sim.cli import main
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import load_scenario

#: x1' = u, tracked z = x1, integral error w' = z - z_cmd (augmented form (4.5)).
INTEGRATOR = {
    "name": "integrator", "state_names": ["x1", "w_z1"], "input_names": ["u1"],
    "output_names": ["y1", "w_z1"],
    "A": [[0.0, 0.0], [1.0, 0.0]], "B": [[1.0], [0.0]],
    "C": [[1.0, 0.0], [0.0, 1.0]], "Bz": [[0.0], [-1.0]], "Cz": [[1.0, 0.0]], "Dz": [[0.0]],
}
TOML = """\
name = "integrator"
t_final = 40.0
dt = 0.01
log_dt = 0.01
[plant]
kind = "linear"
file = "{file}"
[envelope]
x1 = [-100.0, 100.0]
[commands.z1]
initial = 0.0
"""
K = 2.0  # L(s) = K e^{-s tau} / s: crossover K rad/s, phase margin 90 deg


def gain_law(plant):
    """``u = -K y1``: the loop x1' = -K x1(t - tau), stable iff K tau < pi / 2."""
    sym = LawSymbols(Layout.of([("dummy", 1)]), len(plant.y_names), len(plant.z_names))
    return sym.law("gain", {"dummy": ca.SX.zeros(1, 1)}, -K * sym.y[:1], xc0=np.zeros(1),
                   names=plant.y_names, z_names=plant.z_names, u_names=plant.u_names,
                   feedthrough=True)


def test_bisection_bracket_contains_the_exact_delay_margin(linear_case):
    """x1' = -K x1(t - tau) through the product's delay element: the exact margin is
    pi / (2 K) = 0.785 s; the bisection on 'the oscillation decays' brackets it."""
    sc = load_scenario(linear_case("integrator", plant=INTEGRATOR, toml=TOML))
    p = build_plant(sc)
    law = gain_law(p)
    x0 = np.r_[1.0, 0.0]  # x1 = 1, the dummy state
    n_hi = 150

    def decays(k: int) -> bool:
        res = simulate(with_input_delay(sc, k * sc.dt), law, plant=p, x0=x0,
                       check_dt=False, delay_capacity=n_hi)
        x = np.abs(res.x[:, 0])
        period = int(round(2 * math.pi / K / sc.dt)) + 1  # 4 delays at the margin: ~2 pi / K
        return bool(x[-period:].max() < x[-3 * period:-2 * period].max())

    b = bisect_delay(decays, hi=n_hi, resolution=2, dt=sc.dt)
    exact = math.pi / (2 * K)
    assert b.last_success <= exact < b.first_failure
    assert b.first_failure - b.last_success <= 0.02 + 1e-12
    assert b.probes[0] == (0.0, True) and b.probes[1] == (n_hi * sc.dt, False)
    assert len(b.probes) <= 2 + math.ceil(math.log2(n_hi / 2))


def test_bisection_special_outcomes():
    b = bisect_delay(lambda k: False, hi=10, resolution=1, dt=0.1)
    assert (b.last_success, b.first_failure, len(b.probes)) == (None, 0.0, 1)
    b = bisect_delay(lambda k: True, hi=10, resolution=1, dt=0.1)
    assert (b.last_success, b.first_failure) == (1.0, None)
    with pytest.raises(ValueError, match="hi >= 1 and resolution >= 1"):
        bisect_delay(lambda k: True, hi=0, resolution=1, dt=0.1)


def test_noise_scaling_scales_the_sensor_noise(linear_case):
    """x 3 sensor noise: every measurement-noise sample x 3 (the same seeded draws), the
    input noise unchanged; the reference base where the scenario has none."""
    sc = load_scenario("fig4-5c").replace(t_final=2.0)
    assert sc.noise.output_std > 0
    p = build_plant(sc)
    from vfa.sim.loop.controllers import build_controller
    from vfa.sim.loop.run_inputs import run_inputs

    law = build_controller(sc, "rd1")
    n1 = run_inputs(sc, p, law).noise
    n3 = run_inputs(scaled_sensor_noise(sc, 3.0), p, law).noise
    nz = p.model.noise_layout
    out, inp = nz.slice("noise_out"), nz.slice("noise_in")
    assert np.abs(n1[:, out]).max() > 0
    np.testing.assert_allclose(n3[:, out], 3.0 * n1[:, out], rtol=1e-15, atol=0)
    np.testing.assert_array_equal(n3[:, inp], n1[:, inp])
    bare = load_scenario("fig6-1a")
    assert bare.noise.output_std == 0
    assert scaled_sensor_noise(bare, 10.0).noise.output_std == 10 * REFERENCE_SENSOR_STD


def test_surface_rate_rms_is_the_rms_in_deg_s():
    class R:
        delta_rate = np.array([[0.1, 0.0], [-0.1, 0.2], [0.1, 0.0], [-0.1, 0.0]])
    rms = surface_rate_rms(R)
    assert rms == pytest.approx([math.degrees(0.1), math.degrees(0.1)], rel=1e-14)


def test_vfa_analyze_delay_margin_cli(tmp_path, capsys):
    """The command on fig4-5a (60 s, coarse bracket): one JSON row, the bracket it prints;
    a bracket below one step exits 2 and writes nothing."""
    out = tmp_path / "dm"
    rc = main(["analyze", "delay-margin", "fig4-5a", "--controller", "baseline", "--t-final",
               "60", "--max-delay", "0.6", "--resolution", "0.6", "--noise-scales", "3",
               "--backend", "python", "--out", str(out)])
    assert rc == 0
    row = json.loads((out / "robustness.json").read_text())["row"]
    dm = row["delay_margin"]
    assert dm["probes"][0] == [0.0, True]
    assert [n["scale"] for n in row["noise"]["runs"]] == [3.0]
    assert len(dm["probes"]) == 2  # 0 and the bracket's end, 0.6 s: at the resolution
    lo, hi = dm["last_success"], dm["first_failure"]
    assert hi is None or hi - lo <= 0.6 + 1e-12
    bad = tmp_path / "bad"
    rc = main(["analyze", "delay-margin", "fig4-5a", "--controller", "baseline",
               "--resolution", "0.001", "--out", str(bad)])
    assert rc == 2 and not bad.exists()
    assert "at least one step" in capsys.readouterr().err


def _row(case, kind, lo, hi, **kw):
    return {"case": case, "controller": kind, "t_final": 690.0, "hi": 1.0, "resolution": 0.1,
            "measured": "2026-01-02", "code": "v1", "cpu_s": 3.0, "wall_s": 9.0,
            "machine": {"cpu": "CPU X", "cores": 2, "load": 0.5, "python": "3.11"},
            "delay_margin": {"last_success": lo, "first_failure": hi, "hi": 1.0,
                             "probes": [[0.0, lo is not None]]},
            "noise": {"base": 0.05, "source": "reference",
                      "runs": [{"scale": s, "rms_deg_s": [0.1 * s, 0.0], "success": s < 10}
                               for s in (1.0, 3.0, 10.0)]}, **kw}


def test_robustness_section_is_generated_and_kept_by_reproduce(tmp_path):
    from vfa.sim import reproduce
    from vfa.sim.analysis.robustness_results import BEGIN, END, section, write_section

    rows = [_row("fig6-1b", "rd3", 0.25, 0.31), _row("fig6-1b", "baseline", None, 0.0),
            _row("actuators#0", "baseline", 1.0, None)]
    (tmp_path / "rows.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    text = section(tmp_path)
    assert text.startswith(BEGIN) and text.endswith(END)
    assert ("| fig6-1b | rd3 | [0.25, 0.31) | 1 | 0.1 / 0.3 / 1* | 0.05 (reference) "
            "| 3 (9) |") in text
    assert "| fig6-1b | baseline | fails undelayed |" in text
    assert "| actuators#0 | baseline | >= 1 |" in text and "actuators 1" in text
    assert "t_final 690 s" in text and "bracket [0, 1] s, stopped at 0.1 s" in text
    res = tmp_path / "RESULTS.md"
    res.write_text("# Results\n")
    write_section(res, text)
    write_section(res, text)  # replaced, not appended twice
    assert res.read_text().count(BEGIN) == 1
    reproduce._write_results(res, "# Results, regenerated\n")
    assert res.read_text().startswith("# Results, regenerated") and text in res.read_text()
