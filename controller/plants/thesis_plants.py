"""Ready-made plants printed in the thesis: data files, read with the PLANT.json loader.

``plant_data/thesis_4_43.json`` is (4.43) (3-wing VFA pitch-dihedral model at 10 deg
dihedral, augmented with the integrated vertical acceleration ``w_Az`` by Step 4.2: the
thesis' ``V_z``) with the true uncertainty of (4.44) (``Theta*``, ``Lambda* = 0.1``). The same
file is the plant of the chapter-4 simulation scenarios (``[plant] kind = "linear"``).

Examples
--------
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
>>> P = thesis_plant_4_43()
>>> P.state_names
('alpha', 'q', 'eta', 'eta_dot', 'w_Az')
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path

from vfa.controller.plants.plant import Plant, load_plant_file

__all__ = ["thesis_plant_4_43", "thesis_plant_4_44", "THESIS_4_43_FILE", "THESIS_4_44_THETA_T",
           "THESIS_4_44_LAMBDA"]

#: The data file of (4.43)/(4.44).
THESIS_4_43_FILE = Path(str(resources.files("vfa.controller") / "plant_data"
                            / "thesis_4_43.json"))


@cache
def _file_plant() -> Plant:
    return load_plant_file(THESIS_4_43_FILE)


def thesis_plant_4_43() -> Plant:
    """Nominal 3-wing VFA pitch-dihedral model (4.43), already augmented per (4.4).

    The tracking output is :math:`z = A_z` = the last row of (4.43):
    ``Cz = [-123.12, 0, 0, 0, 0]``, ``Dz = -23.84``, ``Bz = -e_5`` (so that
    :math:`\\dot w_{Az} = A_z - A_{z,cmd}`).

    Examples
    --------
    >>> thesis_plant_4_43().B.ravel().tolist()
    [-0.795, 5.991, 0.0, 0.195, -23.84]
    """
    return _file_plant().nominal()


def thesis_plant_4_44() -> Plant:
    """(4.43) with the true uncertainty of (4.44): Lambda* = 0.1, Theta* as printed.

    Examples
    --------
    >>> import numpy as np
    >>> P = thesis_plant_4_44()
    >>> bool(max(np.linalg.eigvals(P.uncertain_A()).real) > 0)  # unstable pitch mode
    True
    """
    return _file_plant()


#: (4.44) Theta*^T (1 x 5) and Lambda* of the uncertain model (from the data file).
THESIS_4_44_THETA_T = tuple(float(v) for v in _file_plant().Theta.ravel())
THESIS_4_44_LAMBDA = float(_file_plant().Lambda[0, 0])
