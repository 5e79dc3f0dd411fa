"""python-control exports with named signals: plants, frozen controllers, loop gains.

Every linear object of the analysis (a design plant, the frozen baseline or adaptive
controller ``x_k' = A_k x_k + B_k y``, ``u = C_k x_k + D_k y`` of
:class:`~vfa.controller.analysis.closed_loop.ControllerSS`, the loop gain ``L_u`` broken at the
plant input of :class:`~vfa.controller.analysis.loop_gain.LoopGain`) becomes a
:class:`control.StateSpace` whose inputs, outputs and states carry the signal names, so that
python-control's own tools (``frequency_response``, ``bode_plot``, ``nyquist_response``, ``poles``,
``zeros``, ``interconnect`` by name) apply directly.

Examples
--------
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_43
>>> sys = plant_statespace(thesis_plant_4_43())
>>> sys.input_labels, sys.output_labels
(['delta_e'], ['q', 'w_Az'])
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import control as ct
import numpy as np
from vfa.controller.analysis.loop_gain import LoopGain
from vfa.controller.plants.plant import Plant

if TYPE_CHECKING:
    from vfa.controller.analysis.closed_loop import ControllerSS

__all__ = ["default_names", "plant_statespace", "controller_statespace", "loop_statespace"]


def default_names(names: Sequence[str] | None, count: int, prefix: str) -> list[str]:
    """``names`` as a list, or ``prefix[0] ... prefix[count-1]`` when None.

    Raises
    ------
    ValueError
        When ``names`` does not have ``count`` entries.

    Examples
    --------
    >>> default_names(None, 2, "y")
    ['y0', 'y1']
    """
    if names is None:
        return [f"{prefix}{i}" for i in range(count)]
    out = [str(n) for n in names]
    if len(out) != count:
        raise ValueError(f"{len(out)} {prefix} names {out} for {count} signals")
    return out


def plant_statespace(plant: Plant, uncertain: bool = False, name: str = "plant") -> ct.StateSpace:
    """The design plant ``x' = A x + B u``, ``y = C x`` (with ``uncertain``:
    ``A + B Lambda* Theta*^T``, ``B Lambda*`` of (4.44)) with the plant's signal names.

    Examples
    --------
    >>> from vfa.controller.plants.thesis_plants import thesis_plant_4_44
    >>> bool(max(plant_statespace(thesis_plant_4_44(), uncertain=True).poles().real) > 0)
    True
    """
    A = plant.uncertain_A() if uncertain else plant.A
    B = plant.uncertain_B() if uncertain else plant.B
    return ct.ss(A, B, plant.C, np.zeros((plant.p, plant.m)),
                 states=default_names(plant.state_names, plant.n, "x"),
                 inputs=default_names(plant.input_names, plant.m, "u"),
                 outputs=default_names(plant.output_names, plant.p, "y"), name=name)


def controller_statespace(ctrl: ControllerSS, y_names: Sequence[str] | None = None,
                          u_names: Sequence[str] | None = None,
                          name: str = "controller") -> ct.StateSpace:
    """A frozen controller as ``control.StateSpace``: inputs the measurements ``y``,
    outputs the actual commands ``u`` (positive feedback sign, as the law computes them),
    states ``xk[i]``.

    Examples
    --------
    >>> from vfa.controller.analysis.closed_loop import ControllerSS
    >>> c = ControllerSS(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), -np.ones((1, 2)))
    >>> controller_statespace(c, ["q", "w_Az"], ["delta_e"]).dcgain().tolist()
    [[-1.0, -1.0]]
    """
    m, p = ctrl.D.shape
    return ct.ss(ctrl.A, ctrl.B, ctrl.C, ctrl.D, inputs=default_names(y_names, p, "y"),
                 outputs=default_names(u_names, m, "u"),
                 states=default_names(None, ctrl.A.shape[0], "xk"), name=name)


def loop_statespace(loop: LoopGain, u_names: Sequence[str] | None = None,
                    name: str = "L_u") -> ct.StateSpace:
    """The loop gain ``L_u`` (negative feedback, broken at the plant input) with inputs
    ``v[<u>]`` (the plant input) and outputs ``w[<u>]`` (minus the controller output).

    Examples
    --------
    >>> from vfa.controller.analysis.loop_gain import lqr_loop
    >>> s = loop_statespace(lqr_loop([[0.0]], [[1.0]], [[2.0]]), ["delta_e"])
    >>> s.input_labels, complex(s(1j))
    (['v[delta_e]'], -2j)
    """
    m = loop.B.shape[1]
    u = default_names(u_names, m, "u")
    return ct.ss(loop.A, loop.B, loop.C, loop.D, inputs=[f"v[{n}]" for n in u],
                 outputs=[f"w[{n}]" for n in u], states=default_names(None, loop.A.shape[0], "x"),
                 name=name)
