"""Figures of the flex workflow: Figs. 4-7 (singular values), 4-8 (poles and zeros), 4-9
(gang of six) and the bank-to-turn responses.

Examples
--------
>>> from vfa.sim.flex.plots import FIGURES
>>> FIGURES[0]
'fig4_7_sigma.png'
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from vfa.model.figure_fit import fit_texts  # noqa: E402

__all__ = ["FIGURES", "plot_workflow"]

FIGURES = ("fig4_7_sigma.png", "fig4_8_poles_zeros.png", "fig4_9_gang_of_six.png",
           "btt_responses.png")


def _db(x):
    return 20 * np.log10(np.maximum(np.asarray(x), 1e-300))


def _save(fig, path: Path) -> Path:
    """Lay out, fit the texts, write ``path`` (110 dpi) and close ``fig``."""
    fig.tight_layout()
    fit_texts(fig)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _sigma(res, path: Path) -> Path:
    s = res.sigma
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogx(s["omega"], _db(s["full_max"]), "k-", label=r"$\sigma_{max}$ full")
    ax.semilogx(s["omega"], _db(s["full_min"]), "k--", label=r"$\sigma_{min}$ full")
    ax.semilogx(s["omega"], _db(s["reduced_max"]), "r-", lw=0.8, label=r"$\sigma_{max}$ reduced")
    ax.semilogx(s["omega"], _db(s["reduced_min"]), "r--", lw=0.8,
                label=r"$\sigma_{min}$ reduced")
    ax.set(xlabel="rad/s", ylabel="dB", title=f"Fig. 4-7: {res.reduction.full_order} vs "
                                              f"{res.reduction.reduced.n} states")
    ax.legend(fontsize=8)
    return _save(fig, path)


def _pz(res, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(6, 5))
    p, z = res.pz["poles"], res.pz["zeros"]
    ax.plot(p.real, p.imag, "x", label="poles")
    ax.plot(z.real, z.imag, "o", mfc="none", label="transmission zeros")
    lim = 5 * max(1.0, float(np.median(np.abs(p))))
    ax.set(xlim=(-lim, 0.1 * lim), ylim=(-lim, lim), xlabel="Re", ylabel="Im",
           title=r"Fig. 4-8: $\{A - L_\rho C, \bar B, S_1 C\}$ (zoom)")
    ax.legend(fontsize=8)
    return _save(fig, path)


def _gang(res, path: Path) -> Path:
    g, w = res.loop.gang, res.loop.omega
    fig, axs = plt.subplots(2, 3, figsize=(10, 6), sharex=True)
    for ax, k in zip(axs.ravel(), ("Lu", "So", "To", "Si", "CSo", "PSi"), strict=True):
        ax.semilogx(w, _db(g[k]), "b-", label="baseline, full order")
        if k in res.loop.lqr_gang:
            ax.semilogx(w, _db(res.loop.lqr_gang[k]), "k--", label="LQR, reduced")
        ax.set_title(k)
        ax.grid(True, which="both", lw=0.3)
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("Fig. 4-9: gang of six (max singular value, dB)")
    return _save(fig, path)


def _btt(res, path: Path) -> Path:
    runs = res.closed_loop.runs
    fig, axs = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for (case, law), r in runs.items():
        t = r.t
        ls = "-" if case == "uncertain" else ":"
        axs[0, 0].plot(t, np.degrees(r.z[:, 0]), ls, label=f"{law} {case}")
        axs[0, 1].plot(t, np.degrees(r.z[:, 1]), ls)
        axs[1, 0].plot(t, r.delta[:, 0], ls)
        axs[1, 1].plot(t, r.delta[:, 1], ls)
    t0 = next(iter(runs.values())).t
    cmd = next(iter(runs.values())).z_cmd
    axs[0, 0].plot(t0, np.degrees(cmd[:, 0]), "k--", lw=0.8, label="command")
    for ax, lab in zip(axs.ravel(), ("roll phi (deg)", "sideslip beta (deg)",
                                     "T_diff (lbf)", "de_diff (deg)"), strict=True):
        ax.set_ylabel(lab)
        ax.grid(True, lw=0.3)
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("Figs. 4-10/4-11: bank-to-turn on the full-order model")
    return _save(fig, path)


def plot_workflow(res, out: Path) -> list[Path]:
    """The figures of the stages that ran."""
    paths = []
    if res.sigma is not None:
        paths.append(_sigma(res, out / FIGURES[0]))
    if res.pz is not None:
        paths.append(_pz(res, out / FIGURES[1]))
    if res.loop is not None:
        paths.append(_gang(res, out / FIGURES[2]))
    if res.closed_loop is not None and res.closed_loop.runs:
        paths.append(_btt(res, out / FIGURES[3]))
    return paths
