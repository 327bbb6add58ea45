"""Gait diagrams: the footfall diagram, the Hildebrand gait graph and the support-pattern strip
(GAITS.md "Diagrams"). Joint angles are in `angle_plots`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.lines import Line2D

from ..core.gait_types import STATE_BITS, GaitAnalysis, state_name, support_states
from .angle_plots import joint_angle_plot
from .common import LIMB_COLOURS, figure, pixel_positions, save_figure, styled, subplots

__all__ = ["footfall_diagram", "gait_graph", "support_strip", "joint_angle_plot",
           "STATE_COLOURS"]

DEFAULT_ORDER = ("LH", "LF", "RF", "RH")
GAIT_COLOURS = {
    "walk": "#4c72b0", "amble": "#64b5cd", "pace": "#dd8452", "trot": "#55a868",
    "canter": "#c44e52", "transverse_gallop": "#8172b3", "rotary_gallop": "#937860",
    "half_bound": "#da8bc3", "bound": "#8c8c8c", "pronk": "#ccb974", None: "#bbbbbb",
}
TRANSITION_COLOUR = "#ffcc00"


def _mask(*limbs: str) -> int:
    return sum(STATE_BITS[k] for k in limbs)


#: The 16 support states, grouped by the number of feet down: one hue family per number (one
#: foot yellows, two feet blue/green/purple by pair — diagonal, lateral, girdle —, three feet
#: reds, four dark grey), the two members of a pair light and dark so neighbours differ.
STATE_COLOURS = {
    0: "#ffffff",
    _mask("LF"): "#fff3a0", _mask("RF"): "#f7d046", _mask("LH"): "#e8a33d", _mask("RH"): "#b8752a",
    _mask("LF", "RH"): "#9ecae1", _mask("RF", "LH"): "#2f6fb0",
    _mask("LF", "LH"): "#a1d99b", _mask("RF", "RH"): "#2e8b3e",
    _mask("LF", "RF"): "#cbb5e0", _mask("LH", "RH"): "#6a4c9c",
    _mask("RF", "LH", "RH"): "#f6b0b0", _mask("LF", "LH", "RH"): "#e06060",
    _mask("LF", "RF", "RH"): "#b22a2a", _mask("LF", "RF", "LH"): "#701818",
    _mask("LF", "RF", "LH", "RH"): "#404040",
}
PAIR_NAMES = {_mask("LF", "RH"): "diagonal", _mask("RF", "LH"): "diagonal",
              _mask("LF", "LH"): "lateral", _mask("RF", "RH"): "lateral",
              _mask("LF", "RF"): "fore pair", _mask("LH", "RH"): "hind pair"}


@styled
def footfall_diagram(intervals: dict, fps: float, path: str | Path, ga: GaitAnalysis | None = None,
                     order: tuple[str, ...] = DEFAULT_ORDER, title: str = "",
                     unknown: dict | None = None, window_s: float = 40.0) -> None:
    """One bar per limb over time, filled in stance; bouts along the top, transitions banded,
    strides numbered along the bottom (the numbers of the stride table). A clip longer than 1.5
    ``window_s`` is shown over ``window_s`` from its first stride (bars would merge), and the
    title says so."""
    from matplotlib.patches import Patch

    end_s = max((b for ivs in intervals.values() for _, b in ivs), default=0) / fps
    t0, t1 = 0.0, end_s
    if end_s > 1.5 * window_s:
        t0 = ga.strides[0].start / fps if ga is not None and ga.strides else 0.0
        t1 = t0 + window_s
    intervals = {k: [(a, b) for a, b in ivs if b / fps >= t0 and a / fps <= t1]
                 for k, ivs in intervals.items()}
    fig, ax = subplots(figsize=(14, 0.55 * len(order) + 2.0))
    fig.subplots_adjust(left=0.05, right=0.8, top=0.9, bottom=0.2)
    for row, limb in enumerate(order):
        y = len(order) - 1 - row
        bars = [(a / fps, (b - a) / fps) for a, b in intervals.get(limb, [])]
        ax.broken_barh(bars, (y - 0.35, 0.7), facecolors=LIMB_COLOURS[limb], edgecolor="none",
                       zorder=2)
        gaps = [(a / fps, (b - a) / fps) for a, b in (unknown or {}).get(limb, [])]
        if gaps:
            ax.broken_barh(gaps, (y - 0.35, 0.7), facecolors="none", edgecolor="0.4",
                           hatch="////", lw=0)
    ax.set_yticks(range(len(order)))
    ax.set_yticklabels(list(reversed(order)))
    ax.set_xlabel("time (s)")
    handles = [Patch(facecolor=LIMB_COLOURS[k], label=f"{k} in support") for k in order]
    if unknown and any(unknown.values()):
        handles.append(Patch(facecolor="none", edgecolor="0.4", hatch="////",
                             label="unknown (not tracked)"))
    top = len(order) - 0.45
    if ga is not None:
        bouts = [b for b in ga.bouts if b.end / fps >= t0 and b.start / fps <= t1]
        transitions = [t for t in ga.transitions if t["end"] / fps >= t0 and t["start"] / fps <= t1]
        for b in bouts:
            ax.broken_barh([(b.start / fps, (b.end - b.start) / fps)], (top + 0.05, 0.3),
                           facecolors=GAIT_COLOURS.get(b.gait, "#999999"))
            mid = (max(b.start / fps, t0) + min(b.end / fps, t1)) / 2
            ax.text(mid, top + 0.2, b.gait.replace("_", " "), clip_on=True,
                    ha="center", va="center", fontsize=8, color="white", weight="bold")
        for t in transitions:
            # behind the bars: the band shows between them, the limbs keep their colours
            ax.axvspan(t["start"] / fps, t["end"] / fps, color=TRANSITION_COLOUR, alpha=0.3, lw=0,
                       zorder=0.5)
        if transitions:
            handles.append(Patch(facecolor=TRANSITION_COLOUR, alpha=0.3,
                                 label="transition between bouts"))
        for g in dict.fromkeys(b.gait for b in bouts):
            handles.append(Patch(facecolor=GAIT_COLOURS.get(g, "#999999"),
                                 label=f"bout: {g.replace('_', ' ')}"))
        shown = [(i, s) for i, s in enumerate(ga.strides) if s.end / fps >= t0 and s.start / fps <= t1]
        starts = [s.start / fps for _, s in shown]
        if starts:
            ax.vlines(starts + [shown[-1][1].end / fps], -0.6, top, color="0.55", lw=0.5,
                      ls=(0, (2, 3)))
            every = max(1, -(-len(shown) // 60))  # at most ~60 numbers stay readable
            for i, s in shown[::every]:
                ax.text((s.start + s.end) / 2 / fps, -0.55, str(i), ha="center",
                        va="bottom", fontsize=7, color="0.25", clip_on=True)
            handles.append(Line2D([], [], color="0.55", lw=0.5, ls=(0, (2, 3)),
                                      label="stride bounds, stride numbers"))
    ax.set_ylim(-0.6, top + 0.4)
    pad = 0.01 * (t1 - t0)
    ax.set_xlim(t0 - pad, t1 + pad)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
              frameon=False)
    part = (f"; {t0:.0f}–{t1:.0f} s of {end_s:.0f} s shown (the viewer plays it all)"
            if t1 < end_s else "")
    ax.set_title(title or f"Footfall diagram: stance filled, limbs {' '.join(order)} top to "
                 f"bottom{part}", fontsize=10, loc="left")
    ax.grid(axis="x", alpha=0.3)
    save_figure(fig, path)


@styled
def gait_graph(ga: GaitAnalysis, path: str | Path, title: str = "") -> list[tuple[int, float, float]]:
    """Hildebrand's gait graph: x = hind duty factor β (%), y = limb phase D (%), one point per
    stride numbered as in the stride table (filled: steady; open: unsteady); lines at β = 50 and
    D = 25/50/75, Cartmill et al.'s lines. Returns (stride, x, y) of each point in image pixels."""
    fig = figure(figsize=(11.5, 7))
    ax = fig.add_axes((0.07, 0.12, 0.56, 0.77))
    beta = np.linspace(0, 100, 201)
    ax.plot(beta, beta, color="0.5", lw=0.8, ls="--", label="Cartmill optimum DSDC: D = β")
    ax.plot(beta, beta - 50, color="0.5", lw=0.8, ls=":", label="LSLC: D = β − 50")
    ax.plot(beta, 100 - beta, color="0.5", lw=0.8, ls="-.", label="LSDC: D = 100 − β (fore)")
    ax.axvline(50, color="k", lw=0.8)
    for d in (25, 50, 75):
        ax.axhline(d, color="k", lw=0.5, alpha=0.6)
    for x in (25, 75):
        for y, text in ((12.5, "LSLC"), (37.5, "LSDC"), (62.5, "DSDC"), (87.5, "DSLC")):
            ax.text(x, y, text, color="0.55", fontsize=9, ha="center", va="center", zorder=1)
    ax.text(25, 101, "running (β < 50 %)", ha="center", va="bottom", fontsize=8, color="0.3")
    ax.text(75, 101, "walking (β > 50 %)", ha="center", va="bottom", fontsize=8, color="0.3")
    ax.text(50, -9, "LS/DS: lateral/diagonal sequence; LC/DC: lateral/diagonal couplets",
            ha="center", va="top", fontsize=7, color="0.45")
    known = [(i, s) for i, s in enumerate(ga.strides)
             if s.limb_phase is not None and s.duty_hind is not None]
    cmap = colormaps["viridis"]
    n = max(len(ga.strides) - 1, 1)
    markers = dict(zip(GAIT_COLOURS, "osD^vP<X*>h", strict=False))
    idx = np.array([i for i, _ in known], int)
    xy = np.array([(s.duty_hind, s.limb_phase) for _, s in known], float).reshape(-1, 2)
    # One scatter per (gait, steady): a thousand strides stay a handful of artists.
    groups: dict[tuple, list[int]] = {}
    for j, (_, s) in enumerate(known):
        groups.setdefault((s.gait, s.steady), []).append(j)
    for (gait, steady), js in groups.items():
        colours = cmap(idx[js] / n)
        label = (gait or "unclassified").replace("_", " ") + ("" if steady else
                                                               " (unsteady: open)")
        ax.scatter(xy[js, 0], xy[js, 1], s=48, marker=markers.get(gait, "o"),
                   c=colours if steady else "white", edgecolors="k" if steady else colours,
                   linewidths=0.5 if steady else 1.6, label=label, zorder=3)
    # Numbers where they can be read: no other point within 2.5 % of the graph (at most 80).
    for j in isolated_points(xy, 2.5)[:80]:
        ax.annotate(str(idx[j]), tuple(xy[j]), xytext=(4, 4), textcoords="offset points",
                    fontsize=7, zorder=4)
    placed = [(int(i), float(x), float(y)) for i, (x, y) in zip(idx, xy, strict=True)]
    if known:
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize

        cb = fig.colorbar(ScalarMappable(Normalize(0, n), cmap),
                          cax=fig.add_axes((0.66, 0.12, 0.015, 0.77)))
        cb.set_label("stride number (time order)", fontsize=8)
        cb.ax.tick_params(labelsize=7)
    ax.set_xlim(0, 100)
    ax.set_ylim(0, 100)
    ax.set_xlabel("hind duty factor β (% of stride)")
    ax.set_ylabel("limb phase D (% of stride)")
    ax.set_title(title or "Hildebrand gait graph: one point per stride, numbered as in the table",
                 fontsize=10, pad=18)
    leg = ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.73, 0.89), frameon=False,
                    bbox_transform=fig.transFigure,
                    title="marker: gait; colour: time", title_fontsize=7)
    from matplotlib.collections import Collection

    marks = [h for h in leg.legend_handles if isinstance(h, Collection)]  # not the lines
    for h, (_, steady) in zip(marks, groups, strict=False):
        if steady:  # the marker's shape in grey: its colour is the time, not the gait
            h.set_facecolor("0.6")
    pts = []
    if placed:
        px, py = pixel_positions(fig, ax, [p[1] for p in placed], [p[2] for p in placed])
        pts = [(p[0], float(x), float(y)) for p, x, y in zip(placed, px, py, strict=True)]
    save_figure(fig, path)
    return pts


def isolated_points(xy: np.ndarray, radius: float) -> np.ndarray:
    """Indices of the points of ``xy`` (n, 2) with no other point within ``radius``, in order.
    Linear in n: points are hashed to cells of side radius/√2, so two points in one cell are
    neighbours; a point alone in its cell is compared with the points of the 5 x 5 cells
    around it only (each crowded cell is met by at most 24 such points)."""
    n = len(xy)
    if n < 2:
        return np.arange(n)
    cell = np.floor(xy / (radius / np.sqrt(2.0))).astype(np.int64)
    keys, inverse, counts = np.unique(cell, axis=0, return_inverse=True, return_counts=True)
    order = np.argsort(inverse.ravel(), kind="stable")
    starts = np.concatenate([[0], np.cumsum(counts)])
    lookup = {(int(k[0]), int(k[1])): c for c, k in enumerate(keys)}
    alone = []
    for c in np.flatnonzero(counts == 1):
        i = order[starts[c]]
        kx, ky = int(keys[c][0]), int(keys[c][1])
        near = [order[starts[d]:starts[d + 1]] for d in (lookup.get((kx + a, ky + b))
                for a in range(-2, 3) for b in range(-2, 3) if a or b) if d is not None]
        if not near or np.hypot(*(xy[np.concatenate(near)] - xy[i]).T).min() > radius:
            alone.append(i)
    return np.sort(np.array(alone, int))


@styled
def support_strip(intervals: dict, fps: float, n_frames: int, path: str | Path,
                  title: str = "") -> None:
    """The sequence of support states over time, in a palette grouped by the number of feet
    down, the count of feet down above it, and a legend of all 16 states (time in each)."""
    from matplotlib.patches import Patch

    states = support_states(intervals, n_frames)
    counts = np.bincount(states, minlength=16)
    feet = np.array([bin(m).count("1") for m in range(16)])
    fig, (cax, ax) = subplots(2, 1, figsize=(14, 4.3), sharex=True,
                              gridspec_kw={"height_ratios": [0.8, 1]})
    fig.subplots_adjust(left=0.05, right=0.99, top=0.92, bottom=0.39, hspace=0.08)
    change = np.flatnonzero(np.diff(states)) + 1
    starts = np.concatenate([[0], change]).astype(int)
    ends = np.concatenate([change, [n_frames]]).astype(int)
    for m in np.unique(states):
        sel = states[starts] == m
        ax.broken_barh([(a / fps, (b - a) / fps) for a, b in zip(starts[sel], ends[sel],
                                                                  strict=True)],
                       (0, 1), facecolors=STATE_COLOURS[int(m)], lw=0)
    ax.set_xlim(0, n_frames / fps)
    ax.set_ylim(0, 1)
    ax.set_yticks([])
    ax.set_xlabel("time (s)")
    runs = feet[states[starts]] if n_frames else np.zeros(1, int)  # a step per run of a state
    cax.plot(np.append(starts, n_frames) / fps, np.append(runs, runs[-1]), color="k", lw=0.9,
             drawstyle="steps-post")
    cax.set_ylim(-0.3, 4.3)
    cax.set_yticks(range(5))
    cax.set_ylabel("feet down", fontsize=8)
    cax.tick_params(labelsize=7)
    cax.grid(axis="y", alpha=0.3)
    # Legend: one column per number of feet down, headed, with each state's share of the clip
    # (column-major fill, padded to 7 rows).
    handles, labels = [], []
    blank = Patch(facecolor="none", edgecolor="none")
    for n in range(5):
        group = [m for m in range(16) if feet[m] == n]
        handles.append(blank)
        labels.append(f"{n} {'foot' if n == 1 else 'feet'} down")
        for m in group:
            handles.append(Patch(facecolor=STATE_COLOURS[m], edgecolor="0.3", lw=0.4))
            name = "suspension (none)" if m == 0 else state_name(m)
            pair = f", {PAIR_NAMES[m]}" if m in PAIR_NAMES else ""
            labels.append(f"{name}{pair}: {counts[m] / max(n_frames, 1):.0%}")
        handles += [blank] * (6 - len(group))
        labels += [""] * (6 - len(group))
    fig.legend(handles, labels, ncol=5, fontsize=7, loc="lower center",
               bbox_to_anchor=(0.5, 0.0), frameon=False, columnspacing=3)
    cax.set_title(title or "Support-pattern strip: which feet are down, frame by frame",
                  fontsize=10, loc="left")
    save_figure(fig, path)
