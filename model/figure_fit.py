"""Texts that fit: every title, label and legend of a figure inside the figure (Agg).

Every product figure is saved through :func:`fit_texts` (``vfa.sim.figures.figure_style.save``, the
campaign, flex and trim-grid figures):

1. each visible horizontal text (suptitle, figure texts, axes titles, axis labels, legend
   entries) wider than the room its alignment leaves it in the figure is wrapped at word
   boundaries (every line of it, words kept whole), and its font shrunk only when one word is
   still too wide;
2. a legend still leaving the figure gets a smaller font;
3. a suptitle that now reaches into the axes pushes them down, and axes decorations
   leaving the figure are pulled in (``tight_layout`` below the suptitle; figures with a
   layout engine, e.g. constrained layout, place them themselves).

:func:`texts_outside` lists what still leaves the figure (the tests' check).

Examples
--------
>>> import matplotlib
>>> matplotlib.use("Agg")
>>> import matplotlib.pyplot as plt
>>> fig, ax = plt.subplots(figsize=(4, 3))
>>> _ = fig.suptitle("a very long title " * 6)
>>> len(texts_outside(fig)) > 0, texts_outside(fit_texts(fig))
(True, [])
>>> plt.close(fig)
"""

from __future__ import annotations

import textwrap
import warnings

from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.text import Text

__all__ = ["fit_texts", "texts_outside"]

#: Margin kept free at the figure's edges (pixels).
PAD_PX = 2.0


def _drawn(t: Text) -> bool:
    return t.get_visible() and bool(t.get_text().strip())


def _tick_labels(axis) -> list[Text]:
    """Labels of the ticks the axis draws (those inside its view interval)."""
    lo, hi = sorted(axis.get_view_interval())
    eps = 1e-9 * max(1.0, abs(lo), abs(hi))
    out = []
    for tick in [*axis.get_major_ticks(), *axis.get_minor_ticks()]:
        if tick.get_visible() and lo - eps <= tick.get_loc() <= hi + eps:
            out += [lab for lab in (tick.label1, tick.label2) if _drawn(lab)]
    return out


def _visible_texts(fig: Figure, ticks: bool = True) -> list[Text]:
    """The texts ``fig`` draws: figure texts (suptitle, ...), and per visible axes its titles,
    axis labels, offset texts, texts, legend entries and (``ticks``) drawn tick labels."""
    out = [t for t in fig.texts if _drawn(t)]
    for leg in fig.legends:
        out += [t for t in leg.get_texts() if _drawn(t)]
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        out += [t for t in (ax.title, ax._left_title, ax._right_title) if _drawn(t)]
        for axis in (ax.xaxis, ax.yaxis):
            if not axis.get_visible():
                continue
            out += [t for t in (axis.label, axis.get_offset_text()) if _drawn(t)]
            if ticks:
                out += _tick_labels(axis)
        out += [t for t in ax.texts if _drawn(t)]
        leg = ax.get_legend()
        if leg is not None and leg.get_visible():
            out += [t for t in leg.get_texts() if _drawn(t)]
    return out


def _legends(fig: Figure) -> list[Legend]:
    legs = list(fig.legends)
    legs += [ax.get_legend() for ax in fig.axes if ax.get_visible() and ax.get_legend()]
    return [leg for leg in legs if leg.get_visible()]


def _room(t: Text, renderer, width: float) -> float:
    """Width the text may take in a figure ``width`` pixels wide, given its anchor."""
    x = t.get_transform().transform(t.get_unitless_position())[0]
    ha = t.get_horizontalalignment()
    if ha == "left":
        return width - x - PAD_PX
    if ha == "right":
        return x - PAD_PX
    return 2.0 * min(x, width - x) - 2.0 * PAD_PX


def _wrap(t: Text, renderer, width: float) -> bool:
    """Wrap (then shrink) ``t`` until it fits its room; True if it changed."""
    changed = False
    for _ in range(8):
        room = _room(t, renderer, width)
        bb = t.get_window_extent(renderer)
        if room <= 0 or bb.width <= room:
            return changed
        lines = t.get_text().split("\n")
        longest = max(len(line) for line in lines)
        chars = max(8, int(longest * room / bb.width * 0.95))
        text = "\n".join(textwrap.fill(line, chars, break_long_words=False,
                                       break_on_hyphens=False) or line for line in lines)
        if text == t.get_text():
            t.set_fontsize(t.get_fontsize() * 0.9)
        else:
            t.set_text(text)
        changed = True
    return changed


def _overlaps_axes(fig: Figure, renderer) -> float | None:
    """Figure fraction of the suptitle's bottom when it reaches into an axes, else None."""
    sup = getattr(fig, "_suptitle", None)
    if sup is None or not sup.get_visible() or not sup.get_text():
        return None
    low = sup.get_window_extent(renderer).y0
    tops = [ax.get_tightbbox(renderer).y1 for ax in fig.axes if ax.get_visible()]
    if tops and max(tops) > low:
        return low / fig.bbox.height
    return None


def fit_texts(fig: Figure) -> Figure:
    """Make every text and legend of ``fig`` fit inside it (module docstring); returns it."""
    renderer = fig.canvas.get_renderer()
    fig.draw_without_rendering()
    width = fig.bbox.width
    for t in _visible_texts(fig, ticks=False):
        if t.get_rotation() % 180 == 0:
            _wrap(t, renderer, width)
    for leg in _legends(fig):
        for _ in range(4):
            if not _outside(leg.get_window_extent(renderer), fig):
                break
            for t in leg.get_texts():
                t.set_fontsize(t.get_fontsize() * 0.85)
    if fig.get_layout_engine() is None:
        low = _overlaps_axes(fig, renderer)
        if low is not None or texts_outside(fig):
            top = 1.0 if low is None else max(0.3, _suptitle_bottom(fig, renderer) - 0.01)
            with warnings.catch_warnings():  # a figure too small to fit keeps its layout
                warnings.simplefilter("ignore", UserWarning)
                fig.tight_layout(rect=(0.0, 0.0, 1.0, top))
    fig.draw_without_rendering()
    return fig


def _suptitle_bottom(fig: Figure, renderer) -> float:
    sup = getattr(fig, "_suptitle", None)
    if sup is None or not sup.get_visible() or not sup.get_text():
        return 1.0
    return sup.get_window_extent(renderer).y0 / fig.bbox.height


def _outside(bb, fig: Figure, tol: float = 0.5) -> bool:
    f = fig.bbox
    return (bb.x0 < f.x0 - tol or bb.x1 > f.x1 + tol or bb.y0 < f.y0 - tol
            or bb.y1 > f.y1 + tol)


def texts_outside(fig: Figure) -> list[str]:
    """The texts and legends of ``fig`` whose window extent leaves the figure (drawn first),
    as ``"<kind> '<text>': extent"`` lines."""
    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    out = []
    for t in _visible_texts(fig):
        bb = t.get_window_extent(renderer)
        if _outside(bb, fig):
            out.append(f"text {t.get_text()[:60]!r}: {bb.extents.round(1).tolist()} in "
                       f"{fig.bbox.extents.round(1).tolist()}")
    for leg in _legends(fig):
        if _outside(leg.get_window_extent(renderer), fig):
            out.append(f"legend: {leg.get_window_extent(renderer).extents.round(1).tolist()}")
    return out
