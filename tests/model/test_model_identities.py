"""The plant's cheap forms equal the textbook formulas they replace (to round-off).

* ``density``: one active layer, ``p_b exp(a dH + c log(T/T_b))``, against the per-layer
  hydrostatic formulas ``p_b (T_b/T)^(g0 M0/(R* L))`` / ``p_b exp(-g0 M0 dH/(R* T_b))``;
* panel kinematics: ``sin_alpha``, ``cos_alpha``, ``sin_beta``, ``cos_beta`` against the
  trigonometric functions of the returned angles (``atan2`` / ``asin``).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from vfa.model import atmosphere as atm
from vfa.model.kinematics import panel_kinematics


def _density_reference(h_ft: float) -> float:
    """1976 standard by layer lookup and the per-layer formula (floats only)."""
    R_E, h = atm.DEFAULT_R_E_FT * atm.FT, h_ft * atm.FT
    H = R_E * h / (R_E + h)
    i = max(k for k, Hb in enumerate(atm.LAYER_BASES_M) if H >= Hb) if H >= 0.0 else 0
    Hb, L = atm.LAYER_BASES_M[i], atm.LAPSE_RATES[i]
    Tb, pb = atm.LAYER_T_P[i]
    k = atm.G0 * atm.M0 / atm.R_STAR
    if L == 0.0:
        T, p = Tb, pb * math.exp(-k * (H - Hb) / Tb)
    else:
        T = Tb + L * (H - Hb)
        p = pb * (Tb / T) ** (k / L)
    return p * atm.M0 / (atm.R_STAR * T) * atm.KG_M3_TO_SLUG_FT3


def test_density_equals_per_layer_formula_everywhere():
    hs = np.concatenate([np.linspace(atm.H_MIN_FT, atm.H_MAX_FT, 4001),
                         [0.0, 40_000.0], [Hb / atm.FT for Hb in atm.LAYER_BASES_M]])
    err = max(abs(float(atm.density(h)) / _density_reference(h) - 1.0) for h in hs)
    assert err < 1e-13, err


def test_density_is_continuous_at_layer_bases():
    for Hb in atm.LAYER_BASES_M[1:]:
        # geometric altitude of the geopotential base, approached from both sides
        R_E = atm.DEFAULT_R_E_FT * atm.FT
        h = R_E * Hb / (R_E - Hb) / atm.FT
        lo, hi = float(atm.density(h * (1 - 1e-12))), float(atm.density(h * (1 + 1e-12)))
        assert abs(hi / lo - 1.0) < 1e-9, (Hb, lo, hi)


@settings(max_examples=200, deadline=None)
@given(V=st.floats(10.0, 60.0), alpha=st.floats(-0.5, 0.5), q=st.floats(-1.0, 1.0),
       eta=st.floats(-0.8, 0.8), etadot=st.floats(-1.0, 1.0), u_g=st.floats(-5.0, 5.0),
       w_g=st.floats(-5.0, 5.0))
def test_panel_sines_and_cosines_equal_trig_of_the_angles(V, alpha, q, eta, etadot, u_g, w_g):
    k = panel_kinematics(V, alpha, q, eta, etadot, s=80.0, u_g=u_g, w_g=w_g)
    for i in range(3):
        a, b = float(k.alpha[i]), float(k.beta[i])
        got = [float(v[i]) for v in (k.sin_alpha, k.cos_alpha, k.sin_beta, k.cos_beta)]
        want = [math.sin(a), math.cos(a), math.sin(b), math.cos(b)]
        assert np.allclose(got, want, rtol=0.0, atol=1e-14), (i, got, want)
