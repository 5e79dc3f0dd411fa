"""Fixtures of the codegen tests: the fig6-1b laws of every kind (product: one CasADi
definition, ``vfa.controller.runtime``), their NumPy oracles (``tests/oracles``, same designs
and options), their closed loops (``vfa.sim.loop.closed_loop``) and the compiled libraries of those
loops, built once per session into the project's ``build/codegen`` (content-hash cached, so a
second session reuses them)."""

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


def early_commands(sc, first: float = 5.0):
    """``sc`` with every command step moved earlier by the same amount, so that the first one
    is at ``first`` seconds (the shipped profile's first change is at 230 s: a 60 s window
    would see the loop at rest, where every signal is round-off)."""
    import dataclasses

    t0 = min(t for _, ch in sc.commands.channels for t, _ in ch.steps)
    chans = tuple((name, dataclasses.replace(ch, steps=tuple((t - t0 + first, v)
                                                              for t, v in ch.steps)))
                  for name, ch in sc.commands.channels)
    return sc.replace(commands=dataclasses.replace(sc.commands, channels=chans))


@pytest.fixture(scope="session")
def fig6():
    """Scenario fig6-1b (commands from 5 s on: :func:`early_commands`) and its plant."""
    from vfa.sim.loop.plant import build_plant
    from vfa.sim.scenarios.scenario import load_scenario

    sc = early_commands(load_scenario("fig6-1b"))
    return sc, build_plant(sc)


@pytest.fixture(scope="session")
def vfa_rd4():
    """Scenario vfa-rd4 (third-order actuators; commands from 5 s on: :func:`early_commands`)
    and its plant."""
    from vfa.sim.loop.plant import build_plant
    from vfa.sim.scenarios.scenario import load_scenario

    sc = early_commands(load_scenario("vfa-rd4"))
    return sc, build_plant(sc)


@pytest.fixture(scope="session")
def designs(fig6):
    """The design record every kind uses on fig6-1b (``vfa.sim.loop.controllers.build_design``)."""
    from vfa.sim.loop.controllers import build_design

    sc, _ = fig6
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {k: build_design(sc, k) for k in KINDS}


@pytest.fixture(scope="session")
def controllers(fig6, designs):
    """The scenario's law of every kind (``vfa.controller.runtime.Law``)."""
    from vfa.sim.loop.controllers import build_controller

    sc, _ = fig6
    return {k: build_controller(sc, k, design=designs[k]) for k in KINDS}


@pytest.fixture(scope="session")
def oracle_laws(fig6, designs):
    """The NumPy oracle of every law: same design, same options (``law_options``)."""
    from oracles.factory import make_oracle
    from vfa.sim.loop.controllers import law_options

    sc, _ = fig6
    return {k: make_oracle(k, designs[k], **law_options(sc, k)) for k in KINDS}


@pytest.fixture(scope="session")
def loops(fig6, controllers):
    """The closed loop (plant + law, CasADi Functions) of every kind."""
    from vfa.sim.loop.closed_loop import closed_loop

    _, plant = fig6
    return {k: closed_loop(plant.model, law) for k, law in controllers.items()}


@pytest.fixture(scope="session")
def libraries(loops, build_dir):
    """Compiled library (controller unit + closed-loop unit) of every kind for fig6-1b."""
    from vfa.sim.loop.compiled import loop_library

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {k: loop_library(cl, build_dir) for k, cl in loops.items()}

