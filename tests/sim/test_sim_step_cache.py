"""The disk cache of the closed loop's step (``vfa.sim.loop.step_cache``): a cached step is the
built step (same serialized text, so the same numbers and the same compiled-library key),
an entry that does not verify is rebuilt, and the key follows every input it hashes. And
the in-process reuse of a closed loop for another law object with the same equations (a
campaign run) reuses the Functions' digests instead of serializing them again."""

from __future__ import annotations

import hashlib
import json
from collections import OrderedDict

import numpy as np
import pytest
from vfa.sim.loop import closed_loop as cl_mod
from vfa.sim.loop import step_cache
from vfa.sim.loop.closed_loop import closed_loop
from vfa.sim.loop.controllers import build_controller
from vfa.sim.loop.plant import build_plant
from vfa.sim.scenarios.scenario import load_scenario


@pytest.fixture(scope="module")
def rd3():
    sc = load_scenario("fig6-1b")
    return sc, build_plant(sc), build_controller(sc, "rd3")


@pytest.fixture
def counted_builds(monkeypatch):
    """Empty in-process cache; counts the step builds."""
    monkeypatch.setattr(cl_mod, "_CACHE", OrderedDict())
    built, real = [], cl_mod._step

    def step(*a):
        built.append(1)
        return real(*a)

    monkeypatch.setattr(cl_mod, "_step", step)
    return built


def _fresh(plant, law, cache_dir=None):
    cl_mod._CACHE.clear()
    return closed_loop(plant.model, law, cache_dir=cache_dir)


def test_cached_step_is_the_built_step(rd3, tmp_path, counted_builds):
    _, plant, law = rd3
    plain = _fresh(plant, law)
    first = _fresh(plant, law, tmp_path)
    assert len(counted_builds) == 2
    assert len(list((tmp_path / step_cache.SUBDIR).glob("*.json"))) == 1
    second = _fresh(plant, law, tmp_path)
    assert len(counted_builds) == 2, "the step was built again despite the cache entry"
    assert second.step.serialize() == first.step.serialize() == plain.step.serialize()
    assert second.digests == plain.digests  # the compiled library's key
    rng = np.random.default_rng(0)
    args = [rng.normal(size=plain.step.size1_in(i)) * 1e-2 for i in range(6)] + [0.005]
    for a, b in zip(plain.step(*args), second.step(*args), strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))


@pytest.mark.parametrize("damage", ["body", "digest", "truncate"])
def test_an_entry_that_does_not_verify_is_rebuilt(rd3, tmp_path, counted_builds, damage):
    _, plant, law = rd3
    good = _fresh(plant, law, tmp_path)
    (entry,) = (tmp_path / step_cache.SUBDIR).glob("*.json")
    text = entry.read_text()
    doc = json.loads(text)
    if damage == "body":  # still a valid serialization alphabet, no longer the hashed text
        doc["function"] = doc["function"].replace("a", "b", 1)
    elif damage == "digest":
        doc["meta"]["content_hash"] = "sha256:" + "0" * 64
    entry.write_text(text[: len(text) // 2] if damage == "truncate" else json.dumps(doc))
    again = _fresh(plant, law, tmp_path)
    assert len(counted_builds) == 2
    assert again.step.serialize() == good.step.serialize()
    assert step_cache.load(tmp_path, entry.stem) is not None  # rewritten


def test_key_follows_its_inputs(rd3, monkeypatch):
    sc, plant, law = rd3
    cl = closed_loop(plant.model, law)
    groups = [g.to_json() for g in law.exponential]
    lay = {"X": cl.state_layout.to_json(), "xc": law.layout.to_json()}
    key = step_cache.step_key(cl.rhs, law.sample, groups, lay)
    assert key == step_cache.step_key(cl.rhs, law.sample, groups, lay)
    other = closed_loop(plant.model, build_controller(sc, "rd3", sigma=0.01))
    assert step_cache.step_key(other.rhs, law.sample, groups, lay) != key
    assert step_cache.step_key(cl.rhs, None, groups, lay) != key
    assert step_cache.step_key(cl.rhs, law.sample, groups[:-1], lay) != key
    assert step_cache.step_key(cl.rhs, law.sample, groups, {**lay, "xc": []}) != key
    monkeypatch.setattr(step_cache, "source_hash", lambda pkgs: "sha256:edited")
    assert step_cache.step_key(cl.rhs, law.sample, groups, lay) != key


def test_sources_cover_the_step_builders(tmp_path, monkeypatch):
    """The modules that turn (rhs, law parts) into the step sit in the hashed packages
    (``source_hash`` reads each package's ``*.py``, sub-packages included), and editing a
    module of a sub-package changes the hash."""
    from vfa.codegen.cache import source_hash
    from vfa.model import integrate, layout, phi_functions

    for mod in (cl_mod, integrate, phi_functions, layout):
        assert any(mod.__name__.startswith(pkg + ".") for pkg in step_cache.SOURCE_PACKAGES)
    sub = tmp_path / "hashprobe" / "inner"
    sub.mkdir(parents=True)
    (sub.parent / "__init__.py").write_text("")
    (sub / "__init__.py").write_text("")
    (sub / "deep.py").write_text("x = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    before = source_hash(("hashprobe",))
    (sub / "deep.py").write_text("x = 2\n")
    assert source_hash(("hashprobe",)) != before


def test_reused_loop_reuses_the_digests(rd3, monkeypatch):
    sc, plant, _ = rd3
    monkeypatch.setattr(cl_mod, "_CACHE", OrderedDict())
    first = closed_loop(plant.model, build_controller(sc, "rd3"))
    law2 = build_controller(sc, "rd3")  # another object, the same equations
    second = closed_loop(plant.model, law2)
    third = closed_loop(plant.model, build_controller(sc, "rd3"))
    assert second.law is law2 and second.step is first.step
    assert second.digests is third.digests  # computed once
    assert second.digests == {k: hashlib.sha256(getattr(second, k).serialize().encode())
                              .hexdigest() for k in ("step", "rhs", "log", "env")}


def test_docstring_example():
    import doctest

    result = doctest.testmod(step_cache, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted > 0


def test_a_read_step_keeps_its_texts_digest_until_it_is_replaced(rd3, tmp_path):
    """A step read from the cache takes its library digest from the stored text (no 2.5 MB
    serialization at start-up): the digest its serialization has; a closed loop whose step
    is replaced serializes the new one."""
    import dataclasses

    _, plant, law = rd3
    _fresh(plant, law, tmp_path)
    cl = _fresh(plant, law, tmp_path)
    assert cl.step_text_digest is not None and cl.step_text_digest[0] is cl.step
    assert cl.digests["step"] == hashlib.sha256(cl.step.serialize().encode()).hexdigest()
    other = dataclasses.replace(cl, step=cl.rhs)
    assert other.digests["step"] == hashlib.sha256(cl.rhs.serialize().encode()).hexdigest()
