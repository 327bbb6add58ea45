"""Shared plotting helpers.

Every figure is laid out once, by the margins its function sets (``fig.subplots_adjust``): no
``tight_layout`` and no ``bbox_inches="tight"`` (each of which measures every text again), so a
figure costs one draw, and a point's position in the image is known (the report's clickable
Hildebrand graph uses it).

What a figure costs (docs/report.md, "What analyze costs"): with matplotlib 3.11's text shaping
each text costs milliseconds, growing with its length, so the figures keep their text to what a
reader needs (units in titles rather than one label per panel, a few ticks). A PNG is drawn once
by Agg, unhinted (``text.hinting: no_hinting``: a quarter less time on every glyph, no visible
loss at the report's 110 dpi) and written as a 256-colour palette PNG (a plot has few colours:
the file is ~3x smaller than RGBA and quicker to compress). Before it is drawn, `lean` takes
out what matplotlib would make or measure without showing it (the same pixels).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib
from matplotlib.figure import Figure

from ..core.errors import MkmquadError
from ..io.atomic import atomic_path
from . import lean

FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
LIMB_COLOURS = {"LF": "#1f77b4", "RF": "#d62728", "LH": "#2ca02c", "RH": "#ff7f0e"}
DPI = 110
#: zlib's level for the PNGs: 3 writes analyze's six figures in ~35 ms of CPU where the
#: default 6 took ~70-90, for files 16% larger (338 kB against 291 kB on the sample).
PNG_LEVEL = 3
#: rcParams in force while a figure is made and drawn (`styled`; not set globally: a notebook
#: keeps its own). A title at a fixed height spares matplotlib measuring every tick label of
#: its axes to place it (nothing sits above the axes' top edge in these figures).
DRAW_RC = {"text.hinting": "no_hinting", "axes.titley": 1.0}


def figure(figsize=None, dpi: float | None = None) -> Figure:
    """A figure of its own, not pyplot's: nothing to register or close, and analyze does not
    import pyplot (~15 ms of CPU); `save_figure` draws it on Agg (`lean.Canvas`)."""
    return Figure(figsize=figsize, dpi=dpi)


def subplots(nrows: int = 1, ncols: int = 1, *, figsize=None, **kwargs):
    """``pyplot.subplots`` on a `figure` of ours: (figure, axes)."""
    fig = figure(figsize)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def _release(fig) -> None:
    """A figure pyplot made (a caller's) closed there; ours are only dropped."""
    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None:
        pyplot.close(fig)


def styled(fn):
    """Make and draw the figure of ``fn`` under `DRAW_RC`."""
    import functools

    @functools.wraps(fn)
    def run(*args, **kwargs):
        with matplotlib.rc_context(DRAW_RC):
            return fn(*args, **kwargs)

    return run


def save_figure(fig, path: str | Path, dpi: int = DPI) -> None:
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FIGURE_SUFFIXES:
        _release(fig)
        raise MkmquadError(f"figure must end in {', '.join(FIGURE_SUFFIXES)}", path)
    try:
        lean.lean_axes(fig)
        with atomic_path(path) as tmp:
            if suffix == ".png":
                _write_png(fig, tmp, dpi)
            else:
                fig.savefig(tmp, format=suffix[1:], dpi=dpi)
    finally:
        _release(fig)


def _write_png(fig, path, dpi: int) -> None:
    """One Agg draw at ``dpi``, then a palette PNG (256 colours, fast octree)."""
    from PIL import Image
    from PIL.PngImagePlugin import PngInfo

    fig.set_dpi(dpi)
    canvas = lean.Canvas(fig)
    canvas.draw()
    w, h = canvas.get_width_height(physical=True)
    # RGBA to RGB by PIL (a third of the time of a numpy copy of the strided channels)
    img = Image.frombuffer("RGBA", (w, h), canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
    img = img.convert("RGB")
    pal = img.quantize(256, method=Image.Quantize.FASTOCTREE)
    # The octree averages each bucket: the background's entry gets its exact colour back.
    colours = pal.getpalette()
    at = 3 * pal.getpixel((0, 0))
    colours[at:at + 3] = img.getpixel((0, 0))
    pal.putpalette(colours)
    info = PngInfo()
    info.add_text("Software", "mkmquad")
    pal.save(path, format="png", pnginfo=info, compress_level=PNG_LEVEL)


def pixel_positions(fig, ax, xs, ys, dpi: int = DPI):
    """Where data points land in the saved image (pixels from its top-left corner)."""
    import numpy as np

    disp = ax.transData.transform(np.column_stack([xs, ys]))
    frac = fig.transFigure.inverted().transform(disp)
    w, h = fig.get_size_inches() * dpi
    return frac[:, 0] * w, (1 - frac[:, 1]) * h
