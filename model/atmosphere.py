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


def _layer_pressure_temperature(H, i: int):
    """Pressure and temperature in layer ``i`` at geopotential altitude ``H`` (m)."""
    Hb, L = LAYER_BASES_M[i], LAPSE_RATES[i]
    Tb, pb = LAYER_T_P[i]
    if L == 0.0:
        return pb * ca.exp(-G0 * M0 * (H - Hb) / (R_STAR * Tb)), Tb + 0.0 * H
    T = Tb + L * (H - Hb)
    return pb * (Tb / T) ** (G0 * M0 / (R_STAR * L)), T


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
    n = len(LAYER_BASES_M)
    # each layer's formula sees H clamped to its own range, so the branches that
    # if_else does not select never produce NaN (e.g. a negative troposphere temperature)
    p, T = _layer_pressure_temperature(ca.fmax(H, LAYER_BASES_M[n - 1]), n - 1)
    for i in range(n - 2, -1, -1):
        upper = LAYER_BASES_M[i + 1]
        H_i = ca.fmin(H, upper) if i == 0 else ca.fmin(ca.fmax(H, LAYER_BASES_M[i]), upper)
        p_i, T_i = _layer_pressure_temperature(H_i, i)
        p = ca.if_else(H < upper, p_i, p)
        T = ca.if_else(H < upper, T_i, T)
    rho_si = p * M0 / (R_STAR * T)
    return rho_si * KG_M3_TO_SLUG_FT3
