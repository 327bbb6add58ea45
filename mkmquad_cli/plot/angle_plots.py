"""Joint angles per bout against % of stride: one panel per limb, a colour per anatomical joint,
a line style per bout, the stance of each bout shaded (the limb's mean touchdown to its mean
lift-off, in % of the stride)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.lines import Line2D

from ..core.gait_types import GaitAnalysis
from ..core.text import mpl_escape
from ..gait.stats import circular_mean_sd, mean_sd
from .common import save_figure, styled, subplots

STYLES = ("-", "--", ":", "-.")
JOINT_COLOURS = {"shoulder": "#1f77b4", "hip": "#1f77b4", "elbow": "#d62728",
                 "stifle": "#d62728", "carpus": "#2ca02c", "hock": "#2ca02c",
                 "fetlock (MCP)": "#9467bd", "fetlock (MTP)": "#9467bd"}


def bout_stance(ga: GaitAnalysis, bout: int, limb: str) -> tuple[float, float] | None:
    """Mean stance of ``limb`` in bout ``bout``: (touchdown, lift-off) in % of the stride."""
    b = ga.bouts[bout]
    members = ga.strides[b.first_stride:b.first_stride + b.strides]
    on = [100.0 * ((s.touchdown[limb] - s.start) / (s.end - s.start) % 1.0) for s in members
          if s.touchdown.get(limb) is not None and s.end > s.start]
    duty = [s.duty_factor.get(limb) for s in members]
    m_on, _, n = circular_mean_sd(on)
    m_duty, _, n_d = mean_sd(duty)
    if not n or not n_d or m_on is None:  # (touchdowns that cancel out: no mean phase)
        return None
    return m_on, m_on + 100.0 * m_duty


def _shade_rects(span, y0=0.0, y1=1.0) -> list[np.ndarray]:
    """The stance ``span`` (% of stride, its lift-off may pass 100: wrapped to the start) as
    rectangles from ``y0`` to ``y1`` (axes fraction)."""
    on, off = span
    pieces = [(on, min(off, 100.0))] + ([(0.0, off - 100.0)] if off > 100.0 else [])
    return [np.array([(a, y0), (a, y1), (b, y1), (b, y0)]) for a, b in pieces]


def _band_polygons(x, lo, hi) -> list[np.ndarray]:
    """The band between ``lo`` and ``hi`` as fill_between draws it: a polygon per run of
    finite values."""
    ok = np.isfinite(lo) & np.isfinite(hi)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    return [np.concatenate([np.column_stack([x[a:b], lo[a:b]]),
                            np.column_stack([x[a:b], hi[a:b]])[::-1]])
            for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a > 1]


def _add_polygons(ax, polygons, colours, transform=None) -> None:
    """One collection for many filled polygons (each its own RGBA colour, no edge), drawn in
    order: what one broken_barh or fill_between per polygon drew, at a fraction of the artists
    (fill_between's lone polygon also got a hairline edge of its own colour at lw=0: a band's
    rim was up to 20/255 darker)."""
    from matplotlib.collections import PolyCollection

    if polygons:
        ax.add_collection(PolyCollection(polygons, facecolors=colours, edgecolors="none",
                                         linewidths=0, transform=transform or ax.transData),
                          autolim=transform is None)


@styled
def joint_angle_plot(curves, path: str | Path, ga: GaitAnalysis | None = None,
                     names: dict | None = None, title: str = "") -> bool:
    """Draw the curves; ``names`` maps limb -> joint -> anatomical name. Returns False (and
    writes nothing) when there is no curve to draw."""
    if not any(c.curves.get(k) for c in curves for k in c.curves):
        return False
    names = names or {}
    total = len(curves)
    # A line style per bout: four at most (the longest, in time order), else the lines merge.
    keep = sorted(sorted(range(total), key=lambda i: -curves[i].strides)[:len(STYLES)])
    curves = [curves[i] for i in keep]
    # Left and right limbs of a girdle on one scale (compared at a glance; one y label a row).
    fig, axes = subplots(2, 2, figsize=(12, 7.5), sharex=True, sharey="row")
    fig.subplots_adjust(left=0.07, right=0.98, top=0.91, bottom=0.2, hspace=0.22, wspace=0.06)
    longest = max(range(len(curves)), key=lambda i: curves[i].strides)
    seen_joints: dict[str, str] = {}
    from matplotlib.colors import to_rgba

    for ax, limb in zip(axes.ravel(), ("LF", "RF", "LH", "RH"), strict=True):
        for c_i, c in enumerate(curves):
            # Per bout, in the order they were drawn one artist each: its stance (the longest
            # bout's shaded, a bar at the bottom), then a band per joint, then the lines.
            span = bout_stance(ga, c.bout, limb) if ga is not None else None
            if span is not None:
                shade = _shade_rects(span) if c_i == longest else []
                bar = _shade_rects(span, 0.025 * c_i, 0.02 + 0.025 * c_i)
                _add_polygons(ax, shade + bar, [to_rgba("0.5", 0.12)] * len(shade)
                              + [to_rgba("0.25", 0.55)] * len(bar), ax.get_xaxis_transform())
            bands, colours = [], []
            for j_i, (joint, (mean, sd)) in enumerate(c.curves.get(limb, {}).items()):
                anat = names.get(limb, {}).get(joint, joint)
                colour = JOINT_COLOURS.get(anat, colormaps["tab10"](5 + j_i % 5))
                seen_joints.setdefault(anat, colour)
                x = np.linspace(0, 100, len(mean))
                ax.plot(x, mean, STYLES[c_i % 4], color=colour, lw=1.3)
                pieces = _band_polygons(x, mean - sd, mean + sd)
                bands += pieces
                colours += [to_rgba(colour, 0.12)] * len(pieces)
            _add_polygons(ax, bands, colours)
        ax.set_title(f"{limb} ({'fore' if limb.endswith('F') else 'hind'} limb)", fontsize=9,
                     loc="left")
        if limb.startswith("L"):
            ax.set_ylabel("joint angle (°, 180 = straight)", fontsize=8)
        ax.tick_params(labelsize=8)
        ax.set_xlim(0, 100)
    for ax in axes[-1]:
        ax.set_xlabel("% of stride (from the LH touchdown)")
    handles = [Line2D([], [], color=col, lw=2, label=mpl_escape(j))
               for j, col in seen_joints.items()]
    handles += [Line2D([], [], color="k", ls=STYLES[i % 4], lw=1.2,
                           label=f"bout {c.bout}: {c.gait.replace('_', ' ')} ({c.strides} strides)")
                for i, c in enumerate(curves)]
    from matplotlib.patches import Patch

    handles.append(Patch(facecolor="0.5", alpha=0.25, label=f"stance of bout "
                         f"{curves[longest].bout} (mean); bars at the bottom: each bout's"))
    handles.append(Patch(facecolor="#1f77b4", alpha=0.15, label="band: ± 1 SD over the strides"))
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 0.0))
    part = f" (the {len(curves)} longest of {total} bouts)" if len(curves) < total else ""
    fig.suptitle(title or "Joint angles per bout: mean ± SD over its strides, stance shaded"
                 + part, fontsize=10)
    save_figure(fig, path)
    return True
