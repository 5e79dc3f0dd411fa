"""Real modal form of the full-order evaluation model (for its exact exponential steps).

The states split into the *ignorable* ones (heading and north/east position: nothing depends
on them; their zero eigenvalues form Jordan chains) and the *core*. The core matrix is
diagonalized, ``A_c = V Lambda V^-1`` with ``Lambda`` real block diagonal (``scipy.linalg
.cdf2rdf``: ``[[s, w], [-w, s]]`` for a pair ``s +- j w``, 1 x 1 for real eigenvalues), so
that ``x_c = V xi`` turns the stiff plant into independent modes: a 700-state model has
eigenvalues from ~1e-10 to ~1e5 1/s, which fixed-step RK4 cannot integrate at a useful step
and an exponential integrator integrates exactly (:mod:`.exponential`).

Examples
--------
>>> import numpy as np
>>> A = np.array([[0.0, 1.0, 0.0], [-4.0, -0.4, 0.0], [1.0, 0.0, 0.0]])
>>> mf = modal_form(A, ignorable=(2,))
>>> [b.kind for b in mf.blocks], mf.residual < 1e-12
(['pair'], True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

__all__ = ["ModeBlock", "ModalForm", "modal_form", "IGNORABLE"]

#: States nothing depends on (their derivative rows are kept as they are).
IGNORABLE = ("psi", "x_N", "y_E")


@dataclass(frozen=True)
class ModeBlock:
    """One mode of ``Lambda``: ``kind`` ``"real"`` (``lam`` real) or ``"pair"`` (``lam = s +
    j w``, the block ``[[s, w], [-w, s]]`` at ``index, index + 1``)."""

    kind: str
    index: int
    lam: complex


@dataclass(frozen=True, eq=False)
class ModalForm:
    """``x_core = V xi`` (module docstring).

    Attributes
    ----------
    core, ignorable : ndarray of int
        State indices.
    V, Vinv : ndarray
    Lam : ndarray
        Real block-diagonal ``V^-1 A_c V``.
    blocks : tuple of ModeBlock
    residual : float
        ``||A_c V - V Lam|| / (||A_c|| ||V||)``.
    cond : float
        Condition number of ``V``.
    """

    core: np.ndarray
    ignorable: np.ndarray
    V: np.ndarray
    Vinv: np.ndarray
    Lam: np.ndarray
    blocks: tuple[ModeBlock, ...]
    residual: float
    cond: float


def _check_pairs(w: np.ndarray) -> None:
    """LAPACK returns each complex pair adjacent, positive imaginary part first."""
    k = 0
    while k < len(w):
        if w[k].imag != 0:
            if not (k + 1 < len(w) and w[k].imag > 0 and w[k + 1] == np.conj(w[k])):
                raise ValueError(f"eigenvalue {w[k]} is not followed by its conjugate")
            k += 2
        else:
            k += 1


def modal_form(A: np.ndarray, ignorable) -> ModalForm:
    """:class:`ModalForm` of ``A`` with the given ignorable state indices."""
    n = A.shape[0]
    ign = np.array(sorted(ignorable), dtype=int)
    core = np.array([i for i in range(n) if i not in set(ign.tolist())], dtype=int)
    Ac = A[np.ix_(core, core)]
    if core.size == 0:
        e = np.zeros((0, 0))
        return ModalForm(core=core, ignorable=ign, V=e, Vinv=e, Lam=e, blocks=(), residual=0.0,
                         cond=1.0)
    w, Vc = np.linalg.eig(Ac)
    _check_pairs(w)
    _, V = sla.cdf2rdf(w, Vc)
    scale = np.linalg.norm(V, axis=0)
    pair = np.flatnonzero(w.imag > 0)
    scale[pair] = scale[pair + 1] = np.hypot(scale[pair], scale[pair + 1])
    V = V / scale                      # a pair's two columns share one scale (keeps its block)
    Vinv = np.linalg.inv(V)
    Lam = Vinv @ Ac @ V
    blocks, k = [], 0
    while k < len(w):
        if w[k].imag != 0:
            blocks.append(ModeBlock("pair", k, complex(Lam[k, k], Lam[k, k + 1])))
            k += 2
        else:
            blocks.append(ModeBlock("real", k, complex(Lam[k, k], 0.0)))
            k += 1
    Lb = np.zeros_like(Lam)
    for b in blocks:
        i = b.index
        if b.kind == "real":
            Lb[i, i] = b.lam.real
        else:
            Lb[i:i + 2, i:i + 2] = [[b.lam.real, b.lam.imag], [-b.lam.imag, b.lam.real]]
    res = np.linalg.norm(Ac @ V - V @ Lb) / (np.linalg.norm(Ac) * np.linalg.norm(V))
    return ModalForm(core=core, ignorable=ign, V=V, Vinv=Vinv, Lam=Lb, blocks=tuple(blocks),
                     residual=float(res), cond=float(np.linalg.cond(V)))
