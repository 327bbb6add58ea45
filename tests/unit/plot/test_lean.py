"""Issue 28: plot.lean draws the same pixels for less work. Judged against matplotlib itself:
the tick labels its own locators and formatter give, and the same figure drawn without lean by
a plain Agg canvas (decoded PNG pixels, every one)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.ticker import AutoLocator, MaxNLocator
from PIL import Image

from mkmquad_cli.plot import common, lean
from mkmquad_cli.plot.common import figure, save_figure, subplots

ROOT = Path(__file__).resolve().parents[3]


def _drawn_labels(axis) -> list[str]:
    """The tick labels matplotlib draws on ``axis``: those of its ticks in view, as set by the
    update a draw makes (get_majorticklabels runs it)."""
    axis.get_majorticklabels()
    lo, hi = sorted(axis.get_view_interval())
    w = hi - lo
    ticks = axis.get_major_ticks(len(axis.get_majorticklocs()))
    return [t.label1.get_text() for t in ticks
            if lo - 1e-10 * w <= t.get_loc() <= hi + 1e-10 * w]


def test_in_view_ticks_are_the_drawn_ones_with_the_same_labels():
    rng = np.random.default_rng(28)
    fig, ax = subplots()
    left_out = 0
    for _ in range(400):
        scale = 10.0 ** rng.uniform(-4, 5)
        a = rng.uniform(-2, 2) * scale
        b = a + abs(rng.normal()) * scale * 10 ** rng.uniform(-3, 1) + 1e-12 * scale
        for inner in (AutoLocator(), MaxNLocator(4)):
            ax.set_ylim(a, b)
            ax.yaxis.set_major_locator(inner)
            full = inner()
            plain = _drawn_labels(ax.yaxis)
            ax.yaxis.set_major_locator(lean.InViewLocator(inner))
            kept = ax.yaxis.get_major_locator()()
            left_out += len(full) - len(kept)
            assert ((kept >= min(a, b) - 1e-6 * abs(b - a))
                    & (kept <= max(a, b) + 1e-6 * abs(b - a))).all()
            assert _drawn_labels(ax.yaxis) == plain, (a, b)
    assert left_out > 400  # the ticks past the view's ends, about one at each


def _figure():
    """Shared axes, a log axis, a colorbar, axes with and without labels, a legend."""
    fig, axes = subplots(2, 2, figsize=(7, 4.5), sharex="col")
    t = np.linspace(0, 9.3, 400)
    axes[0, 0].plot(t, np.sin(t) * 37.0, label="sine")
    axes[1, 0].plot(t, np.cos(t) * 0.012, label="cosine")
    axes[1, 0].set_xlabel("time (s)")
    axes[0, 1].loglog(t[1:], t[1:] ** 2.3)
    axes[0, 1].set_ylabel("power")
    axes[1, 1].scatter(t[::20], np.sqrt(t[::20]) + 1e4, c=t[::20])
    axes[1, 1].set_title("an offset axis", fontsize=9, loc="left")
    fig.colorbar(ScalarMappable(Normalize(0, 9.3)), ax=axes[:, 1])
    fig.legend(loc="lower center", ncol=2, fontsize=7)
    fig.suptitle("lean or not: the same pixels")
    return fig


def _pixels(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"))


def test_a_figure_saved_lean_has_the_pixels_of_a_plain_draw(tmp_path, monkeypatch):
    save_figure(_figure(), tmp_path / "lean.png")
    monkeypatch.setattr(lean, "lean_axes", lambda fig: None)
    monkeypatch.setattr(lean, "Canvas", FigureCanvasAgg)
    save_figure(_figure(), tmp_path / "plain.png")
    assert np.array_equal(_pixels(tmp_path / "lean.png"), _pixels(tmp_path / "plain.png"))


@pytest.mark.slow
def test_analyzes_figures_have_the_pixels_of_plain_draws(tmp_path, monkeypatch):
    """Every figure of analyze on the sample (six: shared axes, a colorbar, legends of 35
    entries, log-free but offset-prone ticks)."""
    from mkmquad_cli.detect.limb_map import find_limb_map
    from mkmquad_cli.io.tracks import TrackOptions
    from mkmquad_cli.pipelines.analyze import run_analyze
    from mkmquad_cli.pipelines.load import load

    src = load(ROOT / "sample_data" / "dog_D1_009_pace_trot.bvh", TrackOptions(), None)
    lm = find_limb_map(src.points)
    run_analyze(src, lm, tmp_path / "lean", formats=("md",))
    monkeypatch.setattr(lean, "lean_axes", lambda fig: None)
    monkeypatch.setattr(lean, "Canvas", FigureCanvasAgg)
    run_analyze(src, lm, tmp_path / "plain", formats=("md",))
    drawn = sorted(p.name for p in (tmp_path / "lean").glob("*.png"))
    assert len(drawn) == 6
    for name in drawn:
        assert np.array_equal(_pixels(tmp_path / "lean" / name),
                              _pixels(tmp_path / "plain" / name)), name


def test_font_height_metrics_are_matplotlibs_own():
    """The hook's answer is what Text._get_layout reads from the font without it."""
    from matplotlib.font_manager import FontProperties

    fig = figure(dpi=common.DPI)
    renderer = lean.Canvas(fig).get_renderer()
    for size in (7, 8, 10):
        ascent, descent, gap = renderer._get_font_height_metrics(FontProperties(size=size))
        text = fig.text(0, 0, "Hg", fontsize=size)
        plain = FigureCanvasAgg(fig).get_renderer()
        assert not hasattr(plain, "_get_font_height_metrics")
        box_lean = text.get_window_extent(renderer)
        box_plain = text.get_window_extent(plain)
        assert box_lean.bounds == pytest.approx(box_plain.bounds, abs=0)
        assert ascent > 0 and descent > 0 and gap >= 0


def test_text_measures_are_aggs_own_across_figures_and_fonts():
    """A string measured once per process gives what a plain Agg renderer measures, at other
    sizes, dpis and hinting, and follows the font rcParams resolve now (not the one cached)."""
    import matplotlib
    from matplotlib.backends.backend_agg import RendererAgg
    from matplotlib.font_manager import FontProperties

    strings = ["0", "time (s)", "LF — point LeftHand_end", "−0.06", "β < 50 %"]
    for dpi in (72, common.DPI):
        for hinting in ("no_hinting", "default"):
            with matplotlib.rc_context({"text.hinting": hinting}):
                for size in (7, 9):
                    prop = FontProperties(size=size)
                    for s in strings:
                        ours = [lean.Renderer(50, 50, dpi).get_text_width_height_descent(
                            s, prop, False) for _ in range(2)]  # measured, then cached
                        plain = RendererAgg(50, 50, dpi).get_text_width_height_descent(
                            s, prop, False)
                        assert ours[0] == ours[1] == plain, (s, dpi, hinting, size)
    prop = FontProperties(family="sans-serif", size=9)
    wide = lean.Renderer(50, 50, 100).get_text_width_height_descent("mmmm", prop, False)
    with matplotlib.rc_context({"font.sans-serif": ["DejaVu Sans Mono"]}):
        mono = lean.Renderer(50, 50, 100).get_text_width_height_descent("mmmm", prop, False)
        assert mono == RendererAgg(50, 50, 100).get_text_width_height_descent("mmmm", prop,
                                                                               False)
    assert mono != wide


def test_a_pyplot_figure_saved_is_closed_there_and_looks_the_same(tmp_path):
    """save_figure takes a caller's pyplot figure too: drawn as one of ours, then closed."""
    import matplotlib.pyplot as plt

    def draw(fig):
        ax = fig.add_subplot()
        ax.plot([0, 1, 3], [2, 0, 1], label="a line")
        ax.set_title("the same either way", fontsize=9)
        ax.legend()

    theirs = plt.figure(figsize=(4, 3))
    draw(theirs)
    save_figure(theirs, tmp_path / "pyplot.png")
    assert not plt.fignum_exists(theirs.number)
    ours = figure(figsize=(4, 3))
    draw(ours)
    save_figure(ours, tmp_path / "ours.png")
    assert np.array_equal(_pixels(tmp_path / "pyplot.png"), _pixels(tmp_path / "ours.png"))
