"""Fixtures of the codegen tests: controllers of the thesis scenarios and their compiled
libraries, built once per session into the project's ``build/codegen`` (content-hash cached,
so a second session reuses them)."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BUILD = REPO / "build" / "codegen"
KINDS = ("baseline", "rd1", "rd2", "rd3")


@pytest.fixture(scope="session")
def build_dir() -> Path:
    """The project's codegen build directory (shared with ``make codegen``)."""
    BUILD.mkdir(parents=True, exist_ok=True)
    return BUILD


@pytest.fixture(scope="session")
def fig6():
    """Scenario fig6-1b and its simulator plant."""
    from vfa.sim.plant import build_plant
    from vfa.sim.scenario import load_scenario

    sc = load_scenario("fig6-1b")
    return sc, build_plant(sc)


@pytest.fixture(scope="session")
def controllers(fig6):
    """The scenario's Python reference controller of every kind."""
    from vfa.sim.controllers import build_controller

    sc, _ = fig6
    return {k: build_controller(sc, k) for k in KINDS}


@pytest.fixture(scope="session")
def libraries(fig6, controllers, build_dir):
    """Compiled library (controller + closed loop) of every kind for fig6-1b."""
    from vfa.codegen.run import prepare_library

    sc, _ = fig6
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {k: prepare_library(sc, c, build_dir) for k, c in controllers.items()}
