"""The input-delay element (:mod:`vfa.sim.loop.input_delay`): exact in whole steps, on both
backends; the scenario key and its refusals."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from vfa.controller.runtime.law import LawSymbols
from vfa.model.layout import Layout
from vfa.sim.analysis.delay_margin import with_input_delay
from vfa.sim.cli import main
from vfa.sim.loop.input_delay import delay_steps
from vfa.sim.loop.plant import build_plant
from vfa.sim.loop.simulate import simulate
from vfa.sim.scenarios.scenario import ScenarioError, load_scenario

DT = 0.01


def clock_law(plant, name="clock"):
    """An open-loop command ``u(t)`` (a clock state ``c' = 1``): it never sees the plant."""
    sym = LawSymbols(Layout.of([("c", 1)]), len(plant.y_names), len(plant.z_names))
    c = sym.part("c")
    u = ca.vertcat(0.05 * ca.sin(3.0 * c) * (c > 0.1), 0.03 * ca.cos(2.0 * c) - 0.03)
    return sym.law(name, {"c": ca.SX.ones(1, 1)}, u, xc0=np.zeros(1), names=plant.y_names,
                   z_names=plant.z_names, u_names=plant.u_names)


def _case(linear_case, name, delay=0.0):
    sc = load_scenario(linear_case(name, order=1)).replace(t_final=2.0, dt=DT, log_dt=DT)
    return with_input_delay(sc, delay)


@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_delayed_open_loop_run_is_the_undelayed_run_shifted(linear_case, backend, tmp_path):
    """With a command that does not depend on the plant, the plant of a run delayed by D
    steps is the undelayed plant shifted by D steps, bit for bit; before D the trim."""
    sc0 = _case(linear_case, f"d0{backend}")
    p = build_plant(sc0)
    law = clock_law(p)
    kw = {"backend": backend, "plant": p, "build_dir": tmp_path, "check_dt": False}
    ref = simulate(sc0, law, **kw)
    D = 17
    res = simulate(with_input_delay(sc0, D * DT), law, **kw)
    assert not ref.diverged and not res.diverged
    assert np.abs(ref.x[-1] - ref.x[0]).max() > 1e-3  # the plant moved
    np.testing.assert_array_equal(res.x[D:], ref.x[:-D])
    np.testing.assert_array_equal(res.x[:D + 1], np.repeat(ref.x[:1], D + 1, axis=0))
    np.testing.assert_array_equal(res.u, ref.u)  # the controller's own command: undelayed
    np.testing.assert_array_equal(res.delta[D:], ref.delta[:-D])


def test_delay_capacity_does_not_change_the_run(linear_case):
    """The one-hot read of a longer register is exact: capacity 40 == capacity D."""
    sc = _case(linear_case, "dcap", delay=5 * DT)
    p = build_plant(sc)
    law = clock_law(p)
    a = simulate(sc, law, plant=p, check_dt=False)
    b = simulate(sc, law, plant=p, check_dt=False, delay_capacity=40)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.xc_final, b.xc_final)


def test_closed_loop_delay_compiled_equals_python(linear_case, lqg_factory, tmp_path):
    """A feedback loop with a delay: the compiled backend equals the Python one."""
    sc = _case(linear_case, "dlqg", delay=8 * DT)
    p = build_plant(sc)
    law = lqg_factory(p, drop=()).law
    kw = {"plant": p, "check_dt": False}
    a = simulate(sc, law, backend="python", **kw)
    b = simulate(sc, law, backend="compiled", build_dir=tmp_path, **kw)
    und = simulate(_case(linear_case, "dlqg0"), law, **kw)
    assert np.abs(a.x - und.x).max() > 1e-6  # the delay changed the feedback run
    np.testing.assert_allclose(b.x, a.x, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(b.u, a.u, rtol=1e-12, atol=1e-14)


def test_delay_must_be_whole_steps_and_non_negative(linear_case):
    with pytest.raises(ValueError, match=r"input delay 0.0123 s is not a whole number of "
                                         r"steps dt = 0.01 s \(nearest: 0.01 s, 0.02 s\)"):
        delay_steps(0.0123, 0.01)
    assert delay_steps(0.3, 0.01) == 30  # 0.3 / 0.01 = 29.999999999999996
    with pytest.raises(ValueError, match="finite number of seconds >= 0"):
        delay_steps(-0.01, 0.01)
    with pytest.raises(ScenarioError, match=r"\[plant\].input_delay must be a finite number"):
        _case(linear_case, "dneg", delay=-1.0)


def test_scenario_key_and_cli_option(linear_case, tmp_path, capsys):
    """``[plant] input_delay`` is read from the TOML and recorded only when set;
    ``vfa sim --input-delay`` off the step grid exits 2 and writes nothing."""
    f = linear_case("dkey", order=1)
    f.write_text(f.read_text().replace('kind = "linear"', 'kind = "linear"\ninput_delay = 0.05'))
    sc = load_scenario(f)
    assert sc.plant.input_delay == 0.05 and sc.to_dict()["plant"]["input_delay"] == 0.05
    assert "input_delay" not in with_input_delay(sc, 0.0).to_dict()["plant"]
    out = tmp_path / "run"
    rc = main(["sim", str(f), "--controller", "baseline", "--t-final", "0.5",
               "--input-delay", "0.0123", "--out", str(out)])
    assert rc == 2 and not out.exists()
    assert "input delay 0.0123 s is not a whole number of steps" in capsys.readouterr().err
