"""Figures of runs that read at a glance (Figs. 4-5, 4-6a, 5-1, 5-2, 6-1, 6-2, 6-3, 6-6, 6-7).

Every builder returns a :class:`matplotlib.figure.Figure` (Agg); :mod:`vfa.sim.figures.plots`
saves them. Common to all: the thesis figure number in the title
(:func:`vfa.sim.figures.figure_style.thesis_figure`), one legend per panel, units on every axis.

* :func:`tracking_figure` - tracked outputs and commands (eta absolute in deg, A_z in
  ft/s^2); command segments shaded alternately, the settled window of each segment (the
  last 10 s the success criterion averages over, :mod:`vfa.sim.analysis.metrics`) shaded green;
  a run that left the envelope is marked where it did; the title gives each run's verdict
  and the threshold (5 % of the smallest command step).
* :func:`surfaces_figure` - per input: actuator deflection, effective surface
  ``Lambda* (delta + Theta*^T dx)`` (both absolute = trim + deviation on the nonlinear VFA,
  deviations on a linear plant, as labelled), actuator rate.
* :func:`parameters_figure` - the adaptive parameters as Frobenius norms per block
  (:func:`parameter_blocks`: Theta, Lambda (4.9); Lambda, Psi_1, Psi_2, psi_2^1 (5.8); Lambda,
  Psi_1..3, psi_3^1, psi_3^2, Lambda_phi (6.58)), one panel per run, snapshot instants marked.
* :func:`spectrum_figure` - amplitude spectrum of a signal of each run (Fig. 6-3).
* :func:`sweep_figure` - MMSTD of eta and delta_a against the disturbance frequency (Fig. 6-7).

Examples
--------
>>> parameter_blocks({"kind": "rd1", "shapes": {"x_m": (5,), "Theta": (4, 1),
...                   "Lambda": (1, 1)}, "parameter_components": ["Theta", "Lambda"]})
{'Theta': [0, 1, 2, 3], 'Lambda': [4]}
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from vfa.sim.analysis.metrics import SETTLE_WINDOW, SUCCESS_FRACTION, compute_metrics
from vfa.sim.analysis.spectrum import amplitude_spectrum, uniform_prefix
from vfa.sim.figures.figure_style import controller_label, legend, plt, run_style, thesis_figure
from vfa.sim.loop.simulate import SimResult
from vfa.sim.scenarios.reference import CommandSignal

__all__ = ["parameter_blocks", "verdict", "tracking_figure", "surfaces_figure",
           "parameters_figure", "run_signal", "spectrum_figure", "sweep_figure"]

_Z_LABEL = {"eta": r"$\eta$ (deg, absolute)", "Az": r"$A_z$ (ft/s$^2$)"}
_UNIT = {"eta_deg": "deg", "az": "ft/s^2", "Az": "ft/s^2"}


# ------------------------------------------------------------------------------ parameters
def _row_blocks(kind: str, comp: str, rows: int, m: int, n: int) -> list[tuple[str, int, int]]:
    """Row blocks of a parameter matrix (thesis notation), or [] when the rule does not fit
    (rd3 logs its tuner outputs, e.g. ``X1_Omega``: the rule keys on ``Omega``/``Phi``)."""
    if kind == "rd2" and comp == "Omega" and rows == m + 2 * n:          # (5.8)
        return [("Lambda", 0, m), ("Psi_1", m, m + n), ("Psi_2", m + n, rows)]
    if kind == "rd3" and "Omega" in comp and rows > m + 2 * n:           # (6.58), Psi_1 on x_p
        n_p = rows - m - 2 * n
        return [("Lambda", 0, m), ("Psi_1", m, m + n_p), ("Psi_2", m + n_p, m + n_p + n),
                ("Psi_3", m + n_p + n, rows)]
    if kind == "rd3" and "Phi" in comp and rows == 3 * m:
        return [("psi_3^1", 0, m), ("psi_3^2", m, 2 * m), ("Lambda_phi", 2 * m, rows)]
    if kind == "rd2" and comp == "psi":
        return [("psi_2^1", 0, rows)]
    return []


def _component(shapes: Mapping[str, Any], comp: Any) -> tuple[str, tuple[int, ...]]:
    """``(name, shape)`` of a logged component: a state component, or a group of
    components of one shape logged as one matrix (named ``a+b``)."""
    if isinstance(comp, str):
        return comp, tuple(shapes[comp])
    names = [str(c) for c in comp]
    shape = {tuple(shapes[c]) for c in names}
    if len(shape) != 1:
        raise ValueError(f"logged parameter group {names} mixes shapes {sorted(shape)}")
    return "+".join(names), shape.pop()


def parameter_blocks(layout: Mapping[str, Any]) -> dict[str, list[int]]:
    """Block label -> indices into the logged parameter vector, for a law layout
    (:func:`vfa.sim.loop.simulate.law_layout`): matrices row-major, in ``parameter_components``
    order. A component without a known row structure is one block under its own name."""
    shapes = layout["shapes"]
    m = None
    out: dict[str, list[int]] = {}
    off = 0
    n = int(np.prod(shapes.get("x_m", (0,))))
    for entry in layout["parameter_components"]:
        comp, shape = _component(shapes, entry)
        rows, cols = (shape[0], shape[1]) if len(shape) == 2 else (int(np.prod(shape)), 1)
        m = cols if m is None else m
        blocks = _row_blocks(layout["kind"], comp, rows, cols, n) or [(comp, 0, rows)]
        for label, r0, r1 in blocks:
            out[label] = list(range(off + r0 * cols, off + r1 * cols))
        off += rows * cols
    return out


def _block_norms(res: SimResult) -> dict[str, np.ndarray]:
    """Norms per block; one norm of all parameters when the law layout is unknown or does
    not account for the logged vector (a law changed since the run)."""
    layout = res.extra.get("law_layout")
    blocks = parameter_blocks(layout) if layout is not None else {}
    if sum(len(v) for v in blocks.values()) != res.params.shape[1]:
        return {"all parameters": np.linalg.norm(res.params, axis=1)}
    return {k: np.linalg.norm(res.params[:, idx], axis=1) for k, idx in blocks.items()}


# ---------------------------------------------------------------------------------- verdict
def verdict(res: SimResult) -> str:
    """One line: ``rd3: FAILS (Az settled error 0.031 > 0.025 ft/s^2)``, ``... SUCCEEDS
    (settled errors eta 0.01 <= 0.05 deg, ...)``, ``... left the envelope at 88 s (...)`` or
    ``... not judged (...)`` (:mod:`vfa.sim.analysis.metrics`)."""
    mt = compute_metrics(res)
    who = controller_label(res.controller_name)
    if res.diverged:
        return f"{who}: left the envelope at t = {res.t_diverged:g} s ({res.reason})"
    if mt["success"] is None:
        return f"{who}: not judged ({mt['success_reason']})"
    parts = []
    for ch, err in mt["settled_error"].items():
        step = mt["step_size"].get(ch)
        thr = SUCCESS_FRACTION * step if step else float("nan")
        rel = "<=" if err <= thr else ">"
        parts.append(f"{ch} {err:.3g} {rel} {thr:.3g} {_UNIT.get(ch, '')}".strip()
                     + f" = {SUCCESS_FRACTION:.0%} of step {step:g}")
    word = "SUCCEEDS" if mt["success"] else "FAILS"
    return f"{who}: {word} (settled |z - z_cmd| {', '.join(parts)})"


def _title(fig: Figure, number: str | None, what: str, lines: Sequence[str]) -> None:
    head = f"Fig. {number} counterpart: {what}" if number else what
    fig.suptitle("\n".join([head, *lines]), fontsize=9)


# --------------------------------------------------------------------------------- tracking
def _z_report(res: SimResult, i: int) -> tuple[np.ndarray, np.ndarray]:
    z, zc = res.z[:, i], res.z_cmd[:, i]
    if res.plant.z_names[i] == "eta":
        off = res.scenario.plant.eta0_deg
        return np.degrees(z) + off, np.degrees(zc) + off
    return z, zc


def _shade_segments(ax: Axes, res: SimResult) -> None:
    sc = res.scenario
    change = CommandSignal.from_spec(sc.commands, sc.tracked, sc.plant.eta0_deg).change_times()
    t_end = res.t_end
    bounds = [0.0, *[float(c) for c in change if 0 < c < t_end], t_end]
    for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        if k % 2:
            ax.axvspan(a, b, color="0.93", zorder=0,
                       label="command segment" if k == 1 else None)
        if k > 0:  # segments start at a command change (metrics.py)
            ax.axvspan(max(a, b - SETTLE_WINDOW), b, color="tab:green", alpha=0.15, zorder=0,
                       label=f"settled window (last {SETTLE_WINDOW:g} s)" if k == 1 else None)


def _focus(ax: Axes, data: Sequence[tuple[SimResult, np.ndarray]]) -> None:
    """y-limits from the runs that stayed in the envelope (when some did and some did not):
    a diverging trace leaves the panel instead of flattening every other one."""
    kept = [y for r, y in data if not r.diverged and y.size]
    if kept and len(kept) < len(data):
        lo, hi = min(float(np.min(y)) for y in kept), max(float(np.max(y)) for y in kept)
        pad = 0.1 * (hi - lo) or 0.1 * max(abs(hi), 1.0)
        ax.set_ylim(lo - pad, hi + pad)


def _mark_divergence(ax: Axes, res: SimResult, style: dict) -> None:
    if res.diverged and res.t_diverged is not None:
        ax.axvline(res.t_diverged, color=style["color"], ls=":", lw=1.0,
                   label=f"{res.controller_name} left the envelope")


def tracking_figure(runs: Sequence[SimResult], title: str = "") -> Figure:
    """Tracked outputs and commands of one or more runs of the same scenario."""
    first = max(runs, key=lambda r: r.t_end)  # the longest run carries the whole command
    nz = len(first.plant.z_names)
    fig, axes = plt.subplots(nz, 1, figsize=(9, 2.8 * nz + 0.9), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        _shade_segments(ax, first)
        ax.plot(first.t, _z_report(first, i)[1], "k--", lw=1.0, label="command", zorder=5)
        for j, r in enumerate(runs):
            st = run_style(j)
            ax.plot(r.t, _z_report(r, i)[0], **st, label=controller_label(r.controller_name))
            _mark_divergence(ax, r, st)
        _focus(ax, [(r, np.concatenate(_z_report(r, i))) for r in runs])
        ax.set_ylabel(_Z_LABEL.get(first.plant.z_names[i], first.plant.z_names[i]))
        ax.grid(True, alpha=0.3)
        legend(ax, ncol=2)
    axes[-1, 0].set_xlabel("time (s)")
    _title(fig, thesis_figure(first.scenario.figure, "tracking"),
           title or f"{first.scenario.name}: tracking", [verdict(r) for r in runs])
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------------- surfaces
def _channel_names(res: SimResult) -> list[str]:
    surf = list(getattr(res.scenario.plant, "surfaces", ()) or ())
    return [f"{u} -> {surf[j]}" if j < len(surf) and res.scenario.plant.kind == "nonlinear"
            else u for j, u in enumerate(res.plant.u_names)]


def surfaces_figure(runs: Sequence[SimResult], title: str = "") -> Figure:
    """Actuator deflections, effective surfaces and actuator rates per input channel."""
    first = runs[0]
    m = first.plant.m
    absolute = first.scenario.plant.kind == "nonlinear"
    trim = np.degrees(first.plant.trim_deflections) if absolute else np.zeros(m)
    how = "absolute: trim + deviation" if absolute else "deviation from trim"
    fig, axes = plt.subplots(3, m, figsize=(max(7.0, 5.5 * m), 8), sharex=True, squeeze=False)
    for j, name in enumerate(_channel_names(first)):
        rows = [[np.degrees(r.delta[:, j]) + trim[j], np.degrees(r.surf[:, j]),
                 np.degrees(r.delta_rate[:, j])] for r in runs]
        for k, r in enumerate(runs):
            st, lab = run_style(k), controller_label(r.controller_name)
            for i, ax in enumerate(axes[:, j]):
                ax.plot(r.t, rows[k][i], **st, label=lab)
                _mark_divergence(ax, r, st)
        for i, ax in enumerate(axes[:, j]):
            _focus(ax, [(r, rows[k][i]) for k, r in enumerate(runs)])
        axes[0, j].set_title(f"{name}: actuator deflection ({how})", fontsize=8)
        axes[1, j].set_title(f"{name}: effective surface Lambda* (delta + Theta*^T dx) "
                             f"({how.split(':')[0]})", fontsize=8)
        axes[2, j].set_title(f"{name}: actuator rate", fontsize=8)
        axes[0, j].set_ylabel("deflection (deg)")
        axes[1, j].set_ylabel("deflection (deg)")
        axes[2, j].set_ylabel("rate (deg/s)")
        axes[2, j].set_xlabel("time (s)")
        for ax in axes[:, j]:
            ax.grid(True, alpha=0.3)
            legend(ax)
    _title(fig, thesis_figure(first.scenario.figure, "surfaces"),
           title or f"{first.scenario.name}: control surfaces", [verdict(r) for r in runs])
    fig.tight_layout()
    return fig


# ------------------------------------------------------------------------------- parameters
def parameters_figure(runs: Sequence[SimResult], instants: Sequence[float] = (),
                      title: str = "") -> Figure:
    """Norms of the adaptive parameter blocks, one panel per adaptive run; ``instants``
    (snapshot times, Fig. 4-6a) marked by vertical lines.

    Raises
    ------
    ValueError
        None of ``runs`` has adaptive parameters.
    """
    adaptive = [r for r in runs if r.params.size and r.params.shape[1]]
    if not adaptive:
        raise ValueError("no run with adaptive parameters (baseline runs have none)")
    fig, axes = plt.subplots(len(adaptive), 1, figsize=(9, 2.8 * len(adaptive) + 0.9),
                             sharex=True, squeeze=False)
    for ax, r in zip(axes[:, 0], adaptive, strict=True):
        for k, (label, v) in enumerate(_block_norms(r).items()):
            ax.plot(r.t, v, color=f"C{k % 10}", lw=1.3, label=f"|{label}|")
        for t in instants:
            ax.axvline(t, color="k", ls="--", lw=0.8)
        if instants:
            ax.plot([], [], "k--", lw=0.8, label="snapshot instants")
        _mark_divergence(ax, r, {"color": "r"})
        ax.set_ylabel(f"{controller_label(r.controller_name)}\nblock norm (Frobenius)",
                      fontsize=8)
        ax.grid(True, alpha=0.3)
        legend(ax, ncol=3)
    axes[-1, 0].set_xlabel("time (s)")
    sc = adaptive[0].scenario
    _title(fig, thesis_figure(sc.figure, "parameters"),
           title or f"{sc.name}: adaptive parameters", [verdict(r) for r in adaptive])
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------------- spectrum
def run_signal(res: SimResult, name: str) -> tuple[np.ndarray, str]:
    """A signal of a run in plotting units and its label: ``delta_e``/``delta_a`` (the
    actuator deflections of ``u_e``/``u_a``, deg, the thesis' names), an input name (its
    actuator deflection, deg) or a measurement name (``q`` deg/s, ``eta`` deg, ``Az``).

    Raises
    ------
    ValueError
        Unknown signal name (the message lists the known ones).
    """
    u = list(res.plant.u_names)
    alias = {"delta_e": "u_e", "delta_a": "u_a"}
    channel = name if name in u else alias.get(name, name)
    if channel in u:
        j = u.index(channel)
        return np.degrees(res.delta[:, j]), f"{name} actuator deflection (deg)"
    y = list(res.plant.y_names)
    if name in y:
        unit = {"q": "deg/s", "eta": "deg"}.get(name)
        v = res.y[:, y.index(name)]
        return (np.degrees(v), f"{name} ({unit})") if unit else (v, name)
    known = dict.fromkeys([*[a for a, b in alias.items() if b in u], *u, *y])
    raise ValueError(f"unknown signal {name!r}; known: {', '.join(known)}")


def spectrum_figure(runs: Sequence[SimResult], signal: str = "delta_a",
                    title: str = "") -> Figure:
    """Single-sided amplitude spectrum (Hann window) of ``signal`` for each run (Fig. 6-3;
    a run that stopped early: its uniformly logged part)."""
    fig, ax = plt.subplots(figsize=(8, 4))
    label = ""
    for k, r in enumerate(runs):
        x, label = run_signal(r, signal)
        f, a = amplitude_spectrum(*uniform_prefix(r.t, x))
        ax.loglog(f[1:], a[1:], **run_style(k), label=controller_label(r.controller_name))
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(f"amplitude of {label}")
    ax.grid(True, which="both", alpha=0.3)
    legend(ax)
    sc = runs[0].scenario
    _title(fig, thesis_figure(sc.figure, "spectrum"),
           title or f"{sc.name}: spectrum of {signal}", [])
    fig.tight_layout()
    return fig


# ------------------------------------------------------------------------------------ sweep
def sweep_figure(points: Sequence, title: str = "") -> Figure:
    """Fig. 6-7: MMSTD of eta and delta_a against the disturbance frequency, one line per
    sigma (:class:`vfa.sim.analysis.sweep.SweepPoint`); runs that left the envelope marked x."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for k, sigma in enumerate(sorted({p.sigma for p in points})):
        pts = sorted((p for p in points if p.sigma == sigma), key=lambda p: p.frequency_rad_s)
        w = np.array([p.frequency_rad_s for p in pts])
        bad = np.array([bool(p.diverged) for p in pts])
        for ax, key in zip(axes, ("mmstd_eta_deg", "mmstd_delta_a_deg"), strict=True):
            v = np.array([np.nan if getattr(p, key) is None else getattr(p, key) for p in pts],
                         dtype=float)
            ax.plot(w, v, "o-", color=f"C{k}", lw=1.0, ms=4, label=f"sigma = {sigma:g}")
            if bad.any():
                ax.plot(w[bad], v[bad], "x", color=f"C{k}", ms=9,
                        label=f"sigma = {sigma:g}: left the envelope")
    axes[0].set_ylabel(r"MMSTD $\eta$ (deg)")
    axes[1].set_ylabel(r"MMSTD $\delta_a$ (deg)")
    axes[1].set_xlabel("disturbance frequency (rad/s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        legend(ax)
    fig.suptitle(title or "Fig. 6-7 counterpart: sinusoidal disturbance sweep (MMSTD)",
                 fontsize=9)
    fig.tight_layout()
    return fig
