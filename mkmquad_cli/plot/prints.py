"""Footprints seen from above (`mkmquad plot --kind prints`): every paw's prints in the ground
plane along the path, the girdles' path between them, and each steady stride's stride length
(LH print to the next LH print) and hind and fore steps (left print to the next right one)
marked -- the view CatWalk and GaitRite users read first. A side view (2-D) has one ground
axis: its prints are drawn in one lane per limb."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.limbs import LIMBS
from .common import LIMB_COLOURS, save_figure, styled, subplots

MARKERS = {"LF": "o", "RF": "o", "LH": "s", "RH": "s"}
#: Strides whose lengths are written beside their mark (the rest are drawn, unlabelled).
MAX_LABELS = 12


def _frame(path_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An origin and a rotation putting the path's travel along +x (ground coordinates)."""
    ok = np.isfinite(path_xy).all(axis=1)
    pts = path_xy[ok]
    if len(pts) < 2:
        return np.zeros(path_xy.shape[1]), np.eye(path_xy.shape[1])
    d = pts[-1] - pts[0]
    if path_xy.shape[1] == 1 or np.linalg.norm(d) == 0:
        sign = 1.0 if path_xy.shape[1] == 1 and d[0] >= 0 else -1.0
        return pts[0], np.eye(path_xy.shape[1]) * (sign if path_xy.shape[1] == 1 else 1.0)
    u = d / np.linalg.norm(d)
    return pts[0], np.array([[u[0], u[1]], [-u[1], u[0]]])


@styled
def footprint_plot(prints: dict, path_xy: np.ndarray, ga, path: str | Path,
                   units: str = "", title: str = "") -> dict:
    """``prints``: limb -> (contact start frames (n,), print positions in ground coordinates
    (n, k)); ``path_xy``: (F, k) the girdle centre in ground coordinates; ``ga``: the
    `GaitAnalysis` whose strides mark the lengths. Returns the prints drawn per limb and
    where (along the travel, across it)."""
    origin, rot = _frame(path_xy)
    k = path_xy.shape[1]

    def place(xy):
        xy = (np.asarray(xy, float) - origin) @ rot.T
        return xy if k == 2 else np.column_stack([xy[:, 0], np.zeros(len(xy))])

    placed = {limb: place(prints[limb][1]) if len(prints[limb][1]) else np.zeros((0, 2))
              for limb in LIMBS}
    every = np.concatenate(list(placed.values()))
    if k == 1:  # a side view: one lane per limb, a stride long apart
        lane = 0.3 * float(np.median([s.stride_length for s in ga.strides
                                      if s.stride_length]) if any(
            s.stride_length for s in ga.strides) else 1.0)
        for limb, y in (("LF", 1.5), ("RF", -1.5), ("LH", 0.5), ("RH", -0.5)):
            placed[limb][:, 1] = y * lane
        every = np.concatenate(list(placed.values()))
    every = every[np.isfinite(every).all(axis=1)]  # a print whose extremity was not tracked
    x_ext = float(np.ptp(every[:, 0])) if len(every) > 1 else 1.0
    y_ext = float(np.ptp(every[:, 1])) if len(every) > 1 else 1.0
    # to scale: the figure as tall as the prints' spread across the travel needs
    height = float(np.clip(11.2 * (1.6 * y_ext + 0.1 * x_ext) / max(x_ext, 1e-9) + 1.8, 3.2, 9))
    fig, ax = subplots(figsize=(14, height))
    fig.subplots_adjust(left=0.06, right=0.78, top=1 - 0.5 / height, bottom=0.75 / height)
    unit = f" ({units})" if units else ""
    where: dict[str, dict[int, np.ndarray]] = {}
    y_marks = (float(every[:, 1].min()) if len(every) else 0.0) - 0.25 * max(y_ext, 0.02 * x_ext)
    if not np.isfinite(y_marks):
        y_marks = 0.0
    for limb in LIMBS:
        starts, p = np.asarray(prints[limb][0]), placed[limb]
        seen = np.isfinite(p).all(axis=1)  # a print whose extremity was not tracked: none
        starts, p = starts[seen], p[seen]
        where[limb] = dict(zip(starts.tolist(), p, strict=True))
        hind = limb.endswith("H")
        ax.scatter(p[:, 0], p[:, 1], s=46 if hind else 40, marker=MARKERS[limb],
                   facecolors="white" if hind else LIMB_COLOURS[limb],
                   edgecolors=LIMB_COLOURS[limb], linewidths=1.4, zorder=3,
                   label=f"{limb} print ({'hind: open' if hind else 'fore: filled'})")
    if k == 2 and np.isfinite(path_xy).all(axis=1).any():
        c = place(path_xy[np.isfinite(path_xy).all(axis=1)])
        ax.plot(c[:, 0], c[:, 1], color="0.6", lw=0.8, zorder=1, label="girdles' path")
    labelled = 0
    strides = [(i, s) for i, s in enumerate(ga.strides) if s.steady]
    for n, (i, s) in enumerate(strides):
        a = where["LH"].get(s.touchdown["LH"])
        nxt = ga.strides[i + 1].touchdown["LH"] if i + 1 < len(ga.strides) else None
        b = where["LH"].get(nxt) if nxt is not None else None
        if a is not None and b is not None:
            y = y_marks
            ax.annotate("", (b[0], y), (a[0], y), arrowprops={"arrowstyle": "<->", "lw": 0.8,
                                                             "color": "0.25"}, zorder=2)
            if labelled < MAX_LABELS and s.stride_length is not None:
                ax.text((a[0] + b[0]) / 2, y, f"{i}: λ {s.stride_length:.3g}", ha="center",
                        va="top", fontsize=6.5, color="0.25")
                labelled += 1
        for pair, (lk, rk) in (("hind", ("LH", "RH")), ("fore", ("LF", "RF"))):
            p_l = where[lk].get(s.touchdown[lk])
            right = [f for f in where[rk] if s.touchdown[lk] is not None and f >= s.touchdown[lk]]
            if p_l is None or not right:
                continue
            p_r = where[rk][min(right)]
            ax.plot([p_l[0], p_r[0]], [p_l[1], p_r[1]], ls=(0, (2, 2)), lw=0.7, zorder=2,
                    color=LIMB_COLOURS[lk], label=f"{pair} step (left to next right)"
                    if n == 0 else None)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"along the travel{unit}")
    ax.set_ylabel(f"across{unit}, left up" if k == 2 else "lane")
    if k == 1:
        ax.set_yticks([float(placed[x][0, 1]) for x in LIMBS if len(placed[x])])
        ax.set_yticklabels([x for x in LIMBS if len(placed[x])])
    ax.plot([], [], color="0.25", lw=0.8, label="stride length λ (LH print to the next LH "
            "print), stride number")
    fig.legend(loc="center right", fontsize=7, frameon=False)
    ax.set_title(title or f"Footprints from above: {sum(len(v) for v in where.values())} prints, "
                 f"{len(strides)} steady strides", loc="left", fontsize=10)
    save_figure(fig, path)
    return {"prints": {k_: len(v) for k_, v in where.items()},
            "positions": {k_: np.array(list(v.values())).reshape(-1, 2) for k_, v in
                          where.items()}}
