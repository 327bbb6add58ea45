"""Which way is up in a 3-D table, from the data (gravity), when the file and the user are silent.

The rule (docs/conventions.md): up is the signed axis along which the body's lowest point — a foot
in support, nearly always — keeps the smallest spread over the frames (the ground is flat, so
the feet that stand on it stand at one level), and above which the rest of the body stands (the
lowest point is the floor, the body is over it, never under). Along a horizontal axis the extreme
point moves with the travel or swings with the legs; along the lateral axis the extreme point
spreads little but the body is only as wide as it is, so spreads are compared in units of the
body's extent along each axis (per frame, highest minus lowest point). Ambiguous data (the best
candidate not clearly ahead of the second) are reported as such and the default is kept.
"""

from __future__ import annotations

import numpy as np

#: The best candidate must have a normalized spread at most this fraction of the second's.
CLEAR_RATIO = 0.5
#: Frames used at most (an even subsample: the answer is a statistic over frames).
MAX_FRAMES = 20000


def _axis_name(axis: int, sign: int) -> str:
    return ("-" if sign < 0 else "") + "xyz"[axis]


def infer_up(positions: np.ndarray) -> dict:
    """The up axis of world positions (frames, points, 3) by the gravity rule.

    Returns ``{"up": "z" | "-y" | ..., "clear": bool, "scores": {axis: normalized spread}}``;
    ``up`` is ``None`` when too few frames have every-point data to judge."""
    pos = np.asarray(positions, float)
    if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[1] < 3:
        return {"up": None, "clear": False, "scores": {}}
    step = max(1, len(pos) // MAX_FRAMES)
    pos = pos[::step]
    # A point that never moves (a fixed marker, an IK control bone) is not the body.
    with np.errstate(invalid="ignore"):
        moving = np.nanmax(np.nanstd(pos, axis=0), axis=1) > 1e-9 * max(
            float(np.nanmax(np.abs(pos))), 1e-300)
    pos = pos[:, moving]
    if pos.shape[1] < 3:
        return {"up": None, "clear": False, "scores": {}}
    ok = np.isfinite(pos).all(axis=(1, 2))
    if ok.sum() < 10:  # frames with a point missing: judge on those with most points known
        lo = np.nanmin(pos, axis=1)
        hi = np.nanmax(pos, axis=1)
        ok = np.isfinite(lo).all(axis=1) & (np.isfinite(pos).all(axis=2).sum(axis=1) >= 3)
    else:
        lo, hi = pos.min(axis=1), pos.max(axis=1)
    if ok.sum() < 10:
        return {"up": None, "clear": False, "scores": {}}
    lo, hi = lo[ok], hi[ok]
    extent = np.median(hi - lo, axis=0)
    scores = {}
    for a in range(3):
        if extent[a] <= 0:
            continue
        for sign, floor in ((1, lo[:, a]), (-1, hi[:, a])):
            q25, q75 = np.percentile(floor, [25, 75])
            scores[_axis_name(a, sign)] = float((q75 - q25) / extent[a])
    if len(scores) < 2:
        return {"up": None, "clear": False, "scores": scores}
    ranked = sorted(scores, key=scores.get)
    best, second = ranked[0], ranked[1]
    clear = scores[best] <= CLEAR_RATIO * scores[second]
    return {"up": best, "clear": bool(clear), "scores": scores}
