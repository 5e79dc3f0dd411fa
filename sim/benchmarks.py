"""Simulator benchmark (``make bench`` via ``sim/bench.py``): wall time per simulated second.

For each controller kind, one short closed-loop run of a representative scenario with the
python backend (fig4-5b for baseline/rd1 on the linear plant, fig5-1b for rd2, fig6-1b for
rd1/rd3/baseline on the nonlinear plant); the figure is the wall time of the integration
loop divided by the simulated time. Speed is reported, never asserted.

Examples
--------
>>> CASES[0]
('fig4-5b', 'baseline')
"""

from __future__ import annotations

__all__ = ["run", "CASES"]

CASES = (("fig4-5b", "baseline"), ("fig4-5b", "rd1"), ("fig5-1b", "rd2"),
         ("fig6-1b", "baseline"), ("fig6-1b", "rd1"), ("fig6-1b", "rd3"))


def run(t_final: float = 20.0) -> list[tuple[str, float, str]]:
    """Return ``(label, wall seconds per simulated second, unit)`` per case."""
    from .controllers import build_controller
    from .plant import build_plant
    from .scenario import load_scenario
    from .simulate import simulate

    out = []
    for name, kind in CASES:
        sc = load_scenario(name).replace(t_final=t_final)
        try:
            ctrl = build_controller(sc, kind)
        except (RuntimeError, ValueError) as exc:
            out.append((f"sim {name} {kind} (unavailable: {str(exc)[:40]})", float("nan"),
                        "s/s"))
            continue
        res = simulate(sc, ctrl, plant=build_plant(sc))
        out.append((f"sim {name} {kind} python dt={sc.dt:g} (n_xc={ctrl.n_xc})",
                    res.wall_time / max(res.t_end, 1e-9), "s wall / s sim"))
    return out
