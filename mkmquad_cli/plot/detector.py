"""The detector view: per limb, foot height and speed with the thresholds and the detected
supports shaded — the figure a user needs to trust, or tune, the detection."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from ..core.limbs import LIMBS
from ..core.text import mpl_escape
from ..detect.support import Support
from .common import LIMB_COLOURS, save_figure, styled, subplots


def _limits(values: np.ndarray, lines: tuple[float, float], floor: float) -> tuple[float, float]:
    """The whole curve and both thresholds in view: no peak clipped."""
    finite = values[np.isfinite(values)]
    lo = min(floor, float(finite.min())) if len(finite) else floor
    hi = max(max(lines) * 1.5, float(finite.max()) if len(finite) else 1.0)
    pad = 0.05 * (hi - lo)
    return lo - pad, hi + pad


@styled
def detector_view(support: Support, path: str | Path, title: str | None = None) -> None:
    p = support.params
    t = np.arange(support.frames) / support.fps
    fig, axes = subplots(len(LIMBS), 2, figsize=(14, 2.1 * len(LIMBS) + 0.8), sharex=True,
                         squeeze=False)
    fig.subplots_adjust(left=0.04, right=0.99, top=0.87, bottom=0.07, hspace=0.42, wspace=0.12)
    for row, limb in enumerate(LIMBS):
        ls = support.limbs[limb]
        leg = ls.leg_length
        for col, (values, enter, exit_, label) in enumerate([
            (ls.height / leg, p.height_enter_leglen, p.height_exit_leglen, "height (leg lengths)"),
            (ls.speed / leg, p.speed_enter_leglen_s, p.speed_exit_leglen_s,
             "speed (leg lengths/s)"),
        ]):
            ax = axes[row, col]
            tr = ax.get_xaxis_transform()
            ax.broken_barh([(a / support.fps, (b - a) / support.fps) for a, b in ls.stance],
                           (0, 1), transform=tr, facecolor=LIMB_COLOURS[limb], alpha=0.18, lw=0,
                           label="support (stance)")
            if ls.unknown:
                ax.broken_barh([(a / support.fps, (b - a) / support.fps) for a, b in ls.unknown],
                               (0, 1), transform=tr, facecolor="0.6", alpha=0.4, lw=0,
                               hatch="//", label="unknown (not tracked)")
            ax.plot(t, values, color=LIMB_COLOURS[limb], lw=1.0, label=label.split(" (")[0])
            ax.axhline(enter, color="k", lw=0.8, ls="--", label="enter threshold")
            ax.axhline(exit_, color="k", lw=0.8, ls=":", label="exit threshold")
            ax.set_ylim(*_limits(values, (enter, exit_), 0.0))
            ax.yaxis.set_major_locator(MaxNLocator(4))
            ax.tick_params(labelsize=8)
            # The unit in the title, not a label per panel (each text costs: common.py).
            ax.set_title(f"{limb} — point {mpl_escape(ls.point)} ({len(ls.stance)} supports): "
                         f"foot height above its contact level, {label.split('(')[1][:-1]}"
                         if col == 0 else f"{limb}: foot speed, {label.split('(')[1][:-1]}",
                         fontsize=9, loc="left")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)", fontsize=8)
    from matplotlib.patches import Patch

    handles = [Patch(facecolor="0.5", alpha=0.3, label="support (stance), limb colour"),
               Patch(facecolor="0.6", alpha=0.4, hatch="//", label="unknown (not tracked)"),
               Line2D([], [], color="k", lw=0.8, ls="--", label="enter threshold"),
               Line2D([], [], color="k", lw=0.8, ls=":", label="exit threshold")]
    fig.legend(handles=handles, loc="upper right", ncol=4, fontsize=7, frameon=False,
               bbox_to_anchor=(0.99, 0.955))
    name = mpl_escape(title or Path(support.source).name)  # '$' would start mathtext
    fig.suptitle(f"{name}: detected supports shaded; foot posture {support.pattern}"
                 f" ({support.pattern_basis.replace('_', ' ')})", fontsize=10, x=0.04, y=0.985, ha="left")
    save_figure(fig, path)
