"""The same picture for less work: what a figure's draw repeats or makes without showing it.

matplotlib builds every tick (three lines and two texts) in Python, also the one past each end
of the view that its locators give and the axis then leaves out (`InViewLocator`); it measures
the tick labels of an axis without a label to place the label (`lean_axes`); and with
matplotlib >= 3.11 each text measured reads two tables of its font file's header for the
font's ascent and descent (`Canvas`: once per font and size), and each figure's renderer
measures again the strings the figures before it measured (`Renderer`: once per process). Each
changes no pixel (tested on analyze's figures: tests/unit/plot/test_lean.py).
"""

from __future__ import annotations

import functools

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
from matplotlib.ticker import Locator, NullLocator


def lean_axes(fig) -> None:
    """Every axis of ``fig`` makes only the ticks it draws; one without a label is not measured
    to place it (nothing is drawn there)."""
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            locator = axis.get_major_locator()
            if not isinstance(locator, (InViewLocator, NullLocator)):
                axis.set_major_locator(InViewLocator(locator))  # shared axes: once for all
            if not axis.label.get_text():
                axis.set_label_coords(0.0, 0.0)


class InViewLocator(Locator):
    """``inner``'s ticks within the axis' view: the ones matplotlib draws. The formatter sees
    only these; ScalarFormatter's labels and offset are the same (its offset is found from the
    ticks in view, its decimals from their spacing: checked on 40,000 random views)."""

    #: Within the view as matplotlib decides it (1e-10 of the view's width, in the scale's
    #: coordinates), with room to spare: a tick kept too many is left out by the axis.
    SLACK = 1e-6

    def __init__(self, inner: Locator):
        self.inner = inner

    def set_axis(self, axis):
        super().set_axis(axis)
        self.inner.set_axis(axis)

    def __call__(self):
        locs = np.asarray(self.inner(), float)
        scale = self.axis.get_transform()
        lo, hi = sorted(scale.transform(np.sort(self.axis.get_view_interval())))
        slack = self.SLACK * (hi - lo)
        with np.errstate(invalid="ignore", divide="ignore"):
            at = scale.transform(locs)
        return locs[(at >= lo - slack) & (at <= hi + slack)]

    # autoscaling and colorbars ask the locator itself
    def tick_values(self, vmin, vmax):
        return self.inner.tick_values(vmin, vmax)

    def nonsingular(self, v0, v1):
        return self.inner.nonsingular(v0, v1)

    def view_limits(self, vmin, vmax):
        return self.inner.view_limits(vmin, vmax)

    def set_params(self, **kwargs):
        self.inner.set_params(**kwargs)


class Renderer(RendererAgg):
    """Agg's renderer, answering the hook through which matplotlib's text layout asks a
    renderer for a font's ascent, descent and line gap (its PDF and PS renderers answer it;
    without an answer each text measured reads them from the font's tables again), and
    measuring a plain string once per process: matplotlib caches a measure per renderer, and
    each figure has its own ("0", "time (s)", "LF" again in the next figure)."""

    def _get_font_height_metrics(self, prop):
        return _height_metrics(prop.copy(), self.dpi)

    def get_text_width_height_descent(self, s, prop, ismath):
        if ismath:  # mathtext and TeX measured as Agg does
            return super().get_text_width_height_descent(s, prop, ismath)
        from matplotlib.font_manager import fontManager

        # what Agg's measure depends on: the string, the font files (as rcParams resolve the
        # family now), the size, the dpi, the hinting and kerning
        key = (s, tuple(fontManager._find_fonts_by_props(prop)), prop.get_size_in_points(),
               self.dpi, matplotlib.rcParams["text.hinting"],
               matplotlib.rcParams["text.kerning_factor"])
        hit = _MEASURED.get(key)
        if hit is None:
            if len(_MEASURED) >= MEASURED_MAX:
                _MEASURED.clear()
            hit = _MEASURED[key] = super().get_text_width_height_descent(s, prop, ismath)
        return hit


#: Plain strings measured by `Renderer` (width, height, descent in pixels), by what the
#: measure depends on; emptied when full.
_MEASURED: dict = {}
MEASURED_MAX = 4096


@functools.lru_cache(maxsize=64)
def _height_metrics(prop, dpi: float):
    """What `matplotlib.text.Text._get_layout` reads from the font (OS/2, else hhea) for
    ``prop`` at ``dpi``, in pixels: (ascent, descent, line gap), Nones for neither table."""
    from matplotlib.font_manager import fontManager, get_font

    font = get_font(fontManager._find_fonts_by_props(prop))
    for name, gap, ascent, descent in (("OS/2", "sTypoLineGap", "sTypoAscender",
                                        "sTypoDescender"),
                                       ("hhea", "lineGap", "ascent", "descent")):
        table = font.get_sfnt_table(name)
        if table is not None:
            scale = prop.get_size_in_points() * dpi / 72 / font.get_sfnt_table("head")["unitsPerEm"]
            return table[ascent] * scale, -table[descent] * scale, table[gap] * scale
    return None, None, None


class Canvas(FigureCanvasAgg):
    """An Agg canvas drawing with `Renderer` (FigureCanvasAgg.get_renderer, its class
    changed)."""

    def get_renderer(self):
        w, h = self.get_width_height(physical=True)
        key = w, h, self.figure.dpi
        if self._lastKey != key:
            self.renderer = Renderer(w, h, self.figure.dpi)
            self._lastKey = key
        return self.renderer
