"""Exact linearization of the 3-wing VFA at a (quasi-)trim, and the thesis' linear A_z.

``A = df/dx`` (7x7), ``B = df/du`` (7x5) and ``Bd = df/dd`` (7x2, gusts) are exact CasADi
Jacobians at ``(x0, u0, d = 0)``. The thesis' form (2.12) drops the altitude: ``A6, B6``
delete the ``h`` row and column (the density gradient ``d rho / d h`` is what couples ``h``
back; it gives the 7-state A an extra root near 0).

The thesis' vertical acceleration ``A_z`` (eqs. 4.43, 5.31) is a *linear output defined per
trim*: ``A_z = V0 (A[alpha, alpha] dalpha + B[alpha, :] du)``, i.e. ``Az_C`` has the single
entry ``V0 A[alpha, alpha]`` in the alpha column and ``Az_D = V0 B[alpha, :]``
(30 * -4.104 = -123.12 at eta0 = 10 deg). The Jacobians of the *nonlinear* normal
acceleration ``a_z_nonlinear`` are given separately (``a_z_nonlinear_C/_D``); they are
not the same (the thesis' row neglects e.g. the q and eta terms).

Examples
--------
>>> import numpy as np
>>> from vfa.model.dynamics import build_model
>>> from vfa.model.trim import trim
>>> m = build_model("thesis")
>>> lin = linearize(m, trim(m))
>>> round(float(lin.Az_C[0, lin.index6("alpha")]), 2)
-123.12
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .dynamics import INPUT_NAMES, STATE_NAMES, VFAModel, X
from .lazy import lazy_property
from .modes import Mode, identify_modes
from .trim import TrimPoint

#: States of the h-less (thesis) form, order of (2.12).
STATE_NAMES6: tuple[str, ...] = tuple(n for n in STATE_NAMES if n != "h")
_KEEP6 = np.array([X[n] for n in STATE_NAMES6])


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Linearization:
    """Linear model at a trim point (deviation variables).

    Attributes
    ----------
    A, B, Bd : numpy.ndarray
        7x7, 7x5, 7x2 Jacobians (states ``STATE_NAMES``, inputs ``INPUT_NAMES``, gusts).
    A6, B6, Bd6 : numpy.ndarray
        h-less form (states ``STATE_NAMES6``): 6x6, 6x5, 6x2.
    eigenvalues : numpy.ndarray (6,)
        Eigenvalues of ``A6`` (the thesis' form), least stable first.
    eigenvalues_full : numpy.ndarray (7,)
        Eigenvalues of ``A``.
    modes : tuple of Mode
        Named modes of ``A6`` (computed on first read: the eigenvectors of
        :func:`~vfa.model.modes.identify_modes` need ``scipy.linalg``, which a simulation
        that reads only the trim and the A_z output does not import).
    Az_C, Az_D : numpy.ndarray
        The thesis' linear A_z output on the 7 states (1x7) and 5 inputs (1x5).
    Az_C6 : numpy.ndarray
        The same on the 6 states of the h-less form (1x6).
    a_z_nonlinear_C, a_z_nonlinear_D : numpy.ndarray
        Jacobians (1x7, 1x5) of the nonlinear normal acceleration at the trim.
    a_z0 : float
        Nonlinear normal acceleration at the trim (ft/s^2).
    x0, u0 : numpy.ndarray
        The trim point.
    """

    A: np.ndarray = field(repr=False)
    B: np.ndarray = field(repr=False)
    Bd: np.ndarray = field(repr=False)
    A6: np.ndarray = field(repr=False)
    B6: np.ndarray = field(repr=False)
    Bd6: np.ndarray = field(repr=False)
    eigenvalues: np.ndarray
    eigenvalues_full: np.ndarray = field(repr=False)
    Az_C: np.ndarray = field(repr=False)
    Az_D: np.ndarray = field(repr=False)
    Az_C6: np.ndarray = field(repr=False)
    a_z_nonlinear_C: np.ndarray = field(repr=False)
    a_z_nonlinear_D: np.ndarray = field(repr=False)
    a_z0: float = 0.0
    x0: np.ndarray = field(default=None, repr=False)
    u0: np.ndarray = field(default=None, repr=False)
    state_names: tuple[str, ...] = STATE_NAMES
    state_names6: tuple[str, ...] = STATE_NAMES6
    input_names: tuple[str, ...] = INPUT_NAMES

    @staticmethod
    def index(name: str) -> int:
        """Index of state ``name`` in the 7-state form."""
        return X[name]

    @staticmethod
    def index6(name: str) -> int:
        """Index of state ``name`` in the 6-state (h-less) form."""
        return STATE_NAMES6.index(name)

    @property
    def Az(self) -> tuple[np.ndarray, np.ndarray]:
        """The thesis' linear A_z output ``(C_Az (1x7), D_Az (1x5))``."""
        return self.Az_C, self.Az_D

    @lazy_property
    def modes(self) -> tuple[Mode, ...]:
        """Named modes of ``A6`` (:func:`~vfa.model.modes.identify_modes`)."""
        return identify_modes(self.A6, STATE_NAMES6)

    def mode(self, name: str) -> Mode:
        """The mode called ``name`` (``short_period``, ``phugoid``, ...)."""
        for md in self.modes:
            if md.name == name:
                return md
        raise KeyError(f"no mode {name!r}; modes are {[md.name for md in self.modes]}")


def _sorted_eigs(A: np.ndarray) -> np.ndarray:
    w = np.linalg.eigvals(A)
    order = np.lexsort((-w.imag, -w.real))
    return _frozen_c(w[order])


def _frozen_c(a) -> np.ndarray:
    a = np.array(a, dtype=complex)
    a.setflags(write=False)
    return a


def linearize(m: VFAModel, tp: TrimPoint) -> Linearization:
    """Linearize ``m`` at the trim point ``tp`` (exact CasADi Jacobians, d = 0).

    Parameters
    ----------
    m : VFAModel
    tp : TrimPoint

    Returns
    -------
    Linearization
    """
    d0 = np.zeros(m.n_d)
    A, B, Bd = (np.array(v, dtype=float) for v in m.jac(tp.x0, tp.u0, d0))
    Ca, Da = (np.array(v, dtype=float) for v in m.accel_jac(tp.x0, tp.u0, d0))
    a_z0 = float(m.accel(tp.x0, tp.u0, d0))
    A6 = A[np.ix_(_KEEP6, _KEEP6)]
    B6 = B[_KEEP6]
    Bd6 = Bd[_KEEP6]
    ia = X["alpha"]
    V0 = float(tp.x0[X["V"]])
    Az_C = np.zeros((1, m.n_x))
    Az_C[0, ia] = V0 * A[ia, ia]
    Az_D = V0 * B[ia:ia + 1, :]
    Az_C6 = Az_C[:, _KEEP6]
    return Linearization(
        A=_frozen(A), B=_frozen(B), Bd=_frozen(Bd), A6=_frozen(A6), B6=_frozen(B6),
        Bd6=_frozen(Bd6), eigenvalues=_sorted_eigs(A6), eigenvalues_full=_sorted_eigs(A),
        Az_C=_frozen(Az_C), Az_D=_frozen(Az_D), Az_C6=_frozen(Az_C6),
        a_z_nonlinear_C=_frozen(Ca), a_z_nonlinear_D=_frozen(Da), a_z0=a_z0,
        x0=tp.x0, u0=tp.u0)
