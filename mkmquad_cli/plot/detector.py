"""The detector view: per limb, foot height and speed with the thresholds and the detected
supports shaded — the figure a user needs to trust, or tune, the detection."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.limbs import LIMBS
from ..core.text import mpl_escape
from ..detect.support import Support
from .common import LIMB_COLOURS, plt, save_figure


def detector_view(support: Support, path: str | Path, title: str | None = None) -> None:
    p = support.params
    t = np.arange(support.frames) / support.fps
    fig, axes = plt.subplots(len(LIMBS), 2, figsize=(14, 2.2 * len(LIMBS)), sharex=True,
                             squeeze=False)
    for row, limb in enumerate(LIMBS):
        ls = support.limbs[limb]
        leg = ls.leg_length
        for col, (values, enter, exit_, label) in enumerate([
            (ls.height / leg, p.height_enter_leglen, p.height_exit_leglen,
             "height (leg lengths)"),
            (ls.speed / leg, p.speed_enter_leglen_s, p.speed_exit_leglen_s,
             "speed (leg lengths/s)"),
        ]):
            ax = axes[row, col]
            for a, b in ls.stance:
                ax.axvspan(a / support.fps, b / support.fps, color=LIMB_COLOURS[limb], alpha=0.18,
                           lw=0)
            for a, b in ls.unknown:
                ax.axvspan(a / support.fps, b / support.fps, color="0.6", alpha=0.4, lw=0,
                           hatch="//")
            ax.plot(t, values, color=LIMB_COLOURS[limb], lw=1.0)
            ax.axhline(enter, color="k", lw=0.8, ls="--", label="enter")
            ax.axhline(exit_, color="k", lw=0.8, ls=":", label="exit")
            finite = values[np.isfinite(values)]
            top = max(exit_ * 3, float(np.percentile(finite, 95)) * 1.2) if len(finite) else 1
            bottom = min(-0.02, float(np.percentile(finite, 1)) * 1.2) if (col == 0 and len(
                finite)) else 0
            ax.set_ylim(bottom, top)
            ax.set_ylabel(f"{limb}\n{label}", fontsize=8)
            ax.tick_params(labelsize=8)
            if row == 0:
                ax.set_title(("Foot height above its contact level" if col == 0 else
                              "Foot speed") + f" — point {mpl_escape(ls.point)}" * (col == 0),
                             fontsize=9)
            if row == 0 and col == 1:
                ax.legend(fontsize=7, loc="upper right")
        axes[row, 0].text(0.005, 0.95, f"{len(ls.stance)} supports", transform=axes[row, 0]
                          .transAxes, fontsize=7, va="top")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)", fontsize=8)
    name = mpl_escape(title or Path(support.source).name)  # '$' would start mathtext
    fig.suptitle(f"{name}: supports shaded, unknown hatched; pattern {support.pattern}"
                 f" ({support.pattern_basis})", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
