"""From the N-panel linearization to the design and evaluation models of thesis 4.3.2.

"The 6 tails were divided into two groups, 3 on right and 3 on left. Same magnitude but
opposite sign of movement ... The 15 engines were also divided into two groups ... This
treatment reduced the number of input to 2, one for engine and one for tail. B_p was
suitably treated." The two inputs are the groups ``T_diff`` (lbf per engine, + left) and
``de_diff`` (deg, + left), :data:`DESIGN_UNITS`; their weights times the unit scale turn the
raw-input columns into the design ``B``.

* design model ``{A, B0 G, C, D0 G}``: control-rate and -acceleration terms dropped;
* evaluation model: the same plus ``B1 G, B2 G, D1 G, D2 G`` (kept for simulation);
* the **antisymmetric design model** ``{T^T A T, T^T B, C T, D}`` that the reduction
  starts from: ``T`` (:func:`antisymmetric_basis`) spans the states the mirror map sends to
  their negatives (``beta, p, r, phi, psi, y_E`` and ``eta_L - eta_R`` per hinge, rates
  alike). At a symmetric trim this subspace is invariant under ``A`` and holds every state
  the antisymmetric inputs reach, so the restriction has the same transfer function; the
  symmetric modes (phugoid, the altitude mode at ~1e-12 1/s, symmetric bending) are
  exactly uncontrollable and drop out. Without it they are uncontrollable only to
  round-off: at 700 states the Schur split moved the altitude mode from -4.8e-12 to
  +6.0e-7 1/s with a residual input coupling of 1.6e-7, above the minimal-realization
  tolerance, and the augmented plant then failed the PBH test at ``s = 0`` (Assumption
  4.1). The invariance is checked (:data:`SYMMETRY_RTOL`).

Outputs: every candidate sensor of the model (rates and specific forces at the root and at
each tail) followed by the tracked outputs ``z = (phi, beta)`` (roll angle, sideslip; rad).

Examples
--------
>>> from vfa.model.flex import build_flex_model, vulture_parameters, trim_flex
>>> from vfa.model.flex import standard_groups, linearize_flex
>>> m = build_flex_model(vulture_parameters(7))
>>> tp = trim_flex(m, 34.6, 66000.0, groups=standard_groups(m.layout))
>>> dm = design_models(m, linearize_flex(m, tp))
>>> dm.design.m, dm.design.p, dm.antisymmetric.n, dm.tracked
(2, 59, 12, ('phi', 'beta'))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from vfa.controller.reduction.balanced import LinearSystem
from vfa.controller.reduction.output_selection import SensorModel
from vfa.model.flex import FlexLinearization, FlexModel, group_matrix, standard_groups

__all__ = ["DESIGN_INPUTS", "DESIGN_UNITS", "TRACKED", "SYMMETRY_RTOL", "DesignModels",
           "design_models", "sensor_model", "candidate_outputs", "antisymmetric_basis"]

#: The two design inputs and their units (scale from the raw units lbf / rad).
DESIGN_INPUTS = ("T_diff", "de_diff")
DESIGN_UNITS = {"T_diff": ("lbf", 1.0), "de_diff": ("deg", math.pi / 180.0)}
#: Tracked outputs of the bank-to-turn command: roll angle and sideslip (rad).
TRACKED = ("phi", "beta")
#: Largest ``||A T - T (T^T A T)|| / ||A||`` (and the same for ``B``) accepted as invariance
#: of the antisymmetric subspace. The computed linearization of a symmetric aircraft is
#: mirror-symmetric only to round-off amplified by the conditioning of the chain's mass
#: matrix, which grows fast with N (measured, the larger of the ``A`` and ``B`` residuals:
#: 1.2e-14 at N = 7, 1.4e-10 at 45, 1.4e-8 at 97, 1.0e-5 at 345 panels); a real asymmetry
#: (a banked trim, devices on one side only) is expected at 1e-2 or more (not measured).
#: The restriction also removes that round-off defect.
SYMMETRY_RTOL = 1e-3
#: States that change sign under the left-right mirror.
LATERAL = ("beta", "p", "r", "phi", "psi", "y_E")


@dataclass(frozen=True, eq=False)
class DesignModels:
    """The design model, the evaluation model's extra terms and the names.

    Attributes
    ----------
    design : LinearSystem
        ``{A, B0 G, C, D0 G}`` with outputs ``sensor_names + tracked``.
    antisymmetric : LinearSystem
        The same restricted to the antisymmetric subspace (``T^T A T, T^T B, C T, D``).
    T : ndarray
        Orthonormal basis of that subspace (full state = ``T`` x restricted state).
    symmetry_residual : float
        Relative invariance residual of the subspace (module docstring).
    B1, B2, D1, D2 : ndarray
        Control-rate and -acceleration terms of the evaluation model (design inputs).
    G : ndarray
        Raw inputs per design input (group weights times unit scale).
    """

    design: LinearSystem
    B1: np.ndarray
    B2: np.ndarray
    D1: np.ndarray
    D2: np.ndarray
    G: np.ndarray
    state_names: tuple[str, ...]
    sensor_names: tuple[str, ...]
    antisymmetric: LinearSystem | None = None
    T: np.ndarray | None = None
    symmetry_residual: float = 0.0
    tracked: tuple[str, ...] = TRACKED
    input_names: tuple[str, ...] = DESIGN_INPUTS

    @property
    def output_names(self) -> tuple[str, ...]:
        return self.sensor_names + self.tracked


def antisymmetric_basis(state_names: tuple[str, ...]) -> np.ndarray:
    """Orthonormal ``(n_x, n_a)`` basis of the states the mirror map negates: the lateral
    rigid states and, per hinge pair, ``(e_L - e_R) / sqrt 2`` of the angles and the rates.

    Examples
    --------
    >>> T = antisymmetric_basis(("V", "beta", "eta_L1", "eta_R1"))
    >>> T.shape, float(T[2, 1]), float(T[3, 1])
    ((4, 2), 0.7071067811865475, -0.7071067811865475)
    """
    idx = {n: i for i, n in enumerate(state_names)}
    cols = []
    for name in state_names:
        if name in LATERAL:
            c = np.zeros(len(state_names))
            c[idx[name]] = 1.0
            cols.append(c)
        elif name.startswith(("eta_L", "etadot_L")):
            pre, lab = name.rsplit("_", 1)
            c = np.zeros(len(state_names))
            c[idx[name]], c[idx[f"{pre}_R{lab[1:]}"]] = 1.0, -1.0
            cols.append(c / np.sqrt(2.0))
    return np.column_stack(cols) if cols else np.zeros((len(state_names), 0))


def _restricted(sys: LinearSystem, T: np.ndarray) -> tuple[LinearSystem, float]:
    Ar = T.T @ sys.A @ T
    res = max(np.linalg.norm(sys.A @ T - T @ Ar) / np.linalg.norm(sys.A),
              np.linalg.norm(sys.B - T @ (T.T @ sys.B)) / max(np.linalg.norm(sys.B), 1e-300))
    if not res <= SYMMETRY_RTOL:
        raise ValueError(f"the antisymmetric subspace is not invariant (relative residual "
                         f"{res:.3g} > {SYMMETRY_RTOL:g}): the trim or the design inputs are "
                         "not left-right symmetric")
    return LinearSystem(Ar, T.T @ sys.B, sys.C @ T, sys.D), float(res)


def design_models(m: FlexModel, lin: FlexLinearization) -> DesignModels:
    """The models of the module docstring for ``m`` linearized at ``lin``.

    Raises
    ------
    ValueError
        The antisymmetric subspace is not invariant (an asymmetric trim).
    """
    G = group_matrix(standard_groups(m.layout), DESIGN_INPUTS)
    G = G * np.array([DESIGN_UNITS[n][1] for n in DESIGN_INPUTS])
    T = antisymmetric_basis(m.state_names)
    sensors = tuple(m.sensor_names)
    C, D0, D1, D2 = lin.outputs(sensors + TRACKED)
    pairs, prows = _pair_rows(sensors, C[:len(sensors)], T)
    C, D0, D1, D2 = (np.vstack([M[:len(sensors)], prows @ M[:len(sensors)], M[len(sensors):]])
                     for M in (C, D0, D1, D2))
    design = LinearSystem(lin.A, lin.B0 @ G, C, D0 @ G)
    anti, res = _restricted(design, T)
    return DesignModels(design=design, B1=lin.B1 @ G, B2=lin.B2 @ G, D1=D1 @ G, D2=D2 @ G,
                        G=G, state_names=m.state_names, sensor_names=sensors + pairs,
                        antisymmetric=anti, T=T, symmetry_residual=res)


def _pair_rows(sensors: tuple[str, ...], C: np.ndarray, T: np.ndarray
               ) -> tuple[tuple[str, ...], np.ndarray]:
    """The pair sensors ``<q>_tM<j>``: ``(y_L + s y_R) / 2`` of the same quantity at the
    mirrored tails ``L<j>``, ``R<j>``, with the sign ``s`` that makes the combination blind to
    the symmetric states (``|row (I - T T^T)| <= SYMMETRY_RTOL |row|``); the weights on the
    sensor rows."""
    idx = {n: i for i, n in enumerate(sensors)}
    names, rows = [], []
    for name in sensors:
        q, _, lab = name.partition("_t")
        if not lab.startswith("L") or f"{q}_tR{lab[1:]}" not in idx:
            continue
        for s in (1.0, -1.0):
            w = np.zeros(len(sensors))
            w[idx[name]], w[idx[f"{q}_tR{lab[1:]}"]] = 0.5, 0.5 * s
            row = w @ C
            nrm = np.linalg.norm(row)
            if nrm > 0 and np.linalg.norm(row - (row @ T) @ T.T) <= SYMMETRY_RTOL * nrm:
                names.append(f"{q}_tM{lab[1:]}")
                rows.append(w)
                break
    return tuple(names), np.array(rows).reshape(len(rows), len(sensors))


def sensor_model(red: LinearSystem, dm: DesignModels) -> SensorModel:
    """The candidate-sensor view of a (reduced) model with ``dm``'s output order."""
    ns = len(dm.sensor_names)
    return SensorModel(A=red.A, B=red.B, C=red.C[:ns], D=red.D[:ns], names=dm.sensor_names,
                       Cz=red.C[ns:], Dz=red.D[ns:], z_names=dm.tracked,
                       input_names=dm.input_names)


def candidate_outputs(dm: DesignModels, rtol: float = 1e-9,
                      one_sided: bool = False) -> tuple[str, ...]:
    """The sensors that can be measured as they are (relative degree one): no direct term
    in the **full-order** evaluation model (``D0, D1, D2`` rows ~0, relative ``rtol``) and a
    nonzero Markov row ``C B``. Accelerometers (direct terms) would have to be integrated,
    which ``m = d = 2`` does not allow (:mod:`vfa.controller.reduction.output_selection`); the
    symmetric sensors (pitch rate, longitudinal/vertical accelerations) do not see the
    antisymmetric inputs at all, exactly, at a symmetric trim.

    At the tails only the pair sensors ``<q>_tM<j>`` (:func:`design_models`) are candidates
    unless ``one_sided``: a gyro on one side also sees the symmetric wing bending, which the
    antisymmetric design model does not contain (measured: the 10 ft initial dihedral of the
    uncertain case, symmetric, then drives the tails into saturation through one-sided roll
    gyros; see ``sim/flex/README.md``)."""
    sys = dm.design
    ns = len(dm.sensor_names)
    direct = np.hstack([sys.D[:ns], dm.D1[:ns], dm.D2[:ns]])
    markov = sys.C[:ns] @ sys.B
    dscale = max(np.abs(direct).max(), 1e-300)
    mscale = max(np.abs(markov).max(), 1e-300)
    return tuple(s for i, s in enumerate(dm.sensor_names)
                 if np.abs(direct[i]).max() <= rtol * dscale
                 and np.abs(markov[i]).max() > rtol * mscale
                 and (one_sided or s.partition("_t")[2][:1] not in ("L", "R")))
