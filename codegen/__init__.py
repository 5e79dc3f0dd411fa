"""vfa.codegen - generated C (CasADi CodeGenerator) for control laws and closed loops.

Public API
----------
- :func:`~.build.build_library` - generate, compile and check (content-hash cached) the C
  library of a :class:`vfa.controller.runtime.Law`, optionally with a closed loop's
  Functions around it (:class:`~.generate.LoopFunctions`, built by ``vfa.sim``);
- :class:`~.wrapper.CompiledController` - one compiled controller instance, ``u = step(y,
  z_cmd, sched)``, for use in other simulators; :class:`~.wrapper.CompiledClosedLoop` - a
  whole closed-loop run in C.

This package compiles Functions; it knows no plant, scenario or simulator. See
``codegen/README.md`` for the C API and how to embed a generated controller.
"""

from __future__ import annotations

from .build import BuiltLibrary, build_library
from .generate import LoopFunctions
from .wrapper import CompiledClosedLoop, CompiledController, CompiledError

__all__ = ["BuiltLibrary", "CompiledClosedLoop", "CompiledController", "CompiledError",
           "LoopFunctions", "build_library"]
