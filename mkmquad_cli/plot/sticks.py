"""Stick figures: a motion drawn as side-view skeletons over one stride or more, one row per body
(source above, retargeted below), feet in support drawn filled — how a person checks that a
retargeted clip is the same gait on another animal."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.limbs import LIMBS
from ..core.text import mpl_escape
from .common import LIMB_COLOURS, plt, save_figure


def _side_axes(pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal direction of travel (else of the first bone spread) and up (y)."""
    up = np.array([0.0, 1.0, 0.0])
    travel = pos[-1].mean(0) - pos[0].mean(0)
    travel -= travel.dot(up) * up
    if np.linalg.norm(travel) < 1e-9:
        travel = np.array([1.0, 0.0, 0.0])
    return travel / np.linalg.norm(travel), up


def stick_figures(bodies: list[tuple[str, np.ndarray, np.ndarray, dict]], path: str | Path,
                  frames: np.ndarray, support: np.ndarray | None = None) -> None:
    """``bodies``: (title, positions (F, P, 3), parents (P,), legs {limb: [point indices]}).
    Draws the given ``frames`` of each body side by side, in its own units."""
    fig, axes = plt.subplots(len(bodies), 1, figsize=(14, 2.2 * len(bodies)), squeeze=False)
    for ax, (title, pos, parents, legs) in zip(axes[:, 0], bodies, strict=True):
        fwd, up = _side_axes(pos)
        leg_of = {i: k for k, idx in legs.items() for i in idx}
        extent = np.ptp(pos[frames[0]] @ fwd)
        for n, f in enumerate(frames):
            p = pos[f]
            # Frames side by side, each centred on its root (travel removed).
            xs, ys = p @ fwd - p[0] @ fwd + n * 1.25 * extent, p @ up
            for i, par in enumerate(parents):
                if par < 0:
                    continue
                k = leg_of.get(i) if i in leg_of and par in leg_of else None
                colour = LIMB_COLOURS[k] if k else "0.35"
                ax.plot([xs[par], xs[i]], [ys[par], ys[i]], color=colour, lw=1.2,
                        solid_capstyle="round")
            if support is not None:
                for j, k in enumerate(LIMBS):
                    tip = legs[k][-1]
                    filled = support[f, j] == 1
                    ax.plot(xs[tip], ys[tip], "o", ms=4, color=LIMB_COLOURS[k],
                            mfc=LIMB_COLOURS[k] if filled else "white")
        ax.set_aspect("equal")
        ax.set_title(mpl_escape(title), fontsize=9, loc="left")
        ax.tick_params(labelsize=7)
    fig.suptitle("side view, frames left to right (travel removed); filled feet are in support",
                 fontsize=9)
    save_figure(fig, path)
