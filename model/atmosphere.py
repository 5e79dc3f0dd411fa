"""U.S. Standard Atmosphere 1976 (0 to 86 km geometric), density in slug/ft^3.

Geometric altitude ``h`` (ft) is converted to geopotential altitude
``H = R_E h / (R_E + h)`` and the seven-layer temperature profile of the 1976 standard is
used with the hydrostatic equation (base pressures are computed from the layer chain, not
tabulated, so the profile is continuous). Above the top layer the last layer's formula
extrapolates; below sea level the troposphere formula extrapolates.

The expression is built from CasADi primitives, so it works on ``casadi.SX`` (exact
derivatives, d rho / d h enters the 7-state linearization) and on floats.

Examples
--------
>>> round(float(density(40_000.0)) * 1e4, 4)
5.8727
"""

from __future__ import annotations

import math

import casadi as ca

#: Standard gravity (m/s^2), universal gas constant (J/(mol K)), molar mass of air (kg/mol).
G0 = 9.80665
R_STAR = 8.31432
M0 = 0.0289644
#: Geopotential layer base altitudes (m) and temperature lapse rates (K/m).
LAYER_BASES_M = (0.0, 11_000.0, 20_000.0, 32_000.0, 47_000.0, 51_000.0, 71_000.0)
LAPSE_RATES = (-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3)
T_SEA_LEVEL = 288.15  # K
P_SEA_LEVEL = 101_325.0  # Pa
FT = 0.3048  # m per ft
KG_M3_TO_SLUG_FT3 = FT**3 / 14.593902937  # (kg/m^3) -> (slug/ft^3)
DEFAULT_R_E_FT = 20_926_476.0
#: Altitude range (geometric, ft) in which the 1976 tables are defined (-5 km .. 86 km);
#: the expression extrapolates outside it, trims reject it.
H_MIN_FT = -5_000.0 / FT
H_MAX_FT = 86_000.0 / FT


def _layer_bases() -> tuple[tuple[float, float], ...]:
    """Base temperature (K) and pressure (Pa) of every layer, chained from sea level."""
    out = []
    T, p = T_SEA_LEVEL, P_SEA_LEVEL
    for i, (Hb, L) in enumerate(zip(LAYER_BASES_M, LAPSE_RATES, strict=True)):
        out.append((T, p))
        if i + 1 == len(LAYER_BASES_M):
            break
        dH = LAYER_BASES_M[i + 1] - Hb
        if L == 0.0:
            p = p * math.exp(-G0 * M0 * dH / (R_STAR * T))
        else:
            T_next = T + L * dH
            p = p * (T / T_next) ** (G0 * M0 / (R_STAR * L))
        T = T + L * dH
    return tuple(out)


LAYER_T_P = _layer_bases()


def _layer_constants() -> tuple[tuple[float, float, float, float, float, float], ...]:
    """Per layer ``(H_b, T_b, p_b, L, a, c)`` of the one-formula form used by :func:`density`.

    In layer ``i`` the hydrostatic equation gives
    ``p = p_b exp(a (H - H_b) + c log(T / T_b))`` with ``T = T_b + L (H - H_b)``:
    isothermal layers have ``a = -g0 M0 / (R* T_b)``, ``c = 0`` (so ``T = T_b`` and the log
    term is exactly 0), gradient layers ``a = 0``, ``c = -g0 M0 / (R* L)``, i.e.
    ``p = p_b (T_b / T)^(g0 M0 / (R* L))``.
    """
    k = G0 * M0 / R_STAR
    out = []
    for Hb, L, (Tb, pb) in zip(LAYER_BASES_M, LAPSE_RATES, LAYER_T_P, strict=True):
        a, c = (-k / Tb, 0.0) if L == 0.0 else (0.0, -k / L)
        out.append((Hb, Tb, pb, L, a, c))
    return tuple(out)


LAYER_CONSTANTS = _layer_constants()


def density(h_ft, R_E_ft: float = DEFAULT_R_E_FT):
    """Air density (slug/ft^3) at geometric altitude ``h_ft`` (ft), 1976 standard.

    Parameters
    ----------
    h_ft : float or casadi.SX
        Geometric altitude above sea level (ft).
    R_E_ft : float
        Earth radius for the geometric -> geopotential conversion (ft).

    Returns
    -------
    float or casadi.SX
        Density; a ``casadi.DM`` scalar for float input (use ``float(...)``).

    Examples
    --------
    >>> 0.00237 < float(density(0.0)) < 0.00238
    True
    """
    R_E = R_E_ft * FT
    h = h_ft * FT
    H = R_E * h / (R_E + h)
    # select the active layer's constants (comparisons and selections only), then evaluate
    # that one layer: one log and one exp per call instead of one pow/exp per layer.
    # Below the first base the troposphere extrapolates, above the last the top layer does.
    Hb, Tb, pb, L, a, c = LAYER_CONSTANTS[0]
    for Hb_i, Tb_i, pb_i, L_i, a_i, c_i in LAYER_CONSTANTS[1:]:
        above = H >= Hb_i
        Hb, Tb, pb = (ca.if_else(above, v_i, v) for v_i, v in ((Hb_i, Hb), (Tb_i, Tb), (pb_i, pb)))
        L, a, c = (ca.if_else(above, v_i, v) for v_i, v in ((L_i, L), (a_i, a), (c_i, c)))
    dH = H - Hb
    T = Tb + L * dH
    p = pb * ca.exp(a * dH + c * ca.log(T / Tb))
    rho_si = p * M0 / (R_STAR * T)
    return rho_si * KG_M3_TO_SLUG_FT3
