"""First-order sensors (``controller/plants/sensors.py``) and the VFA design plant with them:
second-order actuators (6.45) + a lag on ``q`` and ``A_z`` has uniform relative degree 4.

* the sensor model: its exact Jacobian is ``(-I/tau, I/tau, I)`` and its transfer function is
  ``1/(tau s + 1)`` per output; the registry refuses unknown orders, names and constants;
* the design plant: ``C B = C A B = C A^2 B = 0``, ``C A^3 B`` of rank 2, Step 7.1's
  assumptions hold; order 0 is bit-for-bit the plant of before (same call path);
* the airframe/actuator block is untouched by the sensors, the sensor rows are ``(y - y_s)/tau``
  of the measured rows, ``w_z`` integrates the sensed ``z``;
* lagging all three outputs with one time constant (more lags than inputs) leaves ``-1/tau``
  uncontrollable (PBH), which :func:`check_sensor_outputs` refuses.
"""

from __future__ import annotations

import numpy as np
import pytest
from vfa.controller.design.rd_assumptions import check_rd_assumptions
from vfa.controller.design.system_invariants import numerical_rank
from vfa.controller.errors import PlantError
from vfa.controller.plants.sensors import (
    NOMINAL_SENSOR_PARAMS,
    SENSOR_KINDS,
    SensorModel,
    check_sensor_outputs,
    sensor_chain,
    sensor_params,
    with_sensors,
)
from vfa.controller.plants.vfa_plant import corrected_6_89, thesis_2_12, vfa_design_plant


def _plant(**kw):
    return vfa_design_plant(*thesis_2_12(), V0=30.0, actuator="second", **kw)


def test_sensor_registry_and_params():
    assert set(SENSOR_KINDS) == {0, 1}
    assert SENSOR_KINDS[1].params == ("tau",) and NOMINAL_SENSOR_PARAMS == {"tau": 0.1}
    assert sensor_params(1) == {"tau": 0.1} and sensor_params(0) == {}
    for bad in ({"tau": 0.0}, {"tau": -1.0}, {"tau": float("inf")}, {"omega": 1.0}):
        with pytest.raises(PlantError):
            sensor_params(1, **bad)
    with pytest.raises(PlantError, match="sensor order"):
        SensorModel(2, ("q",))
    assert SensorModel(0, ("q", "Az")).n_states == 0
    assert SensorModel(1, ("q", "Az")).param_blocks() == [("sensor_tau", 1)]


@pytest.mark.parametrize("tau", [0.05, 0.1, 2.0])
def test_sensor_jacobian_and_transfer_function(tau):
    As, Bs, Cs = sensor_chain(3, 1, tau=tau)
    np.testing.assert_array_equal(As, -np.eye(3) / tau)
    np.testing.assert_array_equal(Bs, np.eye(3) / tau)
    np.testing.assert_array_equal(Cs, np.eye(3))
    for s in (0.0, 1j, 0.3 + 2j, 10j / tau):
        G = Cs @ np.linalg.solve(s * np.eye(3) - As, Bs)
        np.testing.assert_allclose(G, np.eye(3) / (tau * s + 1), rtol=1e-13, atol=1e-15)


def test_design_plant_with_sensor_has_relative_degree_4():
    P = _plant(sensor=1)
    assert P.state_names[-4:] == ("q_s", "Az_s", "w_eta", "w_Az")
    assert P.output_names == ("q_s", "w_eta", "w_Az") and (P.n, P.m, P.p) == (14, 2, 3)
    A, B, C = P.A, P.B, P.C
    for k in range(3):
        assert np.abs(C @ np.linalg.matrix_power(A, k) @ B).max() == 0.0, k
    M = C @ np.linalg.matrix_power(A, 3) @ B
    assert numerical_rank(M) == 2
    # q_s row: (q row of A^2 B) / tau; w_Az row: (A_z row of A B) / tau (module docstring)
    P3 = corrected_6_89()
    M3 = P3.C @ P3.A @ P3.A @ P3.B
    np.testing.assert_allclose(M[[0, 2]], M3[[0, 2]] / 0.1, rtol=1e-12)
    assert check_rd_assumptions(P, 4).ok


def test_sensor_rows_and_untouched_blocks():
    tau = 0.25
    P, P0 = _plant(sensor=1, tau_s=tau), corrected_6_89()
    n1 = 10                                              # airframe + (6.45) actuators
    np.testing.assert_array_equal(P.A[:n1, :n1], P0.A[:n1, :n1])
    np.testing.assert_array_equal(P.B[:n1], P0.B[:n1])
    iq, iz = P.state_names.index("q_s"), P.state_names.index("Az_s")
    q_row = np.eye(n1)[P0.state_names.index("q")]
    np.testing.assert_array_equal(P.A[iq, :n1], q_row / tau)
    # the A_z sensor sees the w_Az row of (6.89) (A_z with its surface term as a state term)
    np.testing.assert_array_equal(P.A[iz, :n1], P0.A[P0.state_names.index("w_Az"), :n1] / tau)
    assert P.A[iq, iq] == P.A[iz, iz] == -1.0 / tau
    # w_eta integrates eta (unlagged), w_Az the sensed A_z; the uncertainty reaches Az_s
    np.testing.assert_array_equal(P.A[P.state_names.index("w_Az")], np.eye(P.n)[iz])
    np.testing.assert_array_equal(P.A[P.state_names.index("w_eta")],
                                  np.eye(P.n)[P.state_names.index("eta")])
    np.testing.assert_array_equal(P.B1[:n1], P0.B1[:n1])
    np.testing.assert_allclose(P.B1[iz], P0.B1[P0.state_names.index("w_Az")] / tau, rtol=1e-15)
    assert np.abs(P.B1[-2:]).max() == 0.0 and np.abs(P.Dz).max() == 0.0


def test_order_0_is_the_plant_of_before():
    """``sensor=0`` (the default) takes the unchanged path: every array is bit-identical."""
    for act in ("none", "first", "second", "third"):
        a = vfa_design_plant(*thesis_2_12(), V0=30.0, actuator=act)
        b = vfa_design_plant(*thesis_2_12(), V0=30.0, actuator=act, sensor=0, tau_s=7.0)
        for f in ("A", "B", "C", "B1", "Bz", "Cz", "Dz"):
            x, y = getattr(a, f), getattr(b, f)
            assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), (act, f)
        assert a.state_names == b.state_names and a.output_names == b.output_names


def test_more_identical_lags_than_inputs_are_uncontrollable():
    P0 = corrected_6_89()
    n1, tau = 10, 0.1
    Cy = np.vstack([np.eye(n1)[P0.state_names.index("q")],
                    np.eye(n1)[P0.state_names.index("eta")],
                    P0.A[P0.state_names.index("w_Az"), :n1]])
    A2, B2, _ = with_sensors(P0.A[:n1, :n1], P0.B[:n1], Cy, np.zeros((3, 2)), 1, tau)
    pbh = np.hstack([A2 + np.eye(A2.shape[0]) / tau, B2])
    assert numerical_rank(pbh) == A2.shape[0] - 1          # n - k + m = n - 3 + 2
    A2, B2, _ = with_sensors(P0.A[:n1, :n1], P0.B[:n1], Cy[[0, 2]], np.zeros((2, 2)), 1, tau)
    assert numerical_rank(np.hstack([A2 + np.eye(A2.shape[0]) / tau, B2])) == A2.shape[0]
    with pytest.raises(PlantError, match="not controllable"):
        _plant(sensor=1, sensor_outputs=("q", "eta", "Az"))
    with pytest.raises(PlantError, match="distinct names"):
        check_sensor_outputs(["q", "q"], ("q", "eta", "Az"), 2)
    with pytest.raises(PlantError, match="sensor order"):
        _plant(sensor=2)
