"""The thesis variant at (eta0 = 10 deg, etadot0 = 0) against the thesis' (2.12) and the spec.

Expectations are the numbers printed in the thesis (2.12) and the spec's reference values
(trim values, eigenvalues); nothing here is computed by the code under test.
"""

import math

import numpy as np
import pytest
from vfa.model import INPUT_NAMES, STATE_NAMES6, build_model, density, linearize, trim

# Thesis (2.12): states [V, alpha, theta, q, eta, etadot]
A_THESIS = np.array([
    [-0.279, 3.476, -32.2, -0.015, 0.514, 0.525],
    [-0.070, -4.104, 0, 1.013, 0.193, 0.100],
    [0, 0, 0, 1, 0, 0],
    [0, -54.04, 0, 0.255, 1.845, 21.41],
    [0, 0, 0, 0, 0, 1],
    [0.002, 0.044, 0, 0.819, -0.075, -6.518],
])
# Thesis (2.12) B, columns [delta_e, delta_a]
B_THESIS = np.array([
    [-2.57, -6.47], [-0.795, -0.079], [0, 0], [5.991, -6.363], [0, 0], [0.195, -0.034],
])
# Column mapping (spec): delta_e = d_ao, delta_a = d_ec, except the V row, which the thesis
# prints shifted by one input column: it is [d_ac, d_ao].
COLUMN_MAP = {row: ("d_ao", "d_ec") for row in STATE_NAMES6}
COLUMN_MAP["V"] = ("d_ac", "d_ao")
EIG_SPEC = [-7.2125, complex(-1.6826, 5.7961), complex(-1.6826, -5.7961),
            complex(-0.0278, 1.7415), complex(-0.0278, -1.7415), -0.0110]


@pytest.fixture(scope="module")
def lin10():
    m = build_model("thesis")
    tp = trim(m, V0=30.0, h0=40_000.0, eta0=math.radians(10.0), etadot0=0.0)
    return tp, linearize(m, tp)


def _close(ours, ref):
    if abs(ref) >= 0.05:
        return abs(ours - ref) <= 0.01 * abs(ref)
    return abs(ours - ref) <= 0.001


def test_density_at_40000_ft():
    assert float(density(40_000.0)) == pytest.approx(5.8727e-4, rel=5e-5)


@pytest.mark.parametrize("H_m, rho_si", [(0.0, 1.2250), (11_000.0, 0.36392),
                                         (20_000.0, 0.088035), (32_000.0, 0.013225),
                                         (47_000.0, 1.4275e-3), (71_000.0, 6.4211e-5)])
def test_density_1976_table(H_m, rho_si):
    # published 1976 values at the layer bases (geopotential altitude H, kg/m^3),
    # converted to geometric altitude with the standard's r0 = 6356.766 km; the spec's R_E
    # (20,926,476 ft = 6378.4 km) shifts the altitude by < 3 m, hence 0.2 %
    r0 = 6_356_766.0
    h_m = r0 * H_m / (r0 - H_m)
    slug_ft3 = rho_si * 0.3048**3 / 14.593902937
    assert float(density(h_m / 0.3048)) == pytest.approx(slug_ft3, rel=2e-3)


def test_trim_values_at_10_deg(lin10):
    """The solved trim variables against the spec; alpha and d_ac are *held* at the
    spec's values (inputs of the trim, checked only as "holds respected")."""
    tp, _ = lin10
    T, d_ac, d_ao, d_ec, d_eo = tp.u0
    assert tp.residual <= 1e-9
    assert T == pytest.approx(118.352, abs=1e-3)
    assert math.degrees(d_ao) == pytest.approx(28.562, abs=1e-3)
    assert math.degrees(d_ec) == pytest.approx(3.984, abs=1e-3)
    assert math.degrees(d_eo) == pytest.approx(-19.006, abs=1e-3)
    # holds respected
    assert math.degrees(d_ac) == pytest.approx(16.923, abs=1e-9)
    assert math.degrees(tp.x0[1]) == pytest.approx(8.4426, abs=1e-9)


def test_A_matches_thesis_2_12(lin10):
    _, lin = lin10
    bad = [(r, c, lin.A6[i, j], A_THESIS[i, j])
           for i, r in enumerate(STATE_NAMES6) for j, c in enumerate(STATE_NAMES6)
           if not _close(lin.A6[i, j], A_THESIS[i, j])]
    assert not bad, bad


def test_B_matches_thesis_2_12_with_column_mapping(lin10):
    _, lin = lin10
    bad = []
    for i, r in enumerate(STATE_NAMES6):
        for k, name in enumerate(COLUMN_MAP[r]):
            ours = lin.B6[i, INPUT_NAMES.index(name)]
            if not _close(ours, B_THESIS[i, k]):
                bad.append((r, name, ours, B_THESIS[i, k]))
    assert not bad, bad


def test_B_without_the_V_row_shift_would_fail(lin10):
    # guard against a test that cannot fail: the literal (unshifted) V row is far off
    _, lin = lin10
    ours = lin.B6[STATE_NAMES6.index("V"), INPUT_NAMES.index("d_ec")]
    assert not _close(ours, B_THESIS[0, 1])


def test_eigenvalues_to_three_digits(lin10):
    _, lin = lin10
    ours = list(lin.eigenvalues)
    for ref in EIG_SPEC:
        k = int(np.argmin([abs(e - ref) for e in ours]))
        e = ours.pop(k)
        for a, b in ((e.real, complex(ref).real), (e.imag, complex(ref).imag)):
            if b == 0.0:
                assert abs(a) < 1e-9
            else:
                digit = 10.0 ** (math.floor(math.log10(abs(b))) - 2)
                assert abs(a - b) <= 0.5 * digit, (e, ref)


def test_thesis_Az_row(lin10):
    # (5.31): A_z row [-123.12 ...] and D = [-23.84, -2.376] for [delta_e, delta_a]
    _, lin = lin10
    assert lin.Az_C6[0, STATE_NAMES6.index("alpha")] == pytest.approx(-123.12, rel=2e-3)
    assert np.count_nonzero(lin.Az_C6) == 1
    assert lin.Az_D[0, INPUT_NAMES.index("d_ao")] == pytest.approx(-23.84, rel=2e-3)
    assert lin.Az_D[0, INPUT_NAMES.index("d_ec")] == pytest.approx(-2.376, rel=2e-3)


def test_mode_names_at_10_deg(lin10):
    _, lin = lin10
    sp, ph = lin.mode("short_period"), lin.mode("phugoid")
    assert sp.eigenvalues[0].imag == pytest.approx(5.7961, abs=1e-3)
    assert ph.eigenvalues[0].imag == pytest.approx(1.7415, abs=1e-3)
    assert lin.mode("dihedral_fast").eigenvalues[0].real == pytest.approx(-7.2125, abs=1e-3)
    assert lin.mode("dihedral_slow").eigenvalues[0].real == pytest.approx(-0.0110, abs=1e-4)
    assert ph.stable and sp.stable
