"""Mode identification of the linearized 3-wing VFA by participation factors.

For each eigenvalue ``lambda_k`` of the (h-less, 6-state) A the participation factor of state
``i`` is ``p_ik = |w_ik v_ik|`` (left/right eigenvectors, normalized ``sum_i p_ik = 1``); it
is independent of state scaling. States are grouped as

* ``V, theta`` (speed/attitude) -> ``phugoid`` -- the lightly damped pair the thesis calls
  the *pitch mode* (about 1.74 rad/s at eta0 = 10 deg);
* ``alpha, q`` -> ``short_period`` (about 5.8 rad/s);
* ``eta, etadot`` -> dihedral. The heavily damped hinge (``k_c`` = 1.414e5 ft lbf s) makes
  the dihedral mode two real roots: ``dihedral_fast`` (etadot-dominated, about -7.2 1/s)
  and ``dihedral_slow`` (eta-dominated, about -0.011 1/s);
* ``h`` (7-state form only) -> ``altitude`` (the density-gradient root near 0).

Examples
--------
>>> import numpy as np
>>> A = np.diag([-1.0, -2.0])
>>> [m.name for m in identify_modes(A, ("eta", "etadot"))]
['dihedral_slow', 'dihedral_fast']
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vfa.model.lazy_import import lazy_module

sla = lazy_module("scipy.linalg")  # imported on first use (vfa.model.lazy_import)

GROUPS: dict[str, tuple[str, ...]] = {
    "phugoid": ("V", "theta"),
    "short_period": ("alpha", "q"),
    "dihedral": ("eta", "etadot"),
    "altitude": ("h",),
}


@dataclass(frozen=True)
class Mode:
    """One mode: a complex-conjugate pair or a real eigenvalue.

    Attributes
    ----------
    name : str
        ``short_period``, ``phugoid``, ``dihedral_fast``, ``dihedral_slow``, ``altitude``
        (duplicates get a numeric suffix).
    eigenvalues : tuple of complex
        The pair (positive imaginary part first) or the single real root.
    wn : float
        Natural frequency ``|lambda|`` (rad/s).
    zeta : float
        Damping ratio ``-Re(lambda) / |lambda|`` (1 or -1 for real roots).
    participation : dict
        Participation share of each state group.
    """

    name: str
    eigenvalues: tuple[complex, ...]
    wn: float
    zeta: float
    participation: dict

    @property
    def stable(self) -> bool:
        """True when every eigenvalue of the mode has a negative real part."""
        return all(e.real < 0.0 for e in self.eigenvalues)

    def as_dict(self) -> dict:
        """JSON-friendly representation (eigenvalues as ``[re, im]``)."""
        return {"name": self.name, "eigenvalues": [[e.real, e.imag] for e in self.eigenvalues],
                "wn": self.wn, "zeta": self.zeta, "participation": dict(self.participation)}


def participation_factors(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues and normalized participation factors ``P[i, k]`` (state i, mode k)."""
    w, vl, vr = sla.eig(A, left=True, right=True)
    P = np.abs(vl.conj() * vr)
    P = P / P.sum(axis=0, keepdims=True)
    return w, P


def identify_modes(A: np.ndarray, state_names: tuple[str, ...], tol: float = 1e-9
                   ) -> tuple[Mode, ...]:
    """Group the eigenvalues of ``A`` into named modes (see module docstring).

    Parameters
    ----------
    A : (n, n) array
    state_names : tuple of str
        Names of the states of ``A`` (a subset of the model's ``STATE_NAMES``).
    tol : float
        Imaginary parts below ``tol * max(1, |lambda|)`` are treated as real.

    Returns
    -------
    tuple of Mode
        Sorted by decreasing real part of the eigenvalue (least stable first).
    """
    w, P = participation_factors(np.asarray(A, dtype=float))
    groups = {g: [state_names.index(s) for s in names if s in state_names]
              for g, names in GROUPS.items()}
    groups = {g: idx for g, idx in groups.items() if idx}
    used = np.zeros(len(w), dtype=bool)
    raw = []
    for k in np.argsort(-w.real, kind="stable"):
        if used[k]:
            continue
        lam = w[k]
        is_real = abs(lam.imag) <= tol * max(1.0, abs(lam))
        members = [k]
        if not is_real:
            rest = [j for j in range(len(w)) if not used[j] and j != k]
            j = min(rest, key=lambda j: abs(w[j] - lam.conjugate()))
            members.append(j)
        used[members] = True
        share = {g: float(P[idx][:, members].sum() / len(members)) for g, idx in groups.items()}
        if is_real:
            eigs = (complex(lam.real, 0.0),)
        else:
            eigs = (complex(lam.real, abs(lam.imag)), complex(lam.real, -abs(lam.imag)))
        wn = float(abs(lam))
        zeta = float(-lam.real / wn) if wn > 0 else 1.0
        raw.append((eigs, wn, zeta, share, is_real))
    modes = []
    for eigs, wn, zeta, share, is_real in raw:
        group = max(share, key=share.get)
        name = group
        if group == "dihedral":
            if is_real:
                i_eta = state_names.index("eta") if "eta" in state_names else None
                i_rate = state_names.index("etadot") if "etadot" in state_names else None
                name = "dihedral_slow"
                if i_eta is not None and i_rate is not None:
                    k = int(np.argmin(np.abs(w - eigs[0])))
                    name = "dihedral_fast" if P[i_rate, k] > P[i_eta, k] else "dihedral_slow"
        modes.append([name, eigs, wn, zeta, share])
    names = [md[0] for md in modes]
    for nm in set(names):
        dup = [i for i, x in enumerate(names) if x == nm]
        if len(dup) > 1:
            for r, i in enumerate(sorted(dup, key=lambda i: -modes[i][2])):
                modes[i][0] = f"{nm}_{r + 1}"
    return tuple(Mode(*md) for md in modes)
