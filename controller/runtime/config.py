"""Frozen configurations of the adaptive laws (adaptation gains, projection, sigma, tuner).

Thesis-based defaults (where the thesis prints a value):

- adaptation gains ``Gamma = 0.01 I``: the only value printed, Section 4.3.2 / (4.56)
  (Vulture); the 3-wing gains of Figs. 4-5, 5-1, 6-1 are not printed;
- projection (4.56): tolerance ``eps = 1e-3`` (printed); bounds are *not* printed usably
  (``vartheta = 1e-3 I`` cannot be a norm bound, see :mod:`.projection`), so projection is
  off unless bounds are given (``projection={"Theta": 40.0, ...}``: component -> column-norm
  bound), or taken from the design's a-priori bounds by the factory;
- sigma-modification (6.92): ``sigma = 0`` by default, the thesis' value is 0.001;
- high-order tuner (6.83)-(6.84): ``mu_xi = mu_nu = None`` by default = (6.84) from the
  design, scaled to the law's adaptation gains (:func:`.rd3.tuner_mu`; about 4e5 gamma and
  1.4e5 gamma for the VFA's rd3 design). The closed loop integrates the tuner exactly for
  any ``g`` (:mod:`.tuner`); ``0`` gives ``g = 1`` (no normalisation, no Theorem 6.2);
- ``lambda_sign``: ``sign(Lambda*)`` of Assumptions 4.5 / 6.7 (known), default all +1.

Initial parameters default to the "nominal" values: estimates of ``Lambda*^{-1}`` start at
``I``, everything else at 0, so the adaptive controllers start as their baseline.

Examples
--------
>>> RD1Config().gamma_theta
0.01
>>> RD3Config(sigma=1e-3).sigma
0.001
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

__all__ = ["RD1Config", "RD2Config", "RD3Config", "RDrConfig", "THESIS_GAMMA", "THESIS_PROJ_EPS",
           "THESIS_SIGMA", "config_options"]

#: (4.56): Gamma_theta = Gamma_lambda = 0.01 I.
THESIS_GAMMA = 0.01
#: (4.56): projection tolerance epsilon = 1e-3.
THESIS_PROJ_EPS = 1e-3
#: (6.92): sigma = 0.001.
THESIS_SIGMA = 1e-3


def _frozen_map(x: Mapping[str, float] | None) -> Mapping[str, float]:
    return MappingProxyType(dict(x or {}))


@dataclass(frozen=True)
class _Common:
    adapt: bool = True
    projection: Mapping[str, float] = field(default_factory=dict)
    proj_eps: float = THESIS_PROJ_EPS
    sigma: float = 0.0
    lambda_sign: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "projection", _frozen_map(self.projection))
        for k, v in self.projection.items():
            if not v > 0:
                raise ValueError(f"projection bound for {k} must be > 0, got {v}")
        if not self.proj_eps > 0:
            raise ValueError(f"projection tolerance must be > 0, got {self.proj_eps}")
        if self.sigma < 0:
            raise ValueError(f"sigma-modification needs sigma >= 0, got {self.sigma}")
        if self.lambda_sign is not None:
            s = tuple(float(v) for v in self.lambda_sign)
            if any(v not in (-1.0, 1.0) for v in s):
                raise ValueError("lambda_sign entries must be +1 or -1 (sign(Lambda*))")
            object.__setattr__(self, "lambda_sign", s)

    def __getstate__(self) -> dict:
        return {**self.__dict__, "projection": dict(self.projection)}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        object.__setattr__(self, "projection", _frozen_map(state["projection"]))


@dataclass(frozen=True)
class RD1Config(_Common):
    """rd1 law (4.9), (4.11), (4.56).

    Attributes
    ----------
    gamma_theta, gamma_lambda : float
        :math:`\\Gamma_\\theta = \\gamma_\\theta I`, :math:`\\Gamma_\\lambda = \\gamma_\\lambda I`.
    regressor : {"x_p", "x"}
        :math:`\\Phi(x_{mp}) = x_{mp}` (first ``n_p`` observer states, (4.9)) or the whole
        ``x_m`` (the form of (4.44), whose Theta* has a zero in the w_Az column).
    """

    gamma_theta: float = THESIS_GAMMA
    gamma_lambda: float = THESIS_GAMMA
    regressor: str = "x_p"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.regressor not in ("x_p", "x"):
            raise ValueError(f"rd1 regressor must be 'x_p' or 'x', got {self.regressor!r}")
        if self.gamma_theta < 0 or self.gamma_lambda < 0:
            raise ValueError("adaptation gains must be >= 0")


@dataclass(frozen=True)
class RD2Config(_Common):
    """rd2 law (5.7)-(5.11), (5.25): :math:`\\Gamma_{\\psi_\\lambda}, \\Gamma_{\\psi_m}`."""

    gamma_omega: float = THESIS_GAMMA
    gamma_psi: float = THESIS_GAMMA

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.gamma_omega < 0 or self.gamma_psi < 0:
            raise ValueError("adaptation gains must be >= 0")


@dataclass(frozen=True)
class RD3Config(_Common):
    """rd3 law (6.50)-(6.66), tuners (6.80)-(6.86), sigma-modification (6.92).

    Attributes
    ----------
    gamma_omega, gamma_phi : float
        :math:`\\Gamma = \\gamma I` of (6.86) for :math:`\\Omega'` and :math:`\\Phi'`.
    mu_xi, mu_nu : float or None
        Tuner normalisations (6.83); default None = (6.84) from the design record (scaled
        to ``gamma_omega`` / ``gamma_phi``); 0 = no normalisation (``g = 1``).
    known_wz_zero : bool
        Hold the rows of :math:`\\Psi_2, \\Psi_3` that multiply the integral errors ``w_z``
        of :math:`\\bar x_m^{[1]}, \\bar x_m^{[2]}` at their initial value (0 by default), the
        true value: :math:`A^* - A` has zero ``w_z`` columns ((4.4) structure), so the
        column-wise decomposition (6.72) gives :math:`\\bar\\Psi_2^*, \\bar\\Psi_3^*` zero
        there (the same use of known structure as :math:`\\Psi_1` on its support (6.65)).
        Default False (the thesis' full parametrisation). On the VFA the ``w_z`` entries are
        > 99 % of :math:`|\\bar\\xi|^2` (``closed_loop_debug.md``), and with ``mu = 0`` the
        adaptive loop is unstable once :math:`\\gamma|\\bar\\xi|^2` exceeds a few hundred.
    ey0_leak : float
        Leak ``lambda >= 0`` of the integrated output error,
        :math:`\\dot e_{y^0} = L_p e_y - \\lambda e_{y^0}` (rd3.py choice 10); 0 = (6.62).
    """

    gamma_omega: float = THESIS_GAMMA
    gamma_phi: float = THESIS_GAMMA
    mu_xi: float | None = None
    mu_nu: float | None = None
    known_wz_zero: bool = False
    ey0_leak: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.gamma_omega < 0 or self.gamma_phi < 0:
            raise ValueError("adaptation gains must be >= 0")
        if self.ey0_leak < 0:
            raise ValueError(f"e_y0 leak must be >= 0, got {self.ey0_leak}")
        for k in ("mu_xi", "mu_nu"):
            v = getattr(self, k)
            if v is not None and v < 0:
                raise ValueError(f"tuner {k} must be >= 0, got {v}")


def config_options(cfg) -> dict:
    """JSON-ready form of a law configuration (provenance and the codegen cache key).

    Examples
    --------
    >>> config_options(RD1Config(projection={"Theta": 4.0}))["projection"]
    {'Theta': 4.0}
    """
    out = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        out[f.name] = dict(v) if hasattr(v, "items") else v
    return out


@dataclass(frozen=True)
class RDrConfig(RD3Config):
    """General relative-degree-``r`` law (7.8)-(7.17) (:mod:`.rdr`): the fields of
    :class:`RD3Config` (``mu_xi, mu_nu``: None = (6.84) from the design when it has it, else
    0, ``rdr.py`` choice d; ``ey0_leak`` for ``r = 3`` only) plus ``full_esy``.

    Attributes
    ----------
    full_esy : bool
        :math:`e_{sy} = R^{-1}Se_y` with all ``p`` rows (rd2's printed form) instead of the
        first ``m`` (rd3 choice 6).
    """

    full_esy: bool = False
