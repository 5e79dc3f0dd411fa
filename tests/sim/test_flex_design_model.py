"""The flex design models: the antisymmetric restriction that the reduction starts from has
the full design model's transfer function, and a coupling of symmetric and antisymmetric
states is refused."""

import numpy as np
import pytest
from vfa.controller.reduction.balanced import LinearSystem
from vfa.model.flex import (
    build_flex_model,
    linearize_flex,
    standard_groups,
    trim_flex,
    vulture_parameters,
)
from vfa.sim.flex.design_model import _restricted, antisymmetric_basis, design_models


def test_antisymmetric_restriction_keeps_the_transfer_function():
    m = build_flex_model(vulture_parameters(7))
    tp = trim_flex(m, 34.6, 66000.0, groups=standard_groups(m.layout))
    dm = design_models(m, linearize_flex(m, tp))
    T = dm.T
    assert np.allclose(T.T @ T, np.eye(T.shape[1]), atol=1e-15)
    assert dm.antisymmetric.n == 12 and dm.symmetry_residual < 1e-12
    w = np.array([1e-2, 0.3, 3.0, 30.0])
    full, anti = dm.design.freqresp(w), dm.antisymmetric.freqresp(w)
    assert np.abs(anti - full).max() <= 1e-9 * np.abs(full).max()
    # the symmetric outputs (pitch rate, vertical accelerations) see nothing of the inputs
    q = dm.output_names.index("q_root")
    assert np.abs(full[:, q]).max() <= 1e-9 * np.abs(full).max()


def test_coupled_symmetric_and_antisymmetric_states_are_refused():
    names = ("V", "beta", "eta_L1", "eta_R1")
    T = antisymmetric_basis(names)
    A = np.diag([-1.0, -2.0, -3.0, -3.0])
    B = np.array([[0.0], [1.0], [1.0], [-1.0]])
    C = np.eye(4)
    _, res = _restricted(LinearSystem(A, B, C, np.zeros((4, 1))), T)
    assert res < 1e-15
    A[0, 1] = 0.5                                     # beta drives V: not mirror symmetric
    with pytest.raises(ValueError, match="antisymmetric subspace is not invariant"):
        _restricted(LinearSystem(A, B, C, np.zeros((4, 1))), T)
