"""Ready-made plants printed in the thesis (inputs to the design, hard-coded as data).

Examples
--------
>>> from vfa.controller.plants import thesis_plant_4_43
>>> P = thesis_plant_4_43()
>>> P.state_names
('alpha', 'q', 'eta', 'eta_dot', 'V_z')
"""

from __future__ import annotations

import numpy as np

from .plant import Plant

__all__ = ["thesis_plant_4_43", "thesis_plant_4_44", "THESIS_4_44_THETA_T", "THESIS_4_44_LAMBDA"]

#: (4.43) A: states [alpha, q, eta, eta_dot, V_z], 3-wing VFA at 10 deg dihedral,
#: with the integrated vertical acceleration V_z appended (Step 4.2).
_A_4_43 = [
    [-4.104, 1.013, 0.193, 0.100, 0.0],
    [-54.04, 0.255, 1.845, 21.41, 0.0],
    [0.0, 0.0, 0.0, 1.0, 0.0],
    [0.044, 0.819, -0.075, -6.518, 0.0],
    [-123.12, 0.0, 0.0, 0.0, 0.0],
]
#: (4.43) B: elevator delta_e.
_B_4_43 = [[-0.795], [5.991], [0.0], [0.195], [-23.84]]
#: (4.43) C: y = [q, V_z].
_C_4_43 = [[0, 1, 0, 0, 0], [0, 0, 0, 0, 1]]

#: (4.44) Theta*^T (1 x 5) and Lambda* of the uncertain model.
THESIS_4_44_THETA_T = (-31.94, 0.91, 9.1, -9.28, 0.0)
THESIS_4_44_LAMBDA = 0.1


def thesis_plant_4_43() -> Plant:
    """Nominal 3-wing VFA pitch-dihedral model (4.43), already augmented per (4.4).

    The tracking output is :math:`z = A_z` = the last row of (4.43):
    ``Cz = [-123.12, 0, 0, 0, 0]``, ``Dz = -23.84``, ``Bz = -e_5`` (so that
    :math:`\\dot V_z = A_z - A_{z,cmd}`).

    Examples
    --------
    >>> thesis_plant_4_43().B.ravel().tolist()
    [-0.795, 5.991, 0.0, 0.195, -23.84]
    """
    A = np.array(_A_4_43)
    B = np.array(_B_4_43)
    return Plant(
        A=A,
        B=B,
        C=np.array(_C_4_43, dtype=float),
        Bz=np.array([[0.0], [0.0], [0.0], [0.0], [-1.0]]),
        Cz=A[4:5, :],
        Dz=B[4:5, :],
        state_names=("alpha", "q", "eta", "eta_dot", "V_z"),
        input_names=("delta_e",),
        output_names=("q", "V_z"),
        name="thesis (4.43): 3-wing VFA, eta = 10 deg, pitch-dihedral + integrated A_z",
    )


def thesis_plant_4_44() -> Plant:
    """(4.43) with the true uncertainty of (4.44): Lambda* = 0.1, Theta* as printed.

    Examples
    --------
    >>> P = thesis_plant_4_44()
    >>> bool(max(np.linalg.eigvals(P.uncertain_A()).real) > 0)  # unstable pitch mode
    True
    """
    return Plant(
        **{
            **thesis_plant_4_43().__dict__,
            "Theta": np.array(THESIS_4_44_THETA_T).reshape(-1, 1),
            "Lambda": np.array([[THESIS_4_44_LAMBDA]]),
            "name": "thesis (4.44): (4.43) with Lambda* = 0.1 and Theta* as printed",
        }
    )
