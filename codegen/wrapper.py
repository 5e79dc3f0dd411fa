"""ctypes wrappers of the generated libraries, with preallocated numpy buffers.

* :class:`CompiledController` - one controller instance (its own ``xc`` and work struct):
  ``u = ctrl.step(y, z_cmd, sched)`` applies the control at the start of the step and
  advances the controller state by one step of length ``h`` (:mod:`vfa.codegen.held_step`),
  for use in other simulators; ``rhs`` gives the law's continuous-time right-hand side.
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
import threading
from pathlib import Path

import numpy as np

from .c_templates import ERROR_CODES

_DBL_P = C.POINTER(C.c_double)
_FLT_P = C.POINTER(C.c_float)
_MESSAGES = {v: k for k, v in ERROR_CODES.items()}
_LIBS: dict[str, C.CDLL] = {}
_LIBS_LOCK = threading.Lock()


class CompiledError(RuntimeError):
    """A generated C function returned a non-zero status."""


def load_library(path: str | Path) -> C.CDLL:
    """Load (once per process) a generated shared library."""
    key = str(Path(path).resolve())
    with _LIBS_LOCK:
        if key not in _LIBS:
            if not Path(key).is_file():
                raise CompiledError(f"compiled library {key} does not exist; run 'vfa codegen'"
                                    " first")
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


def _real_f64(a, n: int, what: str) -> np.ndarray:
    """``a`` as a C-contiguous float64 vector of ``n`` entries (copied only when ``a`` is a
    Python sequence or scalar); refuses what would silently change meaning in C.

    Raises
    ------
    TypeError
        Complex, boolean, object or non-numeric data, or an ndarray of another dtype.
    ValueError
        Wrong number of entries, or an ndarray that is not C-contiguous.
    """
    if isinstance(a, np.ndarray):
        if a.dtype != np.float64:
            kind = "complex" if np.iscomplexobj(a) else str(a.dtype)
            raise TypeError(f"{what} must be a float64 array, got dtype {kind}"
                            + (" (the imaginary part would be lost)" if kind == "complex"
                               else "; convert it with np.asarray(..., dtype=float)"))
        if not a.flags.c_contiguous:
            raise ValueError(f"{what} must be C-contiguous (strides {a.strides}); pass "
                             f"np.ascontiguousarray({what})")
        arr = a.reshape(-1)
    else:
        try:
            raw = np.asarray(a)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"{what} must be real numbers: {exc}") from None
        if raw.dtype.kind not in "iuf":
            kind = "complex" if raw.dtype.kind == "c" else str(raw.dtype)
            raise TypeError(f"{what} must be real numbers, got {kind} values")
        arr = np.ascontiguousarray(raw, dtype=np.float64).reshape(-1)
    if arr.size != n:
        raise ValueError(f"{what} must have {n} entries, got {arr.size}")
    return arr


def _out_buffer(a, n: int, what: str) -> np.ndarray:
    """Check that ``a`` is a writable, C-contiguous float64 ndarray of exactly ``n``
    entries (memory the C code will write into)."""
    if not isinstance(a, np.ndarray):
        raise TypeError(f"{what} must be a numpy float64 array, got {type(a).__name__}")
    arr = _real_f64(a, n, what)
    if not arr.flags.writeable:
        raise ValueError(f"{what} is read-only")
    return arr


def _count(v, what: str, lo: int) -> int:
    """An integer argument ``>= lo`` (refuses floats with a fraction, bools, overflow)."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise TypeError(f"{what} must be an integer, got {type(v).__name__} {v!r}")
    v = int(v)
    if not lo <= v < 2**62:
        raise ValueError(f"{what} must be in [{lo}, 2^62), got {v}")
    return v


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
    precision : {"double", "single"}
        ``casadi_real`` of the library (single: the buffers handed to C are float32; inputs
        are rounded to float32 on the way in, ``u`` and ``xc`` read back as float32).
    """

    def __init__(self, library: str | Path, prefix: str, h: float,
                 precision: str = "double"):
        if precision not in ("double", "single"):
            raise ValueError(f"unknown precision {precision!r}; choose 'double' or 'single'")
        lib = load_library(library)
        self.prefix = prefix
        self.precision = precision
        self.h = float(h)
        if not (np.isfinite(self.h) and self.h > 0):
            raise ValueError(f"step h must be finite and > 0, got {h}")
        single = precision == "single"
        self._dtype = np.float32 if single else np.float64
        real_p, real = (_FLT_P, C.c_float) if single else (_DBL_P, C.c_double)
        self._real = real
        g = lambda name: getattr(lib, f"{prefix}_{name}")  # noqa: E731
        g("work_size").restype = C.c_ulong
        self._init = g("init")
        self._init.argtypes = [real_p]
        self._rhs = g("ctrl_rhs")
        self._rhs.argtypes = [real_p] * 6 + [C.c_void_p]
        self._step = g("ctrl_step")
        self._step.argtypes = [real_p] * 4 + [real, real_p, C.c_void_p]
        sizes = {key: _rows(g("rhs_sparsity_in"), i)
                 for i, key in enumerate(("xc_law", "y", "zcmd", "sched"))}
        sizes["xc"] = _rows(g("step_sparsity_in"), 0)  # the unit's state (held_step)
        sizes["u"] = _rows(g("rhs_sparsity_out"), 1)
        self.sizes = sizes
        self._nwork = (int(g("work_size")()) + 7) // 8 + 1
        self._work = np.zeros(self._nwork, dtype=np.float64)
        self._xc = np.zeros(sizes["xc"], dtype=self._dtype)
        self._u = np.zeros(sizes["u"], dtype=self._dtype)
        self._xc_dot = np.zeros(sizes["xc_law"], dtype=self._dtype)
        self._y = np.zeros(sizes["y"], dtype=self._dtype)
        self._z = np.zeros(sizes["zcmd"], dtype=self._dtype)
        self._s = np.zeros(sizes["sched"], dtype=self._dtype)
        self.reset()

    @property
    def xc(self) -> np.ndarray:
        """The unit's state (this instance's buffer; may be modified in place): the law's
        ``sizes["xc_law"]`` states, then, for a law with tuner groups, the first-order hold's
        ``y_{k-1}`` and flag (:func:`vfa.codegen.held_step.unit_state`).

        Assigning copies the values into the buffer after checking them (length
        ``sizes["xc"]``, real float64 data, contiguous): the C code only ever sees this
        instance's memory.
        """
        return self._xc

    @xc.setter
    def xc(self, value) -> None:
        if isinstance(value, np.ndarray) and value is self._xc:
            return
        self._xc[:] = _real_f64(np.asarray(value, dtype=float) if self.precision == "single"
                                else value, self._xc.size, "xc")

    @property
    def u(self) -> np.ndarray:
        """Control of the last :meth:`step` / :meth:`rhs` call (read-only view)."""
        v = self._u.view()
        v.flags.writeable = False
        return v

    def _buffers(self) -> None:
        """Re-check the buffers handed to C (sizes fixed at construction)."""
        if self.precision == "double":
            _out_buffer(self._xc, self.sizes["xc"], "xc")
            _out_buffer(self._u, self.sizes["u"], "u")
            _out_buffer(self._xc_dot, self.sizes["xc_law"], "xc_dot")
        else:
            for a, n, what in ((self._xc, self.sizes["xc"], "xc"), (self._u, self.sizes["u"],
                               "u"), (self._xc_dot, self.sizes["xc_law"], "xc_dot")):
                if a.dtype != np.float32 or a.size != n or not a.flags.c_contiguous:
                    raise ValueError(f"{what} buffer must be {n} contiguous float32 values")
        _out_buffer(self._work, self._nwork, "work")

    def reset(self, xc0: np.ndarray | None = None) -> None:
        """Set the controller state to its initial value (or to ``xc0``)."""
        if xc0 is None:
            self._buffers()
            _check(self._init(self._p(self._xc)), f"{self.prefix}_init")
        else:
            self.xc = xc0

    def _load(self, y, z_cmd, sched) -> None:
        self._y[:] = _real_f64(y, self._y.size, "y")
        self._z[:] = _real_f64(z_cmd, self._z.size, "z_cmd")
        self._s[:] = _real_f64(sched, self._s.size, "sched")
        self._buffers()

    def step(self, y, z_cmd, sched) -> np.ndarray:
        """Return ``u`` at the current state and advance ``xc`` by one step.

        The returned array is a read-only view of an internal buffer, overwritten by the
        next call.
        """
        self._load(y, z_cmd, sched)
        rc = self._step(self._p(self._xc), self._p(self._y), self._p(self._z),
                        self._p(self._s), self.h, self._p(self._u), self._work.ctypes.data)
        _check(rc, f"{self.prefix}_ctrl_step")
        return self.u

    def bound_step(self):
        """``(y, z_cmd, sched, step)``: this instance's input buffers (fill them in place) and
        a ``step()`` that advances the state with them and returns the status, pointers
        computed once (a loop that calls the controller every few microseconds; the buffers
        are the instance's own, fixed in size, checked here)."""
        self._buffers()
        ptrs = [self._p(a) for a in (self._xc, self._y, self._z, self._s)]
        u, work, h, fn = self._p(self._u), self._work.ctypes.data, self._real(self.h), self._step

        def step() -> int:
            return fn(ptrs[0], ptrs[1], ptrs[2], ptrs[3], h, u, work)

        return self._y, self._z, self._s, step

    def rhs(self, xc, y, z_cmd, sched) -> tuple[np.ndarray, np.ndarray]:
        """Continuous right-hand side ``(xc_dot, u)`` of the law at an arbitrary law state
        ``xc`` (``sizes["xc_law"]`` entries; copies)."""
        self._load(y, z_cmd, sched)
        xc_arr = _real_f64(xc, self._xc_dot.size, "xc").astype(self._dtype, copy=False)
        rc = self._rhs(self._p(xc_arr), self._p(self._y), self._p(self._z), self._p(self._s),
                       self._p(self._xc_dot), self._p(self._u), self._work.ctypes.data)
        _check(rc, f"{self.prefix}_ctrl_rhs")
        return self._xc_dot.astype(float), self._u.astype(float)

    def _p(self, a: np.ndarray):
        return a.ctypes.data_as(_FLT_P if self.precision == "single" else _DBL_P)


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
        self._nwork = (int(g("work_size")()) + 7) // 8 + 1
        self._work = np.zeros(self._nwork, dtype=np.float64)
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
        n_steps, decim = _count(n_steps, "n_steps", 0), _count(decim, "decim", 1)
        h = float(h)  # a non-finite or non-positive h is refused by the C driver
        x0 = _real_f64(x0, self.nx, "x0")
        p = _real_f64(p, self.np, "p")
        r = _real_f64(r, (2 * n_steps + 1) * self.nr, "r (stage samples)")
        noise = _real_f64(noise, (n_steps + 1) * self.nn, "noise") if self.nn else np.zeros(1)
        cap = self.log_capacity(n_steps, decim)
        if self._log.shape[0] < cap:
            self._log = np.zeros((cap, self.nlog))
        log = _out_buffer(self._log[:cap], cap * self.nlog, "log")
        _out_buffer(self.x_final, self.nx, "x_final")
        _out_buffer(self._work, self._nwork, "work")
        rc = self._run(_ptr(x0), _ptr(p), _ptr(r), _ptr(noise), h, n_steps,
                       decim, _ptr(self.x_final), _ptr(log),
                       C.byref(self._n_logged), C.byref(self._k_end), C.byref(self._why),
                       self._work.ctypes.data)
        _check(rc, f"{self.prefix}_run")
        return {"log": self._log, "n_logged": int(self._n_logged.value),
                "k_end": int(self._k_end.value), "why": int(self._why.value),
                "x_final": self.x_final}
