"""Gait diagrams: the footfall diagram, the Hildebrand gait graph and the support-pattern strip
(GAITS.md "Diagrams")."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.gait_types import GaitAnalysis, state_name, support_states
from .common import LIMB_COLOURS, plt, save_figure

DEFAULT_ORDER = ("LH", "LF", "RF", "RH")
GAIT_COLOURS = {
    "walk": "#4c72b0", "amble": "#64b5cd", "pace": "#dd8452", "trot": "#55a868",
    "canter": "#c44e52", "transverse_gallop": "#8172b3", "rotary_gallop": "#937860",
    "half_bound": "#da8bc3", "bound": "#8c8c8c", "pronk": "#ccb974", None: "#bbbbbb",
}


def footfall_diagram(intervals: dict, fps: float, path: str | Path, ga: GaitAnalysis | None = None,
                     order: tuple[str, ...] = DEFAULT_ORDER, title: str = "") -> None:
    """One bar per limb over time, filled in stance; bouts labelled along the top."""
    fig, ax = plt.subplots(figsize=(14, 0.6 * len(order) + 1.6))
    for row, limb in enumerate(order):
        y = len(order) - 1 - row
        bars = [(a / fps, (b - a) / fps) for a, b in intervals.get(limb, [])]
        ax.broken_barh(bars, (y - 0.35, 0.7), facecolors=LIMB_COLOURS[limb], edgecolor="none")
    ax.set_yticks(range(len(order)))
    ax.set_yticklabels(list(reversed(order)))
    ax.set_xlabel("time (s)")
    if ga is not None:
        for b in ga.bouts:
            ax.axvspan(b.start / fps, b.end / fps, ymin=0.97, ymax=1.0,
                       color=GAIT_COLOURS.get(b.gait, "#999999"))
            ax.text((b.start + b.end) / 2 / fps, len(order) - 0.35, b.gait.replace("_", " "),
                    ha="center", va="bottom", fontsize=8)
        for t in ga.transitions:
            ax.axvspan(t["start"] / fps, t["end"] / fps, color="#ffcc00", alpha=0.25, lw=0)
    ax.set_ylim(-0.6, len(order) + 0.1)
    ax.set_title(title or f"Footfall diagram (stance filled; order {' '.join(order)} top to bottom)",
                 fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


def gait_graph(ga: GaitAnalysis, path: str | Path, title: str = "") -> None:
    """Hildebrand's gait graph: x = hind duty factor (%), y = limb phase D (%), one point per
    steady stride; lines at β = 50 and D = 25/50/75 and Cartmill et al.'s optimum lines."""
    fig, ax = plt.subplots(figsize=(9, 6.5))
    beta = np.linspace(0, 100, 201)
    ax.plot(beta, beta, color="0.5", lw=0.8, ls="--", label="Cartmill optimum DSDC: D = β")
    ax.plot(beta, beta - 50, color="0.5", lw=0.8, ls=":", label="LSLC: D = β − 50")
    ax.plot(beta, 100 - beta, color="0.5", lw=0.8, ls="-.", label="LSDC: D = 100 − β (fore)")
    ax.axvline(50, color="k", lw=0.8)
    for d in (25, 50, 75):
        ax.axhline(d, color="k", lw=0.5, alpha=0.6)
    seen = set()
    for s in ga.strides:
        if not s.steady or s.limb_phase is None or s.duty_hind is None:
            continue
        label = s.gait if s.gait not in seen else None
        seen.add(s.gait)
        ax.scatter(s.duty_hind, s.limb_phase, s=28, color=GAIT_COLOURS.get(s.gait, "#999"),
                   edgecolor="k", lw=0.4, label=(label or None) and label.replace("_", " "),
                   zorder=3)
    for x, y, text in ((25, 12, "LSLC"), (25, 37, "LSDC"), (25, 62, "DSDC"), (25, 87, "DSLC")):
        ax.text(x, y, text, color="0.4", fontsize=8, ha="center")
    ax.set_xlim(0, 100)
    ax.set_ylim(0, 100)
    ax.set_xlabel("hind duty factor β (% of stride)")
    ax.set_ylabel("limb phase D (% of stride)")
    ax.set_title(title or "Hildebrand gait graph (one point per steady stride)", fontsize=10)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5), framealpha=0.9)
    fig.tight_layout()
    save_figure(fig, path)


def support_strip(intervals: dict, fps: float, n_frames: int, path: str | Path,
                  title: str = "") -> None:
    """The sequence of support states, coloured, with the fraction of time in each."""
    states = support_states(intervals, n_frames)
    present, counts = np.unique(states, return_counts=True)
    cmap = plt.get_cmap("tab20")
    colour = {int(s): cmap(i % 20) for i, s in enumerate(sorted(present.tolist()))}
    colour[0] = (1, 1, 1, 1)
    fig, (ax, lax) = plt.subplots(2, 1, figsize=(14, 2.8), gridspec_kw={"height_ratios": [1, 1.2]})
    change = np.flatnonzero(np.diff(states)) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [n_frames]])
    for a, b in zip(starts, ends, strict=True):
        ax.axvspan(a / fps, b / fps, color=colour[int(states[a])], lw=0)
    ax.set_xlim(0, n_frames / fps)
    ax.set_yticks([])
    ax.set_xlabel("time (s)")
    lax.axis("off")
    order = np.argsort(-counts)
    handles = [plt.Rectangle((0, 0), 1, 1, facecolor=colour[int(present[i])], edgecolor="k",
                             lw=0.3) for i in order]
    labels = [f"{state_name(int(present[i]))} {counts[i] / n_frames:.0%}" for i in order]
    lax.legend(handles, labels, ncol=min(6, len(labels)), fontsize=7, loc="center", frameon=False)
    ax.set_title(title or "Support-pattern strip (feet down; white = suspension)", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def joint_angle_plot(curves, path: str | Path, title: str = "") -> None:
    """Mean ± SD joint angle against % of stride, one panel per limb, one line per joint, for
    every bout (line style per bout)."""
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    styles = ["-", "--", ":", "-."]
    cmap = plt.get_cmap("tab10")
    for ax, limb in zip(axes.ravel(), ("LF", "RF", "LH", "RH"), strict=True):
        joints = []
        for c_i, c in enumerate(curves):
            for j_i, (joint, (mean, sd)) in enumerate(c.curves.get(limb, {}).items()):
                colour = cmap(j_i % 10)
                x = np.linspace(0, 100, len(mean))
                label = f"{joint} ({c.gait})" if len(curves) > 1 else joint
                ax.plot(x, mean, styles[c_i % 4], color=colour, lw=1.2, label=label)
                ax.fill_between(x, mean - sd, mean + sd, color=colour, alpha=0.15, lw=0)
                joints.append(joint)
        ax.set_title(limb, fontsize=9)
        ax.set_ylabel("joint angle (°, 180 = straight)", fontsize=8)
        if joints:
            ax.legend(fontsize=6, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("% of stride (from reference touchdown)")
    fig.suptitle(title or "Joint angles per bout: mean ± SD over its strides", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
