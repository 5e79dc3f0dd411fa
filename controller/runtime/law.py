"""A run-time control law: one CasADi Function every backend evaluates.

A law is a *pure* continuous-time system

.. math::

    \\dot x_c = f(x_c, y, z_{cmd}, \\eta_{meas}), \\qquad u = h(x_c, y, z_{cmd}, \\eta_{meas})

defined once, symbolically, as ``rhs(xc, y, zcmd, sched) -> (xc_dot, u)``. The Python
backend of the simulator evaluates this Function (CasADi's virtual machine), the compiled
backend generates C from the same Function, and :mod:`vfa.codegen` exports it as an
embeddable controller library.

Signal conventions (deviations from the reference trim unless stated)
---------------------------------------------------------------------
``y`` : the physical measurements ``y = [y_p; z]`` (``y_names``): the strictly proper
    measurements ``y_p`` followed by the measured tracked outputs ``z`` (VFA: ``q``, ``eta``,
    ``A_z``). The integral errors ``w_z = int (z - z_cmd) dt`` of (4.4)/(5.3)/(6.46) run in the
    flight computer, so they are controller states (component ``w_z``); the thesis'
    augmented measurement ``[y_p; w_z] = C x`` is rebuilt inside the law.
``zcmd`` : commands of the tracked outputs (``z_names``).
``sched`` : the measured absolute dihedral ``eta`` (rad); fixed-gain laws ignore it.
``u`` : actuator commands (``u_names``).

``feedthrough`` tells whether ``u`` depends on ``y`` directly (rd2/rd3: the zero-adding
operators act on signals whose derivative contains ``L e_y``); such a law must be connected
to measurements that do not depend on ``u`` directly.

Held states and exponential groups (rd3 with a normalised tuner, :mod:`.tuner`)
-------------------------------------------------------------------------------
``held_components`` have zero rate in ``rhs`` and are set once per integration step by
``sample(xc) -> xc`` (a sample-and-hold register, not an integrator). An
:class:`ExponentialGroup` declares components whose rates are, entry by entry,
``rate * A @ [c_1; ...; c_k] + (the rest)`` with ``rate`` a held component: the closed loop
integrates that linear part exactly (:func:`vfa.model.integrate.etdrk4`). A caller that
integrates ``rhs`` itself must call ``sample`` at the start of every step.

Linear part (fixed-gain observer laws)
--------------------------------------
A :class:`LinearPart` declares that the rate of one component is ``A @ component + (the
rest)`` with a constant ``A`` (baseline and rd1 without a schedule: the observer (4.8) is
``A_o x_m + B_z z_cmd + L [y_p; w_z]``, ``A_o = A - B K - L C``). ``rhs_rest`` is ``rhs``
without that term, built from the rest's own expression (not as ``rhs - A x``, which would
cost the product it saves and cancel digits); :meth:`Law.rest_law` is the law with
``rhs_rest`` as its ``rhs``, for an integrator that adds ``A x`` itself (the flex closed
loop's exponential step, :mod:`vfa.sim.flex.exponential`).

Run-time gains
--------------
A law may take its gains as a run-time input instead of constants: ``rhs_of_gains(xc, y,
zcmd, sched, gains) -> (xc_dot, u)`` with the values ``gains``; then ``rhs`` is that Function
evaluated at ``gains`` (constants folded) and the closed loop (:mod:`vfa.sim.loop.closed_loop`)
reads the gains from its run parameters, so one compiled library serves every design of the
same structure (the clairvoyant reference designs one per sampled plant).
:attr:`Law.structure_digest` identifies the equations without the gain values.

Examples
--------
>>> import casadi as ca, numpy as np
>>> sym = LawSymbols(Layout.of([("w_z", 1), ("x_m", 2)]), p=2, d=1)
>>> x_m = sym.part("x_m")
>>> law = sym.law("demo", {"w_z": sym.y[1:] - sym.zcmd, "x_m": -x_m}, -x_m[:1],
...               xc0=np.zeros(3), names=("q", "z"), z_names=("z",), u_names=("u",))
>>> u, xc_dot = law.evaluate(np.array([0.0, 1.0, 2.0]), [0.5, 0.1], [0.0], 0.0)
>>> u.tolist(), xc_dot.tolist()
([-1.0], [0.1, -1.0, -2.0])
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from vfa.model.fastcall import FastFunction
from vfa.model.layout import Layout
from vfa.model.lazy import lazy_property
from vfa.model.sxlock import SX_LOCK

__all__ = ["Law", "LawSymbols", "ExponentialGroup", "LinearPart", "RHS_INPUTS", "RHS_OUTPUTS",
           "GAINS_INPUT"]

#: Named inputs and outputs of every law's ``rhs`` Function.
RHS_INPUTS = ("xc", "y", "zcmd", "sched")
RHS_OUTPUTS = ("xc_dot", "u")
#: The extra last input of ``rhs_of_gains`` (a law with run-time gains).
GAINS_INPUT = "gains"


@dataclass(frozen=True)
class ExponentialGroup:
    """Components ``c_1..c_k`` (same shape) with the linear part ``rate * A`` acting across
    them, entry by entry (module docstring).

    Parameters
    ----------
    components : tuple of str
        ``k`` state components.
    A : (k, k) array
        Constant matrix (its eigenvalues: one repeated or distinct real ones).
    rate : str
        A held one-entry component (the time scale, e.g. ``g_Omega``).
    """

    components: tuple[str, ...]
    A: Any
    rate: str

    def to_json(self) -> dict:
        """JSON-ready form (part of the law's digest)."""
        return {"components": list(self.components), "A": np.asarray(self.A).tolist(),
                "rate": self.rate}


@dataclass(frozen=True, eq=False)
class LinearPart:
    """``d component / dt = A @ component + (the rest)``, ``A`` constant (module docstring).

    Parameters
    ----------
    component : str
        A vector state component.
    A : (k, k) array
        The constant matrix (``k`` the component's size).
    """

    component: str
    A: Any

    def to_json(self) -> dict:
        """JSON-ready form (part of the law's digest)."""
        return {"component": self.component, "A": np.asarray(self.A).tolist()}


@dataclass(frozen=True, eq=False)
class Law:
    """A run-time control law (module docstring): its Function and how to read its state.

    Attributes
    ----------
    kind : str
        Registry kind (``baseline``, ``rd1``, ...).
    rhs : casadi.Function
        ``(xc, y, zcmd, sched) -> (xc_dot, u)``.
    layout : Layout
        Named components of ``xc`` (e.g. ``w_z``, ``x_m``, ``Theta``; matrices row-major).
    xc0 : ndarray
        Initial state (observer and filters at zero, parameters at their initial values).
    y_names, z_names, u_names : tuple of str
        Signal names (``y = [y_p; z]``).
    feedthrough : bool
        Whether ``u`` depends on ``y`` directly.
    scheduled : bool
        Gains interpolated in ``sched``.
    parameter_components : tuple of (str or tuple of str)
        State components whose concatenation is the logged parameter vector
        (:meth:`adaptive_parameters`); a tuple of same-shape components stands for their sum
        (rd3: ``("Omega_p", "X1d_Omega")`` is the tuner output :math:`\\Omega`).
    adaptive_components : tuple of str
        State components a frozen-parameter snapshot holds constant.
    held_components : tuple of str
        Components with zero rate, set once per step by ``sample`` (module docstring).
    sample : casadi.Function or None
        ``xc -> xc``: the held components updated from the state (None: nothing held).
    exponential : tuple of ExponentialGroup
        Linear parts the closed loop integrates exactly.
    linear : LinearPart or None
        A constant linear part of one component's rate (module docstring).
    rhs_rest : casadi.Function or None
        ``rhs`` without ``linear`` (same signature); given exactly when ``linear`` is.
    config : object
        The frozen law configuration (adaptation gains, projection, ...), or None.
    options : dict
        JSON-ready options (configuration and derived constants; provenance).
    schedule_hash : str
        Content hash of the gain schedule compiled into ``rhs``.
    gains : ndarray
        Run-time gain values (empty: the gains are constants of ``rhs``).
    rhs_of_gains : casadi.Function or None
        ``(xc, y, zcmd, sched, gains) -> (xc_dot, u)`` (module docstring "Run-time gains");
        ``rhs`` is it at ``gains``.
    """

    kind: str
    rhs: ca.Function
    layout: Layout
    xc0: np.ndarray
    y_names: tuple[str, ...]
    z_names: tuple[str, ...]
    u_names: tuple[str, ...]
    feedthrough: bool = False
    scheduled: bool = False
    parameter_components: tuple[Any, ...] = ()
    adaptive_components: tuple[str, ...] = ()
    held_components: tuple[str, ...] = ()
    sample: ca.Function | None = None
    exponential: tuple[ExponentialGroup, ...] = ()
    linear: LinearPart | None = None
    rhs_rest: ca.Function | None = None
    config: Any = None
    options: Mapping[str, Any] = field(default_factory=dict)
    schedule_hash: str = ""
    gains: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rhs_of_gains: ca.Function | None = None

    def __post_init__(self) -> None:
        if tuple(self.rhs.name_in()) != RHS_INPUTS or tuple(self.rhs.name_out()) != RHS_OUTPUTS:
            raise ValueError(f"law rhs must map {RHS_INPUTS} -> {RHS_OUTPUTS}, got "
                             f"{self.rhs.name_in()} -> {self.rhs.name_out()}")
        sizes = {k: self.rhs.size1_in(i) for i, k in enumerate(RHS_INPUTS)}
        want = {"xc": self.layout.size, "y": len(self.y_names), "zcmd": len(self.z_names),
                "sched": 1}
        if sizes != want:
            raise ValueError(f"law rhs input sizes {sizes} do not match its layout/names {want}")
        if self.rhs.size1_out(1) != len(self.u_names):
            raise ValueError("law rhs output u does not match u_names")
        xc0 = np.array(self.xc0, dtype=float).reshape(-1)
        if xc0.size != self.layout.size:
            raise ValueError(f"xc0 has {xc0.size} entries, the layout {self.layout.size}")
        xc0.setflags(write=False)
        object.__setattr__(self, "xc0", xc0)
        params = tuple(p if isinstance(p, str) else tuple(p) for p in self.parameter_components)
        object.__setattr__(self, "parameter_components", params)
        for attr in ("adaptive_components", "held_components"):
            object.__setattr__(self, attr, tuple(getattr(self, attr)))
        flat = [n for p in params for n in ((p,) if isinstance(p, str) else p)]
        for attr, names in (("parameter_components", flat),
                            ("adaptive_components", self.adaptive_components),
                            ("held_components", self.held_components)):
            missing = [n for n in names if n not in self.layout.names]
            if missing:
                raise ValueError(f"{attr} {missing} are not state components "
                                 f"{list(self.layout.names)}")
        object.__setattr__(self, "exponential", tuple(self.exponential))
        self._check_gains()
        self._check_sampling()
        self._check_linear()
        object.__setattr__(self, "_param_idx", [
            [self.layout.indices([n]) for n in ((p,) if isinstance(p, str) else p)]
            for p in params])
        object.__setattr__(self, "_local", threading.local())

    def _check_sampling(self) -> None:
        """``sample`` maps ``xc`` to ``xc``; held components have zero rate; exponential
        groups name same-size components, a ``(k, k)`` matrix and a held one-entry rate."""
        if self.held_components and self.sample is None:
            raise ValueError(f"held components {list(self.held_components)} need a sample "
                             "function")
        if self.sample is not None and (self.sample.n_in() != 1 or self.sample.n_out() != 1
                                        or self.sample.size1_in(0) != self.layout.size
                                        or self.sample.size1_out(0) != self.layout.size):
            raise ValueError(f"law sample must map xc ({self.layout.size}) -> xc")
        if self.held_components:
            with SX_LOCK:
                xc = ca.SX.sym("xc", self.layout.size)
                rate = self.rhs(xc, ca.SX.sym("y", len(self.y_names)),
                                ca.SX.sym("z", len(self.z_names)), ca.SX.sym("s"))[0]
                idx = self.layout.indices(self.held_components)
                moving = [int(i) for i in idx if not rate[int(i)].is_zero()]
            if moving:
                raise ValueError(f"held components {list(self.held_components)} must have "
                                 f"zero rate in rhs (entries {moving} do not)")
        sizes = self.layout.sizes()
        for grp in self.exponential:
            A = np.asarray(grp.A, dtype=float)
            k = len(grp.components)
            bad = [n for n in grp.components if n not in sizes]
            if bad or A.shape != (k, k) or len({sizes[n] for n in grp.components}) != 1:
                raise ValueError(f"exponential group {grp.to_json()}: needs {k} existing "
                                 "same-size components and a (k, k) matrix")
            if grp.rate not in self.held_components or sizes[grp.rate] != 1:
                raise ValueError(f"exponential group rate {grp.rate!r} must be a held "
                                 "one-entry component")

    def _check_gains(self) -> None:
        """``rhs_of_gains`` has ``rhs``'s signature plus the gains input of ``gains``' size."""
        g = np.array(self.gains, dtype=float).reshape(-1)
        g.setflags(write=False)
        object.__setattr__(self, "gains", g)
        f = self.rhs_of_gains
        if f is None:
            if g.size:
                raise ValueError("law gains need rhs_of_gains")
            return
        if (tuple(f.name_in()) != (*RHS_INPUTS, GAINS_INPUT)
                or tuple(f.name_out()) != RHS_OUTPUTS
                or any(f.sparsity_in(i) != self.rhs.sparsity_in(i) for i in range(4))
                or f.size1_in(4) != g.size):
            raise ValueError(f"law rhs_of_gains must map {(*RHS_INPUTS, GAINS_INPUT)} -> "
                             f"{RHS_OUTPUTS} with {g.size} gains")
        if self.linear is not None:
            raise ValueError("a law with run-time gains declares no constant linear part")

    def _check_linear(self) -> None:
        """``linear`` and ``rhs_rest`` come together; ``A`` fits its component; ``rhs_rest``
        has ``rhs``'s signature."""
        if (self.linear is None) != (self.rhs_rest is None):
            raise ValueError("a law's linear part and its rhs_rest come together")
        if self.linear is None:
            return
        sizes = self.layout.sizes()
        k = sizes.get(self.linear.component)
        A = np.asarray(self.linear.A, dtype=float)
        if k is None or A.shape != (k, k):
            raise ValueError(f"linear part {self.linear.component!r}: needs an existing "
                             f"component and a (k, k) matrix, got {A.shape}")
        r = self.rhs_rest
        if (tuple(r.name_in()) != RHS_INPUTS or tuple(r.name_out()) != RHS_OUTPUTS
                or any(r.sparsity_in(i) != self.rhs.sparsity_in(i) for i in range(4))):
            raise ValueError("law rhs_rest must have the signature of rhs")

    def rest_law(self) -> Law:
        """This law with ``rhs_rest`` as its ``rhs`` and no linear part: for an integrator
        that adds ``linear.A @ component`` itself (its ``kind`` gets ``-rest``).

        Raises
        ------
        ValueError
            The law declares no linear part.
        """
        if self.linear is None:
            raise ValueError(f"law {self.name!r} declares no linear part")
        return dataclasses.replace(self, kind=f"{self.kind}-rest", rhs=self.rhs_rest,
                                   linear=None, rhs_rest=None)

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_local", None)  # per-thread evaluators are rebuilt on use
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        object.__setattr__(self, "_local", threading.local())

    # -- identity -------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """``kind``, with ``+sched`` when gain scheduled."""
        return f"{self.kind}+sched" if self.scheduled else self.kind

    @property
    def n_xc(self) -> int:
        """Controller state dimension (integrators of the flight computer)."""
        return self.layout.size

    @lazy_property
    def digest(self) -> str:
        """sha256 of the serialized ``rhs``, ``sample`` and exponential groups (identifies
        the law's equations, gains and step)."""
        with SX_LOCK:
            h = hashlib.sha256(self.rhs.serialize().encode())
            if self.sample is not None:
                h.update(self.sample.serialize().encode())
        h.update(json.dumps([g.to_json() for g in self.exponential]).encode())
        if self.linear is not None:
            h.update(json.dumps(self.linear.to_json()).encode())
        return h.hexdigest()

    @lazy_property
    def structure_digest(self) -> str:
        """:attr:`digest` without the run-time gain values (``rhs_of_gains`` in place of
        ``rhs``): equal for every design of one structure; :attr:`digest` for a law without
        run-time gains."""
        if self.rhs_of_gains is None:
            return self.digest
        with SX_LOCK:
            h = hashlib.sha256(self.rhs_of_gains.serialize().encode())
            if self.sample is not None:
                h.update(self.sample.serialize().encode())
        h.update(json.dumps([g.to_json() for g in self.exponential]).encode())
        return h.hexdigest()

    @property
    def shapes(self) -> dict[str, tuple[int, ...]]:
        """Shape of each state component."""
        return self.layout.shapes

    def integrator_counts(self) -> dict[str, int]:
        """Integrators per state component plus ``total`` (compare Table 6.1); held
        components are registers, not integrators, and are left out."""
        counts = {k: v for k, v in self.layout.sizes().items()
                  if k not in self.held_components}
        counts["total"] = sum(counts.values())
        return counts

    # -- state ----------------------------------------------------------------------------
    def initial_state(self) -> np.ndarray:
        """A copy of ``xc0``."""
        return self.xc0.copy()

    def unpack(self, xc) -> dict[str, np.ndarray]:
        """Named views of a controller state (matrices reshaped)."""
        return self.layout.unpack(np.asarray(xc, dtype=float))

    def pack(self, parts: Mapping[str, Any]) -> np.ndarray:
        """Controller state from named parts (missing components are zero)."""
        return self.layout.pack(parts, fill_zero=True)

    def adaptive_parameters(self, xc) -> np.ndarray:
        """The logged parameter vector (``parameter_components`` of ``xc``, flattened; a
        tuple of components is summed)."""
        x = np.asarray(xc, dtype=float)
        parts = [sum(x[..., i] for i in group) for group in self._param_idx]
        return np.concatenate(parts, axis=-1) if parts else x[..., :0]

    # -- numeric evaluation -------------------------------------------------------------
    def _fast(self) -> FastFunction:
        f = getattr(self._local, "fast", None)
        if f is None:
            f = self._local.fast = FastFunction(self.rhs)
        return f

    def evaluate(self, xc, y, zcmd, sched) -> tuple[np.ndarray, np.ndarray]:
        """``(u, xc_dot)`` at one point (copies; thread-safe)."""
        xc_dot, u = self._fast()(np.asarray(xc, dtype=float), np.asarray(y, dtype=float),
                                 np.asarray(zcmd, dtype=float),
                                 np.asarray(sched, dtype=float).reshape(1))
        return u.copy(), xc_dot.copy()

    def derivative(self, xc, y, zcmd, sched) -> np.ndarray:
        """``d xc / dt``."""
        return self.evaluate(xc, y, zcmd, sched)[1]

    def output(self, xc, y, zcmd, sched) -> np.ndarray:
        """``u``."""
        return self.evaluate(xc, y, zcmd, sched)[0]

    def __repr__(self) -> str:
        return f"<Law {self.name}: n_xc={self.n_xc}>"


class LawSymbols:
    """Symbols of one law evaluation: ``xc`` split by its layout, ``y``, ``zcmd``, ``sched``.

    Parameters
    ----------
    layout : Layout
        Components of ``xc``.
    p, d : int
        Sizes of ``y = [y_p; z]`` and of ``z`` (= ``zcmd``).
    """

    def __init__(self, layout: Layout, p: int, d: int):
        self.layout = layout
        self.xc = ca.SX.sym("xc", layout.size)
        self.y = ca.SX.sym("y", p)
        self.zcmd = ca.SX.sym("zcmd", d)
        self.sched = ca.SX.sym("sched", 1)
        self._parts = layout.split(self.xc)
        self.d = d

    def part(self, name: str):
        """State component ``name`` (a matrix for matrix-valued components)."""
        return self._parts[name]

    @property
    def y_p(self):
        """The strictly proper measurements (first ``p - d`` entries of ``y``)."""
        return self.y[: self.y.numel() - self.d]

    @property
    def z(self):
        """The measured tracked outputs (last ``d`` entries of ``y``)."""
        return self.y[self.y.numel() - self.d:]

    def rhs(self, name: str, rates: Mapping[str, Any], u) -> ca.Function:
        """``(xc, y, zcmd, sched) -> (xc_dot, u)`` from the rate of every component."""
        return ca.Function(name, [self.xc, self.y, self.zcmd, self.sched],
                           [self.layout.join(rates), u], list(RHS_INPUTS), list(RHS_OUTPUTS))

    def sample(self, name: str, held: Mapping[str, Any]) -> ca.Function:
        """``xc -> xc`` with the ``held`` components replaced by their expressions (which
        may depend on ``xc`` only)."""
        parts = {n: held.get(n, self._parts[n]) for n in self.layout.names}
        out = self.layout.join(parts)
        free = [s for s in (self.y, self.zcmd, self.sched) if ca.depends_on(out, s)]
        if free:
            raise ValueError(f"sample {name!r} may depend on xc only")
        return ca.Function(name, [self.xc], [out], ["xc"], ["xc_held"])

    def law(self, kind: str, rates: Mapping[str, Any], u, *, xc0, names: Sequence[str],
            z_names: Sequence[str], u_names: Sequence[str],
            linear: tuple[LinearPart, Any] | None = None, **kw) -> Law:
        """The :class:`Law` with these rates and output (``names`` are the ``y_names``;
        ``linear``: a :class:`LinearPart` and the expression of the rest of its
        component's rate)."""
        extra = {}
        if linear is not None:
            part, rest = linear
            extra = {"linear": part, "rhs_rest": self.rhs(
                f"{kind}_rhs_rest", {**rates, part.component: rest}, u)}
        return Law(kind=kind, rhs=self.rhs(f"{kind}_rhs", rates, u), layout=self.layout,
                   xc0=np.asarray(xc0, dtype=float), y_names=tuple(names),
                   z_names=tuple(z_names), u_names=tuple(u_names), **extra, **kw)
