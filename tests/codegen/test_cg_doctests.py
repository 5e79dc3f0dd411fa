"""Run the examples in the docstrings of the codegen modules, and of the modules that took over
the roles of the removed ``vfa.codegen`` modules in the issue-12 refactor (``interp`` ->
``controller.runtime.schedule``, ``layout`` -> ``model.layout``, ``symbolic_controllers`` ->
``controller.runtime.law`` / ``factory``, ``symbolic_plant`` -> ``sim.plant``, ``closed_loop``
-> ``sim.closed_loop``, ``run`` -> ``sim.simulate`` / ``sim.compiled`` / ``sim.run_inputs``,
``cli`` -> ``sim.commands``, the demo data -> ``sim.c_demo``)."""

import doctest
import importlib
import pkgutil
import warnings

import pytest

#: Every module of the package (found, not listed: a new module is tested automatically).
CODEGEN = sorted(m.name for m in pkgutil.iter_modules(
    importlib.import_module("vfa.codegen").__path__))
#: Modules whose examples must run (the others' examples need a build: ``+SKIP``).
RUNNABLE = {"c_templates", "cache", "generate", "held_step", "cross", "precision",
            "fmi_c", "fmi_xml"}
#: Successors of the removed codegen modules -> whether their examples must run.
SUCCESSORS = {"vfa.controller.runtime.schedule": True, "vfa.model.layout": True,
              "vfa.controller.runtime.law": True, "vfa.controller.runtime.factory": True,
              "vfa.sim.loop.plant": True, "vfa.sim.loop.closed_loop": False,
              "vfa.sim.loop.simulate": True,
              "vfa.sim.loop.compiled": False, "vfa.sim.loop.run_inputs": False,
              "vfa.sim.commands": True, "vfa.sim.embedded.c_demo": False}


def _run(name: str) -> doctest.TestResults:
    mod = importlib.import_module(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return doctest.testmod(mod, optionflags=doctest.ELLIPSIS)


def test_cg_module_list_is_current():
    """The removed modules are gone, the expected ones are there."""
    assert RUNNABLE <= set(CODEGEN)
    assert not {"run", "symbolic_controllers", "symbolic_plant", "closed_loop", "interp",
                "layout", "bench", "cli"} & set(CODEGEN)


@pytest.mark.parametrize("name", CODEGEN)
def test_cg_docstring_examples(name):
    result = _run(f"vfa.codegen.{name}")
    assert result.failed == 0
    if name in RUNNABLE:
        assert result.attempted > 0


@pytest.mark.parametrize("name", sorted(SUCCESSORS))
def test_cg_successor_docstring_examples(name):
    result = _run(name)
    assert result.failed == 0
    if SUCCESSORS[name]:
        assert result.attempted > 0
