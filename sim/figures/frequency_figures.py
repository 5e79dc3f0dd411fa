"""Frequency-domain figures of a design and of the snapshots of a run (Agg).

Design (:class:`vfa.controller.analysis.design_analysis.DesignAnalysis`):

* :func:`spr_phase_figure` - Bode magnitude and phase of the SPR error models, with the
  +-90 deg bounds (Fig. 4-2 nominal, Fig. 4-3 with ``A + B Lambda* Theta*^T``); for ``m > 1``
  ``lambda_min(G + G^H)`` instead of the phase;
* :func:`loop_gain_figure` - ``L_u`` of the baselines vs the LQR (Fig. 4-4): Nyquist with the
  unit circle around -1 (``m = 1``) or singular values (``m > 1``), the LTR error and the
  return difference ``sigma_min(I + L_u)``, ``sigma_min(I + L_u^-1)`` with the margins;
* :func:`gang_of_six_figure` - the gang of six, max (solid) and min (dashed) singular
  values, baseline vs LQR (Fig. 4-9);
* :func:`pole_zero_figure` - poles (x) and transmission zeros (o) of the error model, full
  and zoomed in (Fig. 4-8).

Snapshots (:class:`vfa.sim.analysis.snapshot_analysis.SnapshotAnalysis`):

* :func:`snapshots_figure` - ``L_u``, the gang of six, the return difference and the frozen
  closed-loop poles at each instant, margins in the legend (Figs. 4-6b, 5-3, 6-5);
* :func:`vz_figure` - ``|V_z / delta_e|`` of the snapshot closed loops (Fig. 6-4).

Examples
--------
>>> fig = gang_of_six_figure(analysis)  # doctest: +SKIP
>>> [ax.get_title() for ax in fig.axes][:2]  # doctest: +SKIP
['$L_u$ (loop gain at input)', '$S_o$ (output sensitivity)']
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from vfa.controller.analysis.design_analysis import DesignAnalysis
from vfa.controller.analysis.gang_of_six import GANG, GANG_TITLES, SigmaResponse
from vfa.controller.analysis.margins import LoopMargins
from vfa.sim.analysis.snapshot_analysis import SnapshotAnalysis
from vfa.sim.figures.figure_style import legend, plt

__all__ = ["margins_text", "spr_phase_figure", "loop_gain_figure", "gang_of_six_figure",
           "pole_zero_figure", "snapshots_figure", "vz_figure"]


def _db(x: np.ndarray) -> np.ndarray:
    return 20.0 * np.log10(np.maximum(np.abs(x), 1e-300))


def margins_text(mg: LoopMargins | None) -> str:
    """``GM [-44.7, 42.2] dB, PM 59.5 deg`` (return difference), or ``unstable``."""
    if mg is None:
        return "unstable (no margins)"
    lo, hi = mg.gm_db
    return f"GM [{lo:.1f}, {hi:.1f}] dB, PM {mg.pm_deg:.1f} deg"


def _sigma_axes(ax: Axes, title: str) -> None:
    ax.set_xscale("log")
    ax.set_title(title, fontsize=8)
    ax.set_xlabel("frequency (rad/s)", fontsize=8)
    ax.set_ylabel("singular value (dB)", fontsize=8)
    ax.grid(True, which="both", alpha=0.3)


def _plot_sigma(ax: Axes, r: SigmaResponse, color: str, label: str) -> None:
    """Max (solid) and min (dashed) singular value; a min at round-off level (the map has
    rank < min(rows, cols), e.g. ``T_o`` of a single-input loop) is not drawn."""
    ax.plot(r.omega, _db(r.sigma_max), color=color, lw=1.4, label=f"{label}: max")
    if r.sigma.shape[1] > 1:
        smin = np.where(r.sigma_min > 1e-10 * r.sigma_max, r.sigma_min, np.nan)
        if np.any(np.isfinite(smin)):
            ax.plot(r.omega, _db(smin), color=color, lw=1.0, ls="--", label=f"{label}: min")


# ---------------------------------------------------------------------------------- design
def spr_phase_figure(a: DesignAnalysis, uncertain: bool = False) -> Figure:
    """Fig. 4-2 (``uncertain=False``) or Fig. 4-3 (``uncertain=True``).

    Raises
    ------
    ValueError
        The design has no error model of that kind (LQR record / plant without
        ``Theta*``, ``Lambda*``).
    """
    want = "uncertain" if uncertain else "nominal"
    curves = [c for c in a.spr if c.label.endswith(want)]
    if not curves:
        raise ValueError(f"design {a.kind} has no {want} SPR error model (an LQR record has "
                         "no observer; the uncertain one needs Theta*/Lambda* in the plant)")
    siso = curves[0].phase_deg is not None
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for k, c in enumerate(curves):
        if siso:
            ax_p.plot(c.omega, c.phase_deg, color=f"C{k}", lw=1.4,
                      label=f"{c.label} (max |phase| {np.max(np.abs(c.phase_deg)):.1f} deg)")
        else:
            ax_p.plot(c.omega, c.min_eig, color=f"C{k}", lw=1.4, label=c.label)
        ax_m.plot(c.omega, _db(c.magnitude), color=f"C{k}", lw=1.4,
                  label=f"{c.label}: SPR condition {'holds' if c.passes else 'FAILS'}")
    if siso:
        for b in (-90, 90):
            ax_p.axhline(b, color="0.4", ls="--", lw=1.0, label="+-90 deg" if b > 0 else None)
        ax_p.set_ylabel("phase of G (deg)")
    else:
        ax_p.axhline(0.0, color="0.4", ls="--", lw=1.0, label="SPR needs > 0")
        ax_p.set_yscale("symlog", linthresh=1e-6)
        ax_p.set_ylabel(r"$\lambda_{min}(G + G^H)$")
    ax_m.set_ylabel("|G| (dB)" if siso else r"$\sigma_{max}(G)$ (dB)")
    ax_p.set_xlabel("frequency (rad/s)")
    for ax in (ax_m, ax_p):
        ax.set_xscale("log")
        ax.grid(True, which="both", alpha=0.3)
        legend(ax)
    num, what = ("4-3", "uncertain (4.44)") if uncertain else ("4-2", "nominal")
    fig.suptitle(f"Fig. {num} counterpart: SPR error model {{A - L C, B, S_1 C}}, {what}, "
                 f"{a.kind} design", fontsize=9)
    fig.tight_layout()
    return fig


def _nyquist(ax: Axes, a: DesignAnalysis) -> None:
    for k, (label, Lw) in enumerate(a.loop_gain.items()):
        z = Lw[:, 0, 0]
        ax.plot(z.real, z.imag, color=f"C{k}", lw=1.4 if label == "LQR" else 1.1,
                ls="-" if label == "LQR" else "--", label=label)
        ax.plot(z.real, -z.imag, color=f"C{k}", lw=0.6, alpha=0.4)
    th = np.linspace(0, 2 * np.pi, 361)
    ax.plot(-1 + np.cos(th), np.sin(th), color="0.5", ls="--", lw=1.0,
            label="unit circle around -1")
    ax.plot([-1], [0], "k+", ms=10)
    ax.set_xlim(-3, 2)
    ax.set_ylim(-2.5, 2.5)
    ax.set_aspect("equal")
    ax.set_xlabel("Re $L_u$")
    ax.set_ylabel("Im $L_u$")
    ax.set_title("Nyquist of $L_u(j\\omega)$", fontsize=8)


def _sigma_loops(ax: Axes, a: DesignAnalysis) -> None:
    for k, (label, Lw) in enumerate(a.loop_gain.items()):
        s = np.linalg.svd(Lw, compute_uv=False)
        _plot_sigma(ax, SigmaResponse(a.omega, s, Lw.shape[1:]), f"C{k}", label)
    _sigma_axes(ax, "$L_u$ singular values")


def loop_gain_figure(a: DesignAnalysis) -> Figure:
    """Fig. 4-4: loop gain at the input, LTR error and return difference."""
    fig, axes = plt.subplots(1, 3, figsize=(15, 5))
    (_nyquist if a.loop_gain["LQR"].shape[1:] == (1, 1) else _sigma_loops)(axes[0], a)
    for k, (label, err) in enumerate(a.ltr_error.items(), start=1):
        axes[1].loglog(a.omega, err, color=f"C{k}", lw=1.2, label=label)
    axes[1].set_title(r"LTR error $\sigma_{max}(L_u - L_u^*)/\sigma_{max}(L_u^*)$", fontsize=8)
    axes[1].set_xlabel("frequency (rad/s)")
    axes[1].set_ylabel("relative error")
    for k, (label, (rs, rt)) in enumerate(a.return_difference.items()):
        axes[2].loglog(a.omega, rs, color=f"C{k}", lw=1.3,
                       label=rf"{label}: $\sigma_{{min}}(I + L_u)$")
        axes[2].loglog(a.omega, rt, color=f"C{k}", lw=1.0, ls="--",
                       label=rf"{label}: $\sigma_{{min}}(I + L_u^{{-1}})$")
    axes[2].set_ylim(0.1, 100.0)
    axes[2].set_title("return difference (margins: min over frequency)", fontsize=8)
    axes[2].set_xlabel("frequency (rad/s)")
    axes[2].set_ylabel("minimum singular value")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        legend(ax)
    fig.suptitle(f"Fig. 4-4 counterpart: loop gain at the input, {a.kind} design vs LQR\n"
                 f"baseline {margins_text(a.margins)}; LQR {margins_text(a.lqr_margins)}",
                 fontsize=9)
    fig.tight_layout()
    return fig


def gang_of_six_figure(a: DesignAnalysis) -> Figure:
    """Fig. 4-9: the gang of six (+ ``S_o`` on the integral errors), baseline vs LQR."""
    names = [k for k in (*GANG, "So_int") if k in a.gang["lqr"]]
    fig, axes = plt.subplots(2, 4, figsize=(17, 7.5))
    for ax, name in zip(axes.flat, names, strict=False):
        for k, (who, g) in enumerate(sorted(a.gang.items())):
            label = "baseline" if who == "baseline" else "LQR (full state)"
            _plot_sigma(ax, g[name], f"C{k}", label)
        _sigma_axes(ax, GANG_TITLES[name])
        legend(ax)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    fig.suptitle(f"Fig. 4-9 counterpart: gang of six, {a.kind} design (baseline "
                 f"{margins_text(a.margins)}) vs LQR", fontsize=9)
    fig.tight_layout()
    return fig


def pole_zero_figure(a: DesignAnalysis, zoom: float = 15.0) -> Figure:
    """Fig. 4-8: poles (x) and transmission zeros (o) of the error models; the right panel
    zooms into ``|s| <= zoom`` rad/s.

    Raises
    ------
    ValueError
        The design has no error model (LQR record).
    """
    if not a.pole_zero:
        raise ValueError(f"design {a.kind} has no error model {{A - L C, B, S_1 C}}")
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for ax in axes:
        for k, pz in enumerate(a.pole_zero):
            ax.plot(pz.poles.real, pz.poles.imag, "x", color=f"C{k}", ms=8,
                    label=f"{pz.label}: poles")
            ax.plot(pz.zeros.real, pz.zeros.imag, "o", mfc="none", color=f"C{k}", ms=8,
                    label=f"{pz.label}: transmission zeros")
        ax.axvline(0.0, color="0.5", lw=0.8)
        ax.set_xlabel("real (1/s)")
        ax.set_ylabel("imaginary (rad/s)")
        ax.grid(True, alpha=0.3)
        legend(ax)
    axes[0].set_title("all", fontsize=8)
    axes[1].set_xlim(-zoom, 0.1 * zoom)
    axes[1].set_ylim(-zoom, zoom)
    axes[1].set_title(f"zoom: |s| <= {zoom:g} rad/s", fontsize=8)
    fig.suptitle(f"Fig. 4-8 counterpart: poles and transmission zeros of {{A - L C, B, S_1 C}}"
                 f", {a.kind} design", fontsize=9)
    fig.tight_layout()
    return fig


# ------------------------------------------------------------------------------- snapshots
def snapshots_figure(snaps: Sequence[SnapshotAnalysis], number: str | None,
                     what: str) -> Figure:
    """Figs. 4-6b, 5-3, 6-5: the snapshots' loop gain, gang of six, return difference and
    closed-loop poles (``number``: the thesis figure, ``what``: scenario and controller)."""
    names = [k for k in (GANG[0], GANG[1], "So_z", *GANG[2:]) if k in snaps[0].gang]
    fig, axes = plt.subplots(2, 5, figsize=(22, 9))
    flat = list(axes.flat)
    rd_ax, pole_ax = flat[len(names)], flat[len(names) + 1]
    for k, s in enumerate(snaps):
        for ax, name in zip(flat, names, strict=False):
            _plot_sigma(ax, s.gang[name], f"C{k}", s.label)
        Lw = s.loop_gain
        rs = np.linalg.svd(np.eye(Lw.shape[1]) + Lw, compute_uv=False)[:, -1]
        rd_ax.loglog(s.omega, rs, color=f"C{k}", lw=1.3, label=f"{s.label}: "
                     f"{margins_text(s.margins)}")
        pole_ax.plot(s.poles.real, s.poles.imag, "x", color=f"C{k}", ms=6,
                     label=f"{s.label}: max Re {np.max(s.poles.real):.3g}")
    for ax, name in zip(flat, names, strict=False):
        _sigma_axes(ax, GANG_TITLES[name])
    rd_ax.set_title(r"return difference $\sigma_{min}(I + L_u)$", fontsize=8)
    rd_ax.set_ylim(1e-3, 1e2)
    rd_ax.set_xlabel("frequency (rad/s)", fontsize=8)
    rd_ax.set_ylabel("minimum singular value", fontsize=8)
    pole_ax.axvline(0.0, color="0.5", lw=0.8)
    pole_ax.set_xlim(-15, 2)
    pole_ax.set_title("frozen closed-loop poles (Re >= -15 shown)", fontsize=8)
    pole_ax.set_xlabel("real (1/s)", fontsize=8)
    pole_ax.set_ylabel("imaginary (rad/s)", fontsize=8)
    for ax in flat[len(names) + 2:]:
        ax.set_visible(False)
    for ax in flat:
        ax.grid(True, which="both", alpha=0.3)
        legend(ax)
    head = f"Fig. {number} counterpart: " if number else ""
    fig.suptitle(f"{head}frozen-parameter snapshots, {what}\n"
                 + "; ".join(f"{s.label}: {margins_text(s.margins)}" for s in snaps), fontsize=9)
    fig.tight_layout()
    return fig


def vz_figure(snaps: Sequence[SnapshotAnalysis], what: str) -> Figure:
    """Fig. 6-4: ``|V_z / delta_e|(j omega)`` of each snapshot closed loop.

    Raises
    ------
    ValueError
        The plant has no ``A_z`` measurement.
    """
    have = [s for s in snaps if s.vz is not None]
    if not have:
        raise ValueError("the run's plant measures no A_z: no V_z response (Fig. 6-4)")
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for k, s in enumerate(have):
        ax.semilogx(s.omega, _db(s.vz), color=f"C{k}", lw=1.3, label=s.label)
    u = have[0].u_names[0]
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel(f"|V_z / {u}| (dB, (ft/s) / rad)")
    ax.grid(True, which="both", alpha=0.3)
    legend(ax)
    fig.suptitle(f"Fig. 6-4 counterpart: snapshot closed loop from an input disturbance on {u} "
                 f"(delta_e) to V_z = int A_z, {what}", fontsize=9)
    fig.tight_layout()
    return fig
