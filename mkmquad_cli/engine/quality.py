"""Foot contact quality measured from the output, as an animator would on the written BVH
(docs/engine.md, "Quality measured from the output").

Nothing here reads the runtime's plan (its support states): a foot is *down* when its tip is
within CONTACT_LEGLEN leg lengths of the terrain under it, whatever the automaton says. Over
the frames asked for, per foot, then the worst foot:

- ``slide_leglen``: over every run of consecutive down frames, the largest ground-plane (x, z)
  distance of the tip from where the run began (leg lengths);
- ``skating_frames``: frames down, after a down frame, with a ground-plane move of more than
  SKATE_LEGLEN_PER_FRAME leg lengths since it;
- ``pop_leglen_s``: the largest change of the tip's velocity between consecutive frames
  (second difference / frame time, leg lengths per second): a jump of position is a huge one;
- ``penetration_leglen``: the deepest the tip goes under the terrain (leg lengths);
- ``clamped_frames``: leg-frames whose stance foot the leg could not reach (from the runtime).

`tests/bvh_measure.py` computes the same figures from the BVH with a reader and forward
kinematics of its own; the tests compare them.
"""

from __future__ import annotations

import numpy as np

CONTACT_LEGLEN = 0.02
SKATE_LEGLEN_PER_FRAME = 0.001
#: Done-when limits (issue 19): no foot slides more than 1% of its leg while down.
SLIDE_LIMIT_LEGLEN = 0.01


def foot_figures(tips: np.ndarray, legs: np.ndarray, ground, dt: float,
                 frames: np.ndarray | None = None) -> dict:
    """Figures of one character's feet ``tips`` (F, 4, 3) with leg lengths ``legs`` (4,) over
    the terrain ``ground(x, z)``, on the frames of the mask ``frames`` (all by default)."""
    f = len(tips)
    frames = np.ones(f, bool) if frames is None else np.asarray(frames, bool)
    p = tips / legs[None, :, None]  # leg lengths
    h = (tips[..., 1] - ground(tips[..., 0], tips[..., 2])) / legs  # (F, 4)
    down = h <= CONTACT_LEGLEN
    # index of the first frame of the current down run, per frame and foot
    idx = np.arange(f)[:, None]
    begins = down & ~np.vstack([np.zeros((1, 4), bool), down[:-1]])
    start = np.maximum.accumulate(np.where(begins, idx, 0), axis=0)
    anchor = np.take_along_axis(p[..., [0, 2]], start[..., None], axis=0)
    slide = np.hypot(*np.moveaxis(p[..., [0, 2]] - anchor, -1, 0))
    slide = np.where(down & frames[:, None], slide, 0.0)
    step = np.zeros((f, 4))
    step[1:] = np.hypot(*np.moveaxis(np.diff(p[..., [0, 2]], axis=0), -1, 0))
    both = down.copy()
    both[0] = False
    both[1:] &= down[:-1]
    skating = both & (step > SKATE_LEGLEN_PER_FRAME) & frames[:, None]
    jump = np.zeros((f, 4))
    if f > 2:
        jump[1:-1] = np.linalg.norm(p[2:] - 2 * p[1:-1] + p[:-2], axis=-1) / dt
    jump[~frames] = 0.0
    below = np.where(frames[:, None], -h, 0.0)
    return {"slide_leglen": float(slide.max(initial=0.0)),
            "skating_frames": int(skating.sum()),
            "pop_leglen_s": float(jump.max(initial=0.0)),
            "penetration_leglen": max(float(below.max(initial=0.0)), 0.0) + 0.0}


def quality(tips: np.ndarray, legs: np.ndarray, ground, dt: float, clamped: np.ndarray,
            names, transitions=(), settle_s: float = 0.5) -> dict:
    """Per character (tips (F, 3, 4, C), legs (4, C), clamped (F, 4, C)) the figures over the
    whole run and over each of its transitions (from the command to the end of the change
    plus ``settle_s``); ``worst`` over everything."""
    f = tips.shape[0]
    t = np.arange(f) * dt
    out = {"contact_leglen": CONTACT_LEGLEN, "skate_leglen_per_frame": SKATE_LEGLEN_PER_FRAME,
           "characters": {}, "transitions": []}
    for c, name in enumerate(names):
        feet = np.ascontiguousarray(tips[:, :, :, c].transpose(0, 2, 1))
        fig = foot_figures(feet, legs[:, c], ground, dt)
        fig["clamped_frames"] = int(clamped[:, :, c].sum())
        out["characters"][name] = fig
        for tr in transitions:
            if tr["character"] != name:
                continue
            end = tr["switch_s"] + tr["blend_s"] + settle_s
            window = (t >= tr["at_s"] - 1e-9) & (t <= end + 1e-9)
            w = foot_figures(feet, legs[:, c], ground, dt, window)
            w["clamped_frames"] = int(clamped[window, :, c].sum())
            out["transitions"].append({"character": name, "from": tr["from_gait"],
                                       "to": tr["to_gait"], "from_s": tr["at_s"],
                                       "to_s": float(end), **w})
    figs = list(out["characters"].values())
    out["worst"] = {k: max(fg[k] for fg in figs) for k in figs[0]} if figs else {}
    return out
