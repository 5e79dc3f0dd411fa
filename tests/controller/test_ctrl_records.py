"""Records: PLANT.json I/O, validation, to_dict/from_dict round trips, DESIGNS registry."""

import json

import numpy as np
import pytest
from vfa.controller.design.designs import DESIGNS, design_from_dict
from vfa.controller.errors import PlantError
from vfa.controller.plants.plant import Plant, augment_integral_error
from vfa.controller.plants.thesis_plants import thesis_plant_4_44

_LQR = dict(Q=[1, 1, 0.01, 0.01, 0.01], R=10)
#: Section 4.3.1's parameters, per design (a design refuses the parameters of the others)
PARAMS = {"lqr": _LQR,
          "rd1": dict(_LQR, eps=10, shift=0.2, QI=80, rho=5),
          "obltr": dict(_LQR, v=6e-4, Qv0=1, Rv0=1e4)}
THESIS = PARAMS["rd1"]


def test_plant_roundtrip_and_uncertainty():
    P = thesis_plant_4_44()
    d = json.loads(json.dumps(P.to_dict(), allow_nan=False))
    Q = Plant.from_dict(d)
    for k in ("A", "B", "C", "Bz", "Cz", "Dz", "Theta", "Lambda"):
        np.testing.assert_array_equal(getattr(Q, k), getattr(P, k))
    assert Q.state_names == P.state_names
    # (4.44): A + B Lambda* Theta*^T
    np.testing.assert_allclose(Q.uncertain_A()[1, 0], -54.04 + 5.991 * 0.1 * -31.94)


def test_plant_json_flexible_forms():
    d = {"A": [[-1, 0], [0, -2]], "B": [1, 1], "C": [[1, 0], [0, 1]], "Theta": [1, 2],
         "Lambda": 0.5}
    P = Plant.from_dict(d)
    assert P.B.shape == (2, 1) and P.Theta.shape == (2, 1) and P.Lambda.shape == (1, 1)


@pytest.mark.parametrize(
    "d, msg",
    [
        ({"A": [[1, 0]], "B": [[1]], "C": [[1]]}, "must be square"),
        ({"A": [[1, 0], [0, 1]], "B": [[1], [0], [0]], "C": [[1, 0]]}, r"B has shape \(3, 1\)"),
        ({"A": [[1, 0], [0, 1]], "B": [[1], [0]], "C": [[1, 0, 0]]}, r"C has shape"),
        ({"A": [[1, 0], [0, 1]], "B": [[1], [0]]}, "lacks required key"),
        ({"A": [[1, 0], [0, 1]], "B": [[1], [0]], "C": [[1, 0]], "X": 1}, "unknown key"),
        ({"A": [[1, 0], [0, np.nan]], "B": [[1], [0]], "C": [[1, 0]]}, "non-finite"),
        ({"A": [[1, 0], [0, 1]], "B": [[1], [0]], "C": [[1, 0]], "Theta": [[1, 2]]},
         "Theta has shape"),
    ],
)
def test_plant_validation(d, msg):
    with pytest.raises(PlantError, match=msg):
        Plant.from_dict(d)


def test_augment_integral_error_matches_4_43():
    P = thesis_plant_4_44()
    Ap, Bp = P.A[:4, :4], P.B[:4]
    Q = augment_integral_error(Ap, Bp, P.C[:1, :4], P.Cz[:, :4], P.Dz)
    np.testing.assert_array_equal(Q.A, P.A)
    np.testing.assert_array_equal(Q.B, P.B)
    np.testing.assert_array_equal(Q.C, P.C)
    np.testing.assert_array_equal(Q.Bz, P.Bz)


@pytest.mark.parametrize("name", ["lqr", "rd1", "obltr"])
def test_design_records_roundtrip(name):
    rec = DESIGNS[name](thesis_plant_4_44(), **PARAMS[name])
    d = rec.to_dict()
    text = json.dumps(d, allow_nan=False)  # strictly JSON-ready
    d2 = json.loads(text)
    for key in ("K", "plant"):
        assert key in d2
    if name != "lqr":
        for key in ("S", "L", "P", "Bbar1", "B_s1", "S1"):
            assert key in d2, key
        for key in ("certified", "lyap_max_eig", "kyp_residual"):
            assert key in d2["spr"]
    if name == "rd1":
        for key in ("Rinv", "L_rho"):
            assert key in d2
    assert len(d2["margins"]["gm_db"]) == 2 and "pm_deg" in d2["margins"]
    assert "classical_margins" in d2
    back = design_from_dict(d2)
    np.testing.assert_allclose(back.K, rec.K)
    if name == "rd1":
        np.testing.assert_allclose(back.L_rho, rec.L_rho)
        np.testing.assert_allclose(back.P, rec.P)
        assert back.spr == rec.spr
        assert back.margins.gm_db == pytest.approx(rec.margins.gm_db)
        assert back.margins.classical.gm_db == rec.margins.classical.gm_db  # (-inf, inf)
    assert json.dumps(back.to_dict(), allow_nan=False) == text


def test_records_are_frozen():
    rec = DESIGNS["rd1"](thesis_plant_4_44(), **THESIS)
    with pytest.raises(AttributeError):
        rec.L = None
    with pytest.raises(ValueError):
        rec.plant.A[0, 0] = 1.0  # read-only arrays
