"""The locomotion model as a figure: gait regions over Froude number and size (docs/locomotion.md).

Left, the Froude number against the standing hip height (both log): the model's regions are the
same at every size (dynamic similarity), so the bands are horizontal — the mammal class's shaded
(walk, trot, gallop; hatched where the change down and the change up differ: either gait, by the
way the speed comes), the ungulate and graviportal classes' changes as lines. Each body given
stands as a column at its hip height, in the colours of its own class's gaits up to its top
speed. Right, the same in metres per second: a change at one Froude number is v = √(Fr g h), a
line of slope ½.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..gait import locomotion
from .common import save_figure, styled, subplots

ROLE_COLOURS = {"walk": "#a6d96a", "run": "#74add1", "fast": "#f46d43"}
CLASS_LINES = {"ungulate": "--", "graviportal": ":"}
FR_RANGE = (0.02, 12.0)
H_RANGE = (0.1, 5.0)


@styled
def model_figure(bodies: dict[str, tuple[float, str]], path: str | Path) -> None:
    """Draw the model for ``bodies`` (name -> (hip height in m, class)) into ``path``."""
    fig, axes = subplots(1, 2, figsize=(11.5, 5.6))
    fig.subplots_adjust(left=0.065, right=0.985, top=0.93, bottom=0.25, wspace=0.2)
    for ax, in_speed in zip(axes, (False, True), strict=True):
        _panel(ax, bodies, in_speed)
    axes[0].set_title("Gait by Froude number Fr = v²/(g h) and size", fontsize=10)
    axes[1].set_title("The same in m/s", fontsize=10)
    _legend(fig)
    save_figure(fig, path)


def _panel(ax, bodies, in_speed: bool) -> None:
    h = np.geomspace(*H_RANGE, 200)

    def y(fr, hh=h):
        return locomotion.speed_at(fr, hh) if in_speed else np.full(np.shape(hh), fr)

    mammal = locomotion.body_class("mammal")
    lo = FR_RANGE[0]
    bands = [("walk", lo, mammal.down[0]), ("run", mammal.up[0], mammal.down[1]),
             ("fast", mammal.up[1], mammal.max_froude)]
    for role, a, b in bands:
        ax.fill_between(h, y(a), y(b), color=ROLE_COLOURS[role], alpha=0.35, lw=0)
    for a, b in zip(mammal.down, mammal.up, strict=True):
        ax.fill_between(h, y(a), y(b), facecolor="none", edgecolor="0.35", hatch="///", lw=0)
        ax.plot(h, y(b), color="0.2", lw=1.0)
        ax.plot(h, y(a), color="0.2", lw=0.6)
    ax.fill_between(h, y(mammal.max_froude), y(FR_RANGE[1]), color="0.85", lw=0)
    for cls, style in CLASS_LINES.items():
        bc = locomotion.body_class(cls)
        for i in range(len(bc.roles) - 1):
            ax.plot(h, y(bc.up[i]), color="k", ls=style, lw=1.0)
            ax.plot(h, y(bc.down[i]), color="0.4", ls=style, lw=0.7)
        ax.plot(h, y(bc.max_froude), color="k", ls=style, lw=1.6)
    for name, (hh, cls) in bodies.items():
        _column(ax, name, hh, cls, in_speed)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(*H_RANGE)
    ax.set_ylim(*(locomotion.speed_at(np.array(FR_RANGE), 1.0) * [0.3, 2.2] if in_speed
                  else FR_RANGE))
    ax.set_xlabel("standing hip height h (m)", fontsize=9)
    ax.set_ylabel("speed (m/s)" if in_speed else "Froude number", fontsize=9)
    _plain_ticks(ax.xaxis, (0.1, 0.2, 0.5, 1, 2, 5))
    _plain_ticks(ax.yaxis, (0.2, 0.5, 1, 2, 5, 10, 20) if in_speed
                 else (0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10))
    ax.tick_params(labelsize=8)


def _plain_ticks(axis, values) -> None:
    """Log-axis ticks at round values, written as plain numbers (no minor labels)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    axis.set_major_locator(FixedLocator(values))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def _column(ax, name, h, cls, in_speed: bool) -> None:
    """A body at its hip height: its class's gaits going up, from the slowest walk to its top."""
    from matplotlib import patheffects

    bc = locomotion.body_class(cls)
    edges = [FR_RANGE[0] * 1.5, *bc.up[:len(bc.roles) - 1], bc.max_froude]
    outline = [patheffects.Stroke(linewidth=7, foreground="k"), patheffects.Normal()]
    for role, a, b in zip(bc.roles, edges[:-1], edges[1:], strict=True):
        ya, yb = ((locomotion.speed_at(a, h), locomotion.speed_at(b, h)) if in_speed else (a, b))
        ax.plot([h, h], [ya, yb], color=ROLE_COLOURS[role], lw=5, solid_capstyle="butt",
                path_effects=outline)
    top = locomotion.speed_at(bc.max_froude, h) if in_speed else bc.max_froude
    ax.annotate(name, (h, top), xytext=(0, 5), textcoords="offset points", ha="center",
                va="bottom", fontsize=8, rotation=90,
                bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8})


def _legend(fig) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Patch(color=ROLE_COLOURS["walk"], alpha=0.6, label="walk"),
               Patch(color=ROLE_COLOURS["run"], alpha=0.6,
                     label="run: trot (mammal, ungulate), amble (graviportal)"),
               Patch(color=ROLE_COLOURS["fast"], alpha=0.6,
                     label="fast: rotary gallop (mammal), transverse (ungulate)"),
               Patch(facecolor="none", edgecolor="0.35", hatch="///",
                     label="mammal hysteresis: up at the upper line, down at the lower"),
               Patch(color="0.85", label="beyond the mammal's fastest (Fr 8)"),
               Line2D([], [], color="k", ls="--", label="ungulate changes (up dark, down grey), "
                                                        "top thick"),
               Line2D([], [], color="k", ls=":", label="graviportal: walk -> amble, top Fr 1")]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
