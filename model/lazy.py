"""A computed-once attribute that holds no lock: the product's one cached property.

``functools.cached_property`` on Python 3.11 serialises every computation of a property
through one re-entrant lock per property, shared by *all* instances of the class. A property
whose computation builds CasADi expressions must also take :data:`vfa.model.sxlock.SX_LOCK`,
so two threads building two closed loops take the two locks in opposite orders (one holds the
property's lock and waits for the SX lock, the other holds the SX lock and asks for the
property of another loop) and deadlock. :class:`lazy_property` takes no lock of its own:
:data:`~vfa.model.sxlock.SX_LOCK` is the only lock on these paths, so there is one lock order.

Two threads that read an uncomputed property at the same time may both compute it (the
values are equal: every property of the product is a pure function of its frozen instance);
the first stored value wins and both threads return that same object.

Examples
--------
>>> class Box:
...     def __init__(self, x):
...         self.x = x
...     @lazy_property
...     def square(self):
...         return self.x * self.x
>>> b = Box(3)
>>> b.square, "square" in b.__dict__
(9, True)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

__all__ = ["lazy_property"]

T = TypeVar("T")


class lazy_property(Generic[T]):  # noqa: N801 - reads like the decorator it replaces
    """Compute ``func(instance)`` on first access and store it in the instance's ``__dict__``
    (works on frozen dataclasses, like ``functools.cached_property``), without a lock.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class P:
    ...     n: int
    ...     @lazy_property
    ...     def twice(self) -> int:
    ...         return 2 * self.n
    >>> P(4).twice
    8
    """

    def __init__(self, func: Callable[[Any], T]) -> None:
        self.func = func
        self.attrname: str | None = None
        self.__doc__ = func.__doc__
        self.__module__ = func.__module__

    def __set_name__(self, owner: type, name: str) -> None:
        if self.attrname is not None and self.attrname != name:
            raise TypeError(f"lazy_property assigned to two names ({self.attrname!r} and "
                            f"{name!r})")
        self.attrname = name

    def __get__(self, instance: Any, owner: type | None = None) -> Any:
        if instance is None:
            return self
        if self.attrname is None:
            raise TypeError("lazy_property used without __set_name__")
        store = instance.__dict__
        try:
            return store[self.attrname]
        except KeyError:
            pass
        return store.setdefault(self.attrname, self.func(instance))
