"""Run the examples in the codegen modules' docstrings."""

import doctest
import importlib
import warnings

import pytest

MODULES = ["interp", "layout", "c_templates", "generate", "cache", "symbolic_controllers",
           "cli"]


@pytest.mark.parametrize("name", MODULES)
def test_cg_docstring_examples(name):
    mod = importlib.import_module(f"vfa.codegen.{name}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
    assert result.attempted > 0
