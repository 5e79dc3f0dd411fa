"""Mode identification over the default grid, both variants."""

import numpy as np
import pytest
from vfa.model import build_model, identify_modes, trim_grid

EXPECTED = {"short_period", "phugoid", "dihedral_fast", "dihedral_slow"}


@pytest.mark.parametrize("variant", ["thesis", "corrected"])
def test_modes_partition_the_spectrum(variant):
    for _, lin in trim_grid(build_model(variant), [10.0, 11.0, 12.0], [-0.2, 0.0, 0.2]):
        names = [md.name for md in lin.modes]
        assert sorted(names) == sorted(EXPECTED)
        eigs = np.sort_complex(np.concatenate([md.eigenvalues for md in lin.modes]))
        np.testing.assert_allclose(eigs, np.sort_complex(lin.eigenvalues), atol=1e-12)
        sp, ph = lin.mode("short_period"), lin.mode("phugoid")
        assert sp.wn > ph.wn  # short period is the faster oscillation
        assert lin.mode("dihedral_fast").wn > lin.mode("dihedral_slow").wn
        for md in lin.modes:
            assert sum(md.participation.values()) == pytest.approx(1.0, abs=1e-12)


def test_identify_modes_on_a_block_diagonal_system():
    # a hand-made system: (V, theta) oscillator, (alpha, q) oscillator, (eta, etadot) real
    A = np.zeros((6, 6))
    A[np.ix_([0, 2], [0, 2])] = [[-0.01, -1.0], [1.0, -0.01]]  # V, theta
    A[np.ix_([1, 3], [1, 3])] = [[-1.0, 5.0], [-5.0, -1.0]]  # alpha, q
    A[np.ix_([4, 5], [4, 5])] = [[0.0, 1.0], [-0.2, -6.0]]  # eta, etadot
    modes = {md.name: md for md in identify_modes(A, ("V", "alpha", "theta", "q", "eta",
                                                      "etadot"))}
    assert set(modes) == EXPECTED
    assert modes["phugoid"].wn == pytest.approx(abs(complex(-0.01, 1.0)))
    assert modes["short_period"].wn == pytest.approx(abs(complex(-1.0, 5.0)))
    assert modes["dihedral_fast"].eigenvalues[0].real < modes["dihedral_slow"].eigenvalues[0].real
