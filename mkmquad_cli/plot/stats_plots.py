"""Strides against the Froude number (`mkmquad stats --figure`): the hind duty factor and the
relative stride length λ/h of every steady stride, a marker per gait and a colour per animal,
with Alexander's λ/h = 2.3 Fr^0.3 (and its ±25% across species) and the locomotion model's
gait changes for the body class (the band between each change down and change up hatched).
The view Alexander & Jayes (1983) drew to show dynamic similarity."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.lines import Line2D

from ..core.text import mpl_escape
from .common import save_figure, styled, subplots

MARKERS = {"walk": "o", "amble": "D", "pace": "s", "trot": "^", "canter": "v",
           "transverse_gallop": "P", "rotary_gallop": "X", "half_bound": "<", "bound": ">",
           "pronk": "*"}
#: Animals (files) coloured one by one beyond which the legend lists the first ones only.
MAX_LEGEND = 12


def _animal(df):
    who = df["file"].fillna("").astype(str).map(lambda p: Path(p).name)
    if "individual" in df.columns:
        ind = df["individual"].fillna("").astype(str)
        who = who.where(ind == "", who + " " + ind)
    return who


@styled
def froude_figure(df, path: str | Path, body_class: str | None = None) -> dict:
    """Draw the figure from a stride table (rows with ``froude``, ``beta``,
    ``relative_stride_length``, ``gait``, ``file``); returns what was drawn (strides per panel,
    the model's bands)."""
    from ..gait.locomotion import body_class as model_class
    from ..gait.locomotion import stride_law

    rows = df[df["froude"].notna() & (df["froude"] > 0) & df["gait"].notna()] \
        if "froude" in df.columns else df.iloc[:0]
    bc = model_class(body_class)
    fig, axes = subplots(1, 2, figsize=(12, 4.8))
    fig.subplots_adjust(left=0.07, right=0.8, top=0.88, bottom=0.12, wspace=0.28)
    who = _animal(rows) if len(rows) else rows.get("file", [])
    animals = list(dict.fromkeys(who))
    cmap = colormaps["tab10" if len(animals) <= 10 else "turbo"]
    colour = {a: cmap(i / max(len(animals) - 1, 1) if len(animals) > 10 else i)
              for i, a in enumerate(animals)}
    fr_all = rows["froude"].to_numpy(float) if len(rows) else np.array([0.1, 5.0])
    lo, hi = max(min(fr_all.min() / 1.5, 0.05), 1e-3), max(fr_all.max() * 1.5, 5.0)
    for ax, key, label in ((axes[0], "beta", "hind duty factor β (%)"),
                           (axes[1], "relative_stride_length", "relative stride length λ/h")):
        for i, (up, down) in enumerate(zip(bc.up, bc.down, strict=True)):
            if np.isfinite(up) and up < hi:
                ax.axvspan(down, up, color="0.85", hatch="//", lw=0, zorder=0,
                           label="the model's gait changes (down to up)" if i == 0 else None)
                ax.axvline(up, color="0.5", lw=0.8, zorder=0.5)
        for gait in dict.fromkeys(rows["gait"]) if len(rows) else []:
            sel = rows["gait"] == gait
            if key not in rows.columns:
                continue
            ax.scatter(rows.loc[sel, "froude"], rows.loc[sel, key], s=22,
                       marker=MARKERS.get(gait, "o"), c=[colour[a] for a in who[sel]],
                       edgecolors="0.2", linewidths=0.3, zorder=3)
        ax.set_xscale("log")
        ax.set_xlim(lo, hi)
        ax.set_xlabel(f"Froude number v²/(g h)  (locomotion model: {bc.name})")
        ax.set_title(label, loc="left", fontsize=10)
    a, b, tol = stride_law()
    fr = np.geomspace(lo, hi, 100)
    curve = a * fr ** b
    axes[1].plot(fr, curve, color="k", lw=1.2, zorder=2, label=f"Alexander: λ/h = {a:g} Fr^{b:g}")
    axes[1].fill_between(fr, curve * (1 - tol), curve * (1 + tol), color="k", alpha=0.08,
                         lw=0, zorder=1, label=f"±{100 * tol:.0f}% (across species)")
    axes[1].set_yscale("log")
    from matplotlib.ticker import FuncFormatter

    plain = FuncFormatter(lambda v, _: f"{v:g}")
    for ax in axes:
        ax.xaxis.set_major_formatter(plain)
    axes[1].yaxis.set_major_formatter(plain)
    axes[1].yaxis.set_minor_formatter(plain)
    handles = [Line2D([], [], ls="", marker=MARKERS.get(g, "o"), color="0.4",
                          label=g.replace("_", " ")) for g in dict.fromkeys(rows["gait"])] \
        if len(rows) else []
    handles += [Line2D([], [], ls="", marker="o", color=colour[a],
                           label=mpl_escape(a)[:40]) for a in animals[:MAX_LEGEND]]
    if len(animals) > MAX_LEGEND:
        handles.append(Line2D([], [], ls="", label=f"... {len(animals) - MAX_LEGEND} more"))
    h1, l1 = axes[1].get_legend_handles_labels()
    fig.legend(handles=handles + h1, loc="center right", fontsize=7, frameon=False)
    fig.suptitle(f"{len(rows)} strides of {len(animals)} animal(s) against the Froude number",
                 fontsize=10)
    save_figure(fig, path)
    return {"strides": int(len(rows)), "animals": len(animals),
            "bands": [[float(d), float(u)] for u, d in zip(bc.up, bc.down, strict=True)]}
