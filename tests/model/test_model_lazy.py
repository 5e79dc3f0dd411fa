"""One lock order: cached properties take no lock, SX_LOCK is the only lock on build paths.

The deadlock these tests pin: thread A computes a cached property whose body takes
:data:`SX_LOCK` (the closed loop's ``digests``); thread B holds :data:`SX_LOCK` (inside
``closed_loop``) and reads the same property of *another* instance. With Python 3.11's
``functools.cached_property`` (one lock per property, shared by every instance) A holds the
property lock and waits for SX_LOCK, B holds SX_LOCK and waits for the property lock.
"""

from __future__ import annotations

import ast
import functools
import sys
import threading
import time
from pathlib import Path

import pytest
from vfa.model.lazy import lazy_property
from vfa.model.sxlock import SX_LOCK, sx_locked

ROOT = Path(__file__).resolve().parents[2]
PRODUCT = ("model", "controller", "codegen", "sim")


def _two_threads_finish(prop_factory) -> bool:
    """Run the interleaving of the module docstring; True when both threads finish.

    A lock of its own stands for SX_LOCK: the control case leaves two threads deadlocked
    for the life of the process, which must not hold the product's lock.
    """
    build_lock = threading.RLock()

    class Loop:
        def __init__(self, x: int) -> None:
            self.x = x

        @prop_factory
        def digest(self) -> int:
            with build_lock:  # like @sx_locked
                return self.x * 7

    a, b = Loop(1), Loop(2)
    b_holds_sx = threading.Event()
    results: dict[str, int] = {}

    def thread_b() -> None:
        with build_lock:  # like closed_loop(): builds, then reads another loop's property
            b_holds_sx.set()
            time.sleep(0.3)  # thread A is now inside a.digest, waiting for SX_LOCK
            results["b"] = b.digest

    def thread_a() -> None:
        b_holds_sx.wait(5.0)
        results["a"] = a.digest

    threads = [threading.Thread(target=f, daemon=True) for f in (thread_b, thread_a)]
    for t in threads:
        t.start()
    deadline = time.monotonic() + 5.0  # the interleaving itself takes 0.3 s
    for t in threads:
        t.join(max(0.0, deadline - time.monotonic()))
    return results == {"a": 7, "b": 14}


def test_lazy_property_cannot_deadlock_with_the_sx_lock():
    assert _two_threads_finish(lazy_property)


def test_the_product_sx_lock_is_free_after_the_lock_tests():
    """SX_LOCK itself is re-entrant and not held by any leftover thread."""
    assert SX_LOCK.acquire(timeout=5.0)
    SX_LOCK.release()

    @sx_locked
    def build() -> int:
        with SX_LOCK:
            return 1

    assert build() == 1


@pytest.mark.skipif(sys.version_info >= (3, 12), reason="cached_property has no lock on 3.12+")
def test_the_interleaving_deadlocks_functools_cached_property_on_311():
    """The control: the same interleaving with functools.cached_property never finishes (so
    the test above can fail)."""
    assert not _two_threads_finish(functools.cached_property)


def test_lazy_property_computes_once_per_instance_and_keeps_the_first_value():
    calls = []

    class C:
        @lazy_property
        def v(self) -> list:
            calls.append(1)
            return [len(calls)]

    c = C()
    first = c.v
    assert c.v is first and calls == [1]
    assert C().v == [2] and isinstance(C.__dict__["v"], lazy_property)


def test_no_module_of_the_product_uses_functools_cached_property():
    """Every cached property of the product is a lazy_property (one lock order)."""
    offenders = []
    for pkg in PRODUCT:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            for node in ast.walk(tree):
                names = []
                if isinstance(node, ast.ImportFrom) and node.module == "functools":
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.Attribute) and node.attr == "cached_property":
                    names = ["cached_property"]
                if "cached_property" in names:
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []
