"""Option checking of the offline designs: no design silently ignores a parameter.

:data:`DESIGN_PARAMS` maps each registered design to the parameters it accepts (filled by
:mod:`vfa.controller.design.designs` when a design is registered); :func:`reject_unused` is the
check every design function runs first: it raises a
:class:`~vfa.controller.errors.DesignError` naming each refused parameter, the design(s)
that use it (or the closest accepted name) and what the design accepts. The design modules
(lqr, spr, obltr, rd2, rd3, rd_general) import this module; the registry imports them.

Examples
--------
>>> try:
...     reject_unused("demo", ["rhoo"], ("Q", "R", "rho"))
... except DesignError as exc:
...     print(exc)
design demo does not use parameter 'rhoo' (no design has it; did you mean 'rho'?); \
demo accepts: Q, R, rho
"""

from __future__ import annotations

import difflib
import inspect
import re
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from vfa.controller.errors import DesignError

__all__ = ["DESIGN_PARAMS", "signature_params", "merge_params", "unused_parameters_error",
           "reject_unused"]

#: name -> the parameters the design accepts (every other keyword is refused); ``None``
#: for a user design registered without a parameter list whose signature takes ``**kw``.
#: ``rd`` lists only ``r``: with ``r=N`` it accepts ``r`` and the parameters of ``rdN``
#: (:func:`vfa.controller.design.designs.accepted_params`). Filled by
#: :func:`vfa.controller.design.designs.register`.
DESIGN_PARAMS: dict[str, tuple[str, ...] | None] = {}


def signature_params(func: Callable[..., Any], exclude: Iterable[str] = ()) -> tuple[str, ...]:
    """The keyword parameters of a design function, in signature order (``plant``, ``*args``,
    ``**kwargs`` and ``exclude`` left out).

    Examples
    --------
    >>> def design_x(plant, Q=1.0, *, R=1.0, **unknown): ...
    >>> signature_params(design_x)
    ('Q', 'R')
    """
    skip = {"plant", *exclude}
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return tuple(p.name for p in inspect.signature(func).parameters.values()
                 if p.kind in kinds and p.name not in skip)


def merge_params(*groups: Iterable[str]) -> tuple[str, ...]:
    """The names of ``groups`` in order, each once.

    Examples
    --------
    >>> merge_params(("Q", "R"), ("R", "a"))
    ('Q', 'R', 'a')
    """
    out: list[str] = []
    for g in groups:
        out.extend(k for k in g if k not in out)
    return tuple(out)


def _rd_index(name: str) -> int | None:
    mt = re.fullmatch(r"rd(\d+)", name)
    return int(mt.group(1)) if mt else None


def _join_designs(names: Sequence[str]) -> str:
    """``rd2, rd3, rd4-rd9`` (runs of three or more consecutive ``rdN``, N >= 4, collapsed)."""
    out: list[str] = []
    run: list[str] = []

    def flush() -> None:
        out.extend([f"{run[0]}-{run[-1]}"] if len(run) >= 3 else run)
        run.clear()

    for n in names:
        k = _rd_index(n)
        if k is not None and k >= 4 and run and _rd_index(run[-1]) == k - 1:
            run.append(n)
            continue
        flush()
        (run if k is not None and k >= 4 else out).append(n)
    flush()
    return ", ".join(out)


def _owners(param: str, design: str) -> list[str]:
    return [n for n, ps in DESIGN_PARAMS.items() if n != design and ps and param in ps]


def _why(param: str, design: str, accepted: Sequence[str]) -> str:
    owners = _owners(param, design)
    if len(owners) == 1:
        art = "an" if owners[0][:1].lower() in "aefhilmnorsx" else "a"
        return f"it is {art} {owners[0]} parameter"
    if owners:
        return f"it is a parameter of {_join_designs(owners)}"
    lower = {a.lower(): a for a in accepted}
    close = difflib.get_close_matches(param.lower(), list(lower), n=1)
    return "no design has it" + (f"; did you mean {lower[close[0]]!r}?" if close else "")


def unused_parameters_error(design: str, unknown: Iterable[str],
                            accepted: Sequence[str] | None = None) -> DesignError:
    """The :class:`DesignError` for parameters ``unknown`` that design ``design`` does not
    use: names each parameter, who uses it (or the closest accepted name), and what
    ``design`` accepts (default :data:`DESIGN_PARAMS` ``[design]``).

    Examples
    --------
    >>> print(unused_parameters_error("rd1", ["rhoo"], ("Q", "R", "rho")))
    design rd1 does not use parameter 'rhoo' (no design has it; did you mean 'rho'?); \
rd1 accepts: Q, R, rho
    """
    acc = tuple((DESIGN_PARAMS.get(design) or ()) if accepted is None else accepted)
    items = [f"{k!r} ({_why(k, design, acc)})" for k in sorted(unknown)]
    noun = "parameter" if len(items) == 1 else "parameters"
    return DesignError(f"design {design} does not use {noun} {', '.join(items)}; "
                       f"{design} accepts: {', '.join(acc)}")


def reject_unused(design: str, unknown: Iterable[str],
                  accepted: Sequence[str] | None = None) -> None:
    """Raise :func:`unused_parameters_error` when ``unknown`` is not empty (the check every
    design function runs first, before any computation)."""
    unknown = list(unknown)
    if unknown:
        raise unused_parameters_error(design, unknown, accepted)
