"""The start-up caches of ``vfa sim --backend compiled`` (issue 30, section 3): the gain
schedule designed from the model (``vfa.sim.loop.schedule_cache``) and the validated
scenario file (``vfa.sim.scenarios.parse_cache``). A cached schedule is the designed one to
the last bit, a cached scenario the parsed one; every input the key hashes - the file text,
the design's inputs, the source code, the library versions - changes the key; an entry
that does not verify is recomputed, never used; and a run that finds both imports neither
scipy nor pydantic."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from vfa.codegen import cache as codegen_cache
from vfa.sim.loop import controllers as ctl
from vfa.sim.loop import schedule_cache
from vfa.sim.scenarios import parse_cache
from vfa.sim.scenarios import scenario as scenario_mod
from vfa.sim.scenarios.scenario import ScenarioError, load_scenario


@pytest.fixture
def fresh_schedules(monkeypatch):
    """No schedule kept in this process; counts the designs."""
    monkeypatch.setattr(ctl, "_SCHEDULES", {})
    designed, real = [], ctl.design_point

    def counted(*a, **k):
        designed.append(1)
        return real(*a, **k)

    monkeypatch.setattr(ctl, "design_point", counted)
    return designed


def _tables(sched):
    return {k: np.asarray(v) for k, v in sched.tables.items()}


def test_cached_schedule_is_the_designed_schedule(tmp_path, fresh_schedules):
    sc = load_scenario("fig6-1b")
    plain = ctl.schedule_from_model(sc, "rd3")
    n = len(fresh_schedules)
    ctl._SCHEDULES.clear()
    ctl.schedule_from_model(sc, "rd3", cache_dir=tmp_path)
    assert len(fresh_schedules) == 2 * n
    assert len(list((tmp_path / schedule_cache.SUBDIR).glob("*.json"))) == 1
    ctl._SCHEDULES.clear()
    second = ctl.schedule_from_model(sc, "rd3", cache_dir=tmp_path)
    assert len(fresh_schedules) == 2 * n, "designed again despite the cache entry"
    assert second.grid == plain.grid
    a, b = _tables(plain), _tables(second)
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k  # bitwise: JSON floats round-trip exactly
    ref, got = plain.reference, second.reference
    assert (got.n, got.m, got.p, got.d, got.n_p, tuple(got.coeffs)) == \
        (ref.n, ref.m, ref.p, ref.d, ref.n_p, tuple(ref.coeffs))


def test_schedule_key_follows_inputs_code_and_libraries(monkeypatch):
    base = {"variant": "thesis", "design": "rd3", "eta0_deg": [6.0, 8.0], "sensor": None,
            "params": {"rd3": {"margins": False}}}
    k0 = schedule_cache.key(base)
    assert schedule_cache.key(dict(base)) == k0
    for change in ({"variant": "x"}, {"design": "rd1"}, {"eta0_deg": [6.0, 8.5]},
                   {"sensor": {"order": 1, "tau": 0.02, "outputs": ["q"]}},
                   {"params": {"rd3": {"margins": True}}}):
        assert schedule_cache.key({**base, **change}) != k0, change
    monkeypatch.setattr(schedule_cache, "source_hash", lambda pkgs: "edited source")
    assert schedule_cache.key(base) != k0
    monkeypatch.undo()
    monkeypatch.setattr(schedule_cache, "installed_version", lambda lib: "9.9")
    assert schedule_cache.key(base) != k0


def test_an_edited_schedule_entry_is_designed_again(tmp_path, fresh_schedules):
    sc = load_scenario("fig6-1b")
    ctl.schedule_from_model(sc, "rd3", cache_dir=tmp_path)
    n = len(fresh_schedules)
    (entry,) = (tmp_path / schedule_cache.SUBDIR).glob("*.json")
    doc = json.loads(entry.read_text())
    doc["points"][0]["record"]["L"][0][0] += 1.0     # a gain changed after it was written
    entry.write_text(json.dumps(doc))
    ctl._SCHEDULES.clear()
    ctl.schedule_from_model(sc, "rd3", cache_dir=tmp_path)
    assert len(fresh_schedules) == 2 * n, "an entry that does not verify was used"


def test_source_hash_of_several_packages_follows_each(monkeypatch):
    both = codegen_cache.source_hash(("vfa.sim", "vfa.model"))
    assert codegen_cache.source_hash(("vfa.model", "vfa.sim")) == both  # a set of packages
    real = codegen_cache._package_hash
    monkeypatch.setattr(codegen_cache, "_package_hash",
                        lambda p: "x" if p == "vfa.model" else real(p))
    assert codegen_cache.source_hash(("vfa.sim", "vfa.model")) != both


def test_validated_document_round_trips_exactly(tmp_path, monkeypatch):
    parsed = load_scenario("fig6-1b")
    first = load_scenario("fig6-1b", cache_dir=tmp_path)
    assert len(list((tmp_path / parse_cache.SUBDIR).glob("*.json"))) == 1
    calls = []
    real = scenario_mod.validate_document
    monkeypatch.setattr(scenario_mod, "validate_document",
                        lambda *a: calls.append(1) or real(*a))
    second = load_scenario("fig6-1b", cache_dir=tmp_path)
    assert calls == [], "validated again despite the cache entry"
    assert second == first == parsed
    assert type(second.commands.channel("az").steps) is tuple


def test_a_changed_scenario_file_is_validated_again(tmp_path, monkeypatch):
    f = tmp_path / "s.toml"
    f.write_text('name = "s"\nt_final = 5.0\n[plant]\nkind = "nonlinear"\n'
                 '[commands.az]\nsteps = [[1.0, 1.0]]\n[commands.eta_deg]\ninitial = 10.0\n')
    cache = tmp_path / "cache"
    assert load_scenario(f, cache_dir=cache).t_final == 5.0
    f.write_text(f.read_text().replace("t_final = 5.0", "t_final = 7.0"))
    assert load_scenario(f, cache_dir=cache).t_final == 7.0
    assert len(list((cache / parse_cache.SUBDIR).glob("*.json"))) == 2
    text = f.read_text()
    k0 = parse_cache.key(text)
    for name, fake in (("source_hash", lambda pkgs: "edited source"),
                       ("installed_version", lambda lib: "0.0")):  # code, pydantic
        monkeypatch.setattr(parse_cache, name, fake)
        assert parse_cache.key(text) != k0, name
        monkeypatch.undo()
    assert parse_cache.key(text) == k0


def test_an_invalid_file_is_never_stored_and_keeps_its_message(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('name = "bad"\nt_final = "long"\n[plant]\nkind = "nonlinear"\n')
    cache = tmp_path / "cache"
    msgs = []
    for _ in range(2):
        with pytest.raises(ScenarioError) as exc:
            load_scenario(f, cache_dir=cache)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1] and "t_final" in msgs[0]
    assert not list(cache.glob("**/*.json"))


def test_an_edited_scenario_entry_is_validated_again(tmp_path):
    load_scenario("fig6-1b", cache_dir=tmp_path)
    (entry,) = (tmp_path / parse_cache.SUBDIR).glob("*.json")
    doc = json.loads(entry.read_text())
    doc["document"]["d"]["t_final"] = 1.0
    entry.write_text(json.dumps(doc))
    assert load_scenario("fig6-1b", cache_dir=tmp_path).t_final == \
        load_scenario("fig6-1b").t_final


def test_encoding_is_type_exact():
    doc = {"a": (1.0, (2, "x")), "b": [True, None, float("-inf")], "c": {"d": []}}
    back = parse_cache.decode(json.loads(json.dumps(parse_cache.encode(doc))))
    assert parse_cache._same(back, doc)
    assert not parse_cache._same({"a": [1.0]}, {"a": (1.0,)})
    assert not parse_cache._same({"a": 1}, {"a": 1.0})
    with pytest.raises(TypeError):
        parse_cache.encode({"a": np.float64(1.0)})


def test_sim_with_warm_caches_imports_neither_scipy_nor_pydantic(tmp_path):
    """The path of `vfa sim fig6-1b --controller rd3 --backend compiled` up to the closed
    loop (scenario, plant, law, step limit), run twice in fresh processes with one cache
    directory: the second finds the scenario and the schedule and loads none of scipy,
    pydantic, slycot, fmpy, numpy.ma or importlib.metadata (0.2-0.3 s, 0.15 s, 0.1 s,
    0.03 s and 0.02 s of CPU)."""
    code = (
        "import sys\n"
        "import vfa.sim.commands\n"
        "from vfa.sim.scenarios.scenario import load_scenario\n"
        "from vfa.sim.loop.controllers import build_controller\n"
        "from vfa.sim.loop.plant import build_plant\n"
        "from vfa.sim.loop.stepsize import closed_loop_step_limit\n"
        f"d = {str(tmp_path)!r}\n"
        "sc = load_scenario('fig6-1b', cache_dir=d).replace(t_final=1.0)\n"
        "plant = build_plant(sc)\n"
        "law = build_controller(sc, 'rd3', cache_dir=d)\n"
        "closed_loop_step_limit(sc, law, plant)\n"
        "print(sorted(m for m in ('scipy', 'pydantic', 'slycot', 'fmpy', 'numpy.ma', "
        "'importlib.metadata') if m in sys.modules))\n")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=300, check=True).stdout.split("\n")[-2] for _ in range(2)]
    assert "scipy" in runs[0]  # the first designs the schedule
    assert runs[1] == "[]", runs[1]
