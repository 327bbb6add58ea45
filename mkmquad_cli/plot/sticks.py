"""Stick figures: a motion drawn as side-view skeletons over one stride or more, one row per body
(source above, retargeted below), feet in support drawn filled — how a person checks that a
retargeted clip is the same gait on another animal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D

from ..core.limbs import LIMBS
from ..core.text import mpl_escape
from .common import LIMB_COLOURS, save_figure, styled, subplots


def _side_axes(pos: np.ndarray, up=None) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal direction of travel (else x) and up (``up``, default y)."""
    up = np.array([0.0, 1.0, 0.0]) if up is None else np.asarray(up, float)
    travel = pos[-1].mean(0) - pos[0].mean(0)
    travel -= travel.dot(up) * up
    if np.linalg.norm(travel) < 1e-9:
        travel = np.array([1.0, 0.0, 0.0])
    return travel / np.linalg.norm(travel), up


def _round_length(x: float) -> float:
    """1, 2 or 5 times a power of ten, at most ``x``: a scale bar's length."""
    if not (x > 0 and np.isfinite(x)):
        return 1.0
    e = 10.0 ** np.floor(np.log10(x))
    return float(max(m * e for m in (1, 2, 5) if m * e <= x))


@styled
def stick_figures(bodies: list[tuple[str, np.ndarray, np.ndarray, dict]], path: str | Path,
                  frames, support: np.ndarray | None = None, units: str = "",
                  up=None, fps: float | None = None) -> None:
    """``bodies``: (title, positions (F, P, 3), parents (P,), legs {limb: [point indices]}).
    Draws the given ``frames`` of each body side by side, in its own units; ``frames`` is one
    array for every body or a list of one array per body, ``support`` (F, 4) likewise. The
    poses are spaced apart, so the horizontal axis carries no coordinate: under each pose its
    time (with ``fps``, else its frame) and how far the body has travelled since the first one,
    and a scale bar gives the size."""
    per_body = isinstance(frames, list)
    fig, axes = subplots(len(bodies), 1, figsize=(14, 2.4 * len(bodies) + 0.9),
                         squeeze=False)
    fig.subplots_adjust(left=0.06, right=0.99, top=1 - 0.55 / (2.4 * len(bodies) + 0.9),
                        bottom=0.75 / (2.4 * len(bodies) + 0.9), hspace=0.5)
    unit = f" ({units})" if units else ""
    for b_i, (ax, (title, pos, parents, legs)) in enumerate(zip(axes[:, 0], bodies, strict=True)):
        frames_b = frames[b_i] if per_body else frames
        fwd, up_v = _side_axes(pos, up)
        leg_of = {i: k for k, idx in legs.items() for i in idx}
        extent = np.ptp(pos[frames_b[0]] @ fwd)
        segs: dict[str, list] = {}
        tips: dict[tuple[str, bool], list] = {}
        sup_b = support[b_i] if isinstance(support, list) else support
        floor = min(float(np.nanmin(pos[f] @ up_v)) for f in frames_b)
        for n, f in enumerate(frames_b):
            p = pos[f]
            # Frames side by side, each centred on its root (travel removed, written below).
            xs, ys = p @ fwd - p[0] @ fwd + n * 1.25 * extent, p @ up_v
            travel = float((p[0] - pos[frames_b[0]][0]) @ fwd)
            when = f"{(f - frames_b[0]) / fps:.2f} s" if fps else f"frame {f}"
            ax.text(float(np.nanmean(xs)), floor - 0.04 * extent, f"{when}\n{travel:+.3g} {units}",
                    ha="center", va="top", fontsize=6, color="0.3")
            for i, par in enumerate(parents):
                if par < 0:
                    continue
                k = leg_of.get(i) if i in leg_of and par in leg_of else None
                segs.setdefault(k or "body", []).append([(xs[par], ys[par]), (xs[i], ys[i])])
            if sup_b is not None:
                for j, k in enumerate(LIMBS):
                    tip = legs[k][-1]
                    tips.setdefault((k, bool(sup_b[f, j] == 1)), []).append((xs[tip], ys[tip]))
        # One collection per colour: a figure of many poses stays one draw call per limb.
        for k, lines in segs.items():
            ax.add_collection(LineCollection(lines, colors=LIMB_COLOURS.get(k, "0.35"),
                                             linewidths=1.2, capstyle="round"))
        for (k, down), xy in tips.items():
            xy = np.asarray(xy)
            ax.plot(xy[:, 0], xy[:, 1], "o", ms=4, ls="", color=LIMB_COLOURS[k],
                    mfc=LIMB_COLOURS[k] if down else "white")
        bar = _round_length(0.5 * extent)
        ax.plot([0, bar], [floor - 0.45 * extent] * 2, color="0.2", lw=2, solid_capstyle="butt")
        ax.text(bar / 2, floor - 0.5 * extent, f"{bar:g} {units}", ha="center", va="top",
                fontsize=7)
        ax.autoscale_view()
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(mpl_escape(title), fontsize=9, loc="left")
        ax.set_xticks([])
        ax.set_xlabel("poses left to right, each centred on its root: under each, its time and "
                      "the distance travelled since the first (the bar gives the scale)",
                      fontsize=7)
        ax.set_ylabel(f"up{unit}", fontsize=7)
        ax.tick_params(labelsize=7)
    handles = [Line2D([], [], color=LIMB_COLOURS[k], lw=1.5, label=k) for k in LIMBS]
    handles += [Line2D([], [], color="0.35", lw=1.2, label="body"),
                Line2D([], [], ls="", marker="o", ms=5, color="0.3", label="foot in support"),
                Line2D([], [], ls="", marker="o", ms=5, color="0.3", mfc="white",
                           label="foot in swing")]
    fig.legend(handles=handles, loc="lower center", ncol=7, fontsize=8, frameon=False)
    fig.suptitle("Side view, poses left to right (travel removed); filled feet are in support",
                 fontsize=9)
    save_figure(fig, path)
