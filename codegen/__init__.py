"""vfa.codegen - generated C (CasADi CodeGenerator) for the controllers and the closed loop.

Public API
----------
- :func:`run_compiled` - the compiled backend of ``vfa sim --backend compiled`` (same
  :class:`vfa.sim.simulate.SimResult` as the Python simulator);
- :class:`CompiledController` - one compiled controller instance, ``u = step(y, z_cmd,
  sched)``, for use in other simulators;
- :func:`prepare_library` - build (or reuse, content-hash cached) the library of a run-time
  controller for a scenario's plant structure.

See ``codegen/README.md`` for the C API and how to embed the generated controller.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["run_compiled", "prepare_library", "CompiledController", "CompiledClosedLoop"]


def __getattr__(name: str):
    """Lazy imports (keep ``import vfa.codegen`` cheap and free of import cycles)."""
    if name in ("run_compiled", "prepare_library"):
        from . import run

        return getattr(run, name)
    if name in ("CompiledController", "CompiledClosedLoop"):
        from . import wrapper

        return getattr(wrapper, name)
    raise AttributeError(f"module 'vfa.codegen' has no attribute {name!r}")
