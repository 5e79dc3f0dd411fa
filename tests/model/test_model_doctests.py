"""Run the examples in the model modules' docstrings."""

import doctest
import importlib

import pytest

MODULES = ["atmosphere", "parameters", "kinematics", "aerodynamics", "variants", "dynamics",
           "trim", "modes", "linearize", "grid", "provenance", "cli"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(f"vfa.model.{name}")
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
    assert result.attempted > 0
