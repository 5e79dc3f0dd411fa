"""ctypes wrappers of the generated libraries, with preallocated numpy buffers.

* :class:`CompiledController` - one controller instance (its own ``xc`` and work struct):
  ``u = ctrl.step(y, z_cmd, sched)`` applies the control at the start of the step and
  advances the controller state by one RK4 step of length ``h`` (inputs held), for use in
  other simulators; ``rhs`` gives the continuous-time right-hand side.
* :class:`CompiledClosedLoop` - the whole closed-loop run in C (``<P>_run``).

Errors reported by the C code (non-finite input, divergence, bad argument) are raised as
:class:`CompiledError` (a ``RuntimeError``) naming the condition.

Examples
--------
>>> ctrl = CompiledController(lib.shared, "vfa_rd3", h=0.005)  # doctest: +SKIP
>>> u = ctrl.step(y, z_cmd, sched)  # doctest: +SKIP
"""

from __future__ import annotations

import ctypes as C
from pathlib import Path

import numpy as np

from .c_templates import ERROR_CODES

_DBL_P = C.POINTER(C.c_double)
_MESSAGES = {v: k for k, v in ERROR_CODES.items()}
_LIBS: dict[str, C.CDLL] = {}


class CompiledError(RuntimeError):
    """A generated C function returned a non-zero status."""


def load_library(path: str | Path) -> C.CDLL:
    """Load (once per process) a generated shared library."""
    key = str(Path(path).resolve())
    if key not in _LIBS:
        if not Path(key).is_file():
            raise CompiledError(f"compiled library {key} does not exist; run 'vfa codegen' first")
        _LIBS[key] = C.CDLL(key)
    return _LIBS[key]


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_DBL_P)


def _rows(sparsity_fn, i: int) -> int:
    """Rows of argument ``i`` from a CasADi ``*_sparsity_in/out`` function (entry 0 of
    its compressed column storage)."""
    sparsity_fn.restype = C.POINTER(C.c_longlong)
    sparsity_fn.argtypes = [C.c_longlong]
    return int(sparsity_fn(i)[0])


def _check(rc: int, what: str) -> None:
    if rc != 0:
        raise CompiledError(f"{what}: {_MESSAGES.get(rc, f'status {rc}')}")


def _f64(a, n: int, what: str) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=np.float64).ravel()
    if arr.size != n:
        raise ValueError(f"{what} must have {n} entries, got {arr.size}")
    return arr


class CompiledController:
    """One instance of a generated controller (state and scratch memory owned here).

    Parameters
    ----------
    library : path
        Shared library containing the controller unit.
    prefix : str
        Unit prefix, e.g. ``"vfa_rd3"``.
    h : float
        Step length of :meth:`step` (s).
    """

    def __init__(self, library: str | Path, prefix: str, h: float):
        lib = load_library(library)
        self.prefix = prefix
        self.h = float(h)
        g = lambda name: getattr(lib, f"{prefix}_{name}")  # noqa: E731
        g("work_size").restype = C.c_ulong
        self._init = g("init")
        self._init.argtypes = [_DBL_P]
        self._rhs = g("ctrl_rhs")
        self._rhs.argtypes = [_DBL_P] * 6 + [C.c_void_p]
        self._step = g("ctrl_step")
        self._step.argtypes = [_DBL_P] * 4 + [C.c_double, _DBL_P, C.c_void_p]
        sizes = {key: _rows(g("rhs_sparsity_in"), i)
                 for i, key in enumerate(("xc", "y", "zcmd", "sched"))}
        sizes["u"] = _rows(g("rhs_sparsity_out"), 1)
        self.sizes = sizes
        nwork = int(g("work_size")())
        self._work = np.zeros((nwork + 7) // 8 + 1, dtype=np.float64)
        self.xc = np.zeros(sizes["xc"])
        self.u = np.zeros(sizes["u"])
        self.xc_dot = np.zeros(sizes["xc"])
        self._y = np.zeros(sizes["y"])
        self._z = np.zeros(sizes["zcmd"])
        self._s = np.zeros(sizes["sched"])
        self.reset()

    def reset(self, xc0: np.ndarray | None = None) -> None:
        """Set the controller state to its initial value (or to ``xc0``)."""
        if xc0 is None:
            _check(self._init(_ptr(self.xc)), f"{self.prefix}_init")
        else:
            self.xc[:] = _f64(xc0, self.xc.size, "xc0")

    def _load(self, y, z_cmd, sched) -> None:
        self._y[:] = _f64(y, self._y.size, "y")
        self._z[:] = _f64(z_cmd, self._z.size, "z_cmd")
        self._s[:] = _f64(sched, self._s.size, "sched")

    def step(self, y, z_cmd, sched) -> np.ndarray:
        """Return ``u`` at the current state and advance ``xc`` by one RK4 step.

        The returned array is an internal buffer, overwritten by the next call.
        """
        self._load(y, z_cmd, sched)
        rc = self._step(_ptr(self.xc), _ptr(self._y), _ptr(self._z), _ptr(self._s),
                        self.h, _ptr(self.u), self._work.ctypes.data)
        _check(rc, f"{self.prefix}_ctrl_step")
        return self.u

    def rhs(self, xc, y, z_cmd, sched) -> tuple[np.ndarray, np.ndarray]:
        """Continuous right-hand side ``(xc_dot, u)`` at an arbitrary state (copies)."""
        self._load(y, z_cmd, sched)
        xc_arr = _f64(xc, self.xc.size, "xc")
        rc = self._rhs(_ptr(xc_arr), _ptr(self._y), _ptr(self._z), _ptr(self._s),
                       _ptr(self.xc_dot), _ptr(self.u), self._work.ctypes.data)
        _check(rc, f"{self.prefix}_ctrl_rhs")
        return self.xc_dot.copy(), self.u.copy()


class CompiledClosedLoop:
    """The generated closed-loop simulation ``<P>_run`` (one work struct per instance).

    Instances are independent (own scratch memory): several may run concurrently in
    different threads (ctypes releases the GIL during the call).
    """

    def __init__(self, library: str | Path, prefix: str):
        lib = load_library(library)
        self.prefix = prefix
        g = lambda name: getattr(lib, f"{prefix}_{name}")  # noqa: E731
        g("work_size").restype = C.c_ulong
        self._run = g("run")
        self._run.argtypes = [_DBL_P] * 4 + [C.c_double, C.c_long, C.c_long, _DBL_P, _DBL_P,
                                             C.POINTER(C.c_long), C.POINTER(C.c_long),
                                             C.POINTER(C.c_int), C.c_void_p]
        self._cap = g("log_capacity")
        self._cap.restype = C.c_long
        self._cap.argtypes = [C.c_long, C.c_long]
        sp_in = g("rhs_sparsity_in")
        self.nx, self.nr, self.nn, self.np = (_rows(sp_in, i) for i in range(4))
        self.nlog = _rows(g("log_sparsity_out"), 0)
        nwork = int(g("work_size")())
        self._work = np.zeros((nwork + 7) // 8 + 1, dtype=np.float64)
        self._n_logged, self._k_end, self._why = C.c_long(0), C.c_long(0), C.c_int(0)
        self._log = np.zeros((0, self.nlog))
        self.x_final = np.zeros(self.nx)

    def log_capacity(self, n_steps: int, decim: int) -> int:
        """Rows the log buffer needs for ``n_steps`` and ``decim``."""
        return int(self._cap(n_steps, decim))

    def run(self, x0, p, r, noise, h: float, n_steps: int, decim: int) -> dict:
        """Run the simulation in C.

        Parameters
        ----------
        x0 : (nx,) initial closed-loop state
        p : (np,) run parameters
        r : (2 n_steps + 1, nr) exogenous signals at the stage times
        noise : (n_steps + 1, nn) per-step samples
        h : step (s); n_steps : steps; decim : log every ``decim`` steps

        Returns
        -------
        dict
            ``log`` (view of the reused log buffer, ``n_logged`` valid rows), ``n_logged``,
            ``k_end`` (last step reached), ``why`` (0 completed, 1 envelope, 2 non-finite),
            ``x_final``.
        """
        x0 = _f64(x0, self.nx, "x0")
        p = _f64(p, self.np, "p")
        r = _f64(r, (2 * n_steps + 1) * self.nr, "r (stage samples)")
        noise = _f64(noise, (n_steps + 1) * self.nn, "noise") if self.nn else np.zeros(1)
        cap = self.log_capacity(n_steps, decim)
        if self._log.shape[0] < cap:
            self._log = np.zeros((cap, self.nlog))
        rc = self._run(_ptr(x0), _ptr(p), _ptr(r), _ptr(noise), float(h), int(n_steps),
                       int(decim), _ptr(self.x_final), _ptr(self._log),
                       C.byref(self._n_logged), C.byref(self._k_end), C.byref(self._why),
                       self._work.ctypes.data)
        _check(rc, f"{self.prefix}_run")
        return {"log": self._log, "n_logged": int(self._n_logged.value),
                "k_end": int(self._k_end.value), "why": int(self._why.value),
                "x_final": self.x_final}
