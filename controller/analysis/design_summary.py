"""The one-screen summary ``vfa design`` prints: certificates, epsilon, margins, observer speed.

Lines (each a fact about the record just written):

* ``certified`` - every SPR/KYP certificate the record carries (rd1: ``spr_L`` with ``L``
  (4.20), ``spr`` with ``L_rho`` (4.28), ``spr_uncertain`` with ``A + B Lambda* Theta*^T``;
  rd2/rd3/rd/obltr: ``spr``), with the failed condition when one does not hold;
* ``eps`` - the epsilon of (4.21)/(5.15) used, how it was chosen and the thesis bound;
* ``margins`` - return-difference margins (Lavretsky-Wise) of the baseline loop broken at
  the plant input (C.48), and of the LQR loop (C.47);
* ``fastest observer pole`` - the eigenvalue of ``A - L C`` of largest modulus and the RK4
  step it allows (``|lambda| dt <= 2.785``, real axis).

Examples
--------
>>> from vfa.controller.plants.thesis_plants import thesis_plant_4_44
>>> from vfa.controller.design.designs import design_rd1
>>> d = design_rd1(thesis_plant_4_44(), Q=[1, 1, .01, .01, .01], R=10, eps=10, shift=0.2,
...                pshift=0.0, QI=80, rho=5)
>>> print("\\n".join(design_summary(d)[:2]))  # doctest: +NORMALIZE_WHITESPACE
rd1 design: certified (spr_L: certified, spr: certified, spr_uncertain: certified)
  eps = 10 (given; bound (4.22) 17.88)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from vfa.controller.analysis.design_analysis import observer_gain, record_kind
from vfa.controller.analysis.loop_gain import lqr_loop, observer_loop
from vfa.controller.analysis.margins import LoopMargins, input_loop_margins

__all__ = ["design_summary", "RK4_REAL_LIMIT"]

#: RK4 is stable on the negative real axis for ``|lambda| dt <= 2.785``.
RK4_REAL_LIMIT = 2.785


def _certificates(record: Any) -> list[tuple[str, Any]]:
    return [(k, getattr(record, k)) for k in ("spr_L", "spr", "spr_uncertain")
            if getattr(record, k, None) is not None]


def _certified_line(record: Any) -> str:
    certs = _certificates(record)
    if not certs:
        return f"{record_kind(record)} design: no SPR certificate (state feedback only)"
    ok = all(c.certified for _, c in certs)
    parts = ", ".join(f"{k}: certified" if c.certified else f"{k}: NOT certified ({c.reason})"
                      for k, c in certs)
    return f"{record_kind(record)} design: {'certified' if ok else 'NOT certified'} ({parts})"


def _eps_line(record: Any) -> str | None:
    if getattr(record, "eps_rule", None) is not None:  # RdDesign
        bound = record.eps_bound
        shown = "none usable" if not np.isfinite(bound) or bound > 1e12 else f"{bound:.4g}"
        return (f"  eps = {record.eps:.4g} ({record.eps_rule}; a certificate exists for eps > "
                f"{record.eps_min_certified:.4g} (bounded-real test); thesis bound {shown})")
    params, bounds = getattr(record, "params", {}) or {}, getattr(record, "bounds", {}) or {}
    if "eps" in params:
        bar = bounds.get("eps_bar")
        tail = f"; bound (4.22) {bar:.4g}" if bar is not None else ""
        return f"  eps = {params['eps']:.4g} ({params.get('eps_rule', 'given')}{tail})"
    if "v" in params:
        return f"  v = {params['v']:.4g} (OBLTR (4.37))"
    return None


def _margin_text(mg: LoopMargins) -> str:
    lo, hi = mg.gm_db
    return f"GM [{lo:.1f}, {hi:.1f}] dB, PM {mg.pm_deg:.1f} deg"


def design_summary(record: Any) -> list[str]:
    """The summary lines of ``record`` (module docstring)."""
    P = record.plant
    lines = [_certified_line(record)]
    eps = _eps_line(record)
    if eps:
        lines.append(eps)
    lqr = input_loop_margins(lqr_loop(P.A, P.B, record.K))
    og = observer_gain(record)
    if og is not None:
        base = input_loop_margins(observer_loop(P.A, P.B, P.C, record.K, og[0]))
        lines.append(f"  margins at the plant input (baseline, {og[1]}): {_margin_text(base)}"
                     f"; LQR: {_margin_text(lqr)}")
        eig = np.linalg.eigvals(P.A - og[0] @ P.C)
        fast = eig[int(np.argmax(np.abs(eig)))]
        im = f"{fast.imag:+.3g}j" if abs(fast.imag) > 0 else ""
        lines.append(f"  fastest observer pole {fast.real:.4g}{im} rad/s "
                     f"(A - {og[1]} C; RK4 needs dt <= {RK4_REAL_LIMIT / abs(fast):.2g} s)")
    else:
        lines.append(f"  margins at the plant input (LQR): {_margin_text(lqr)}")
    return lines
