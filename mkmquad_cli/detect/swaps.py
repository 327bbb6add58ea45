"""Left/right identity swaps in pose-estimation tracks, found and undone.

Pose estimators (DeepLabCut, SLEAP) label each hoof separately, and where the legs cross in a
side view they often give a hoof the other one's label for a frame or two, or put both labels
on the same hoof. Both read as a burst of speed and split a support in two. For every
left/right pair of leg points (the hooves, fetlocks, knees, hocks …):

* **doubled label** — both labels within ``double_close_leglen`` of each other where their own
  tracks (interpolated from the nearest known samples around) are at least
  ``double_apart_leglen`` apart: the label its own track explains worse is dropped (made
  unknown, to be refilled or left out);
* **swap** — a run of 1 to ``max_swap_s`` frames that the *opposite* point's track explains
  better: each label's positions are compared with both tracks interpolated across the run, and
  the run is swapped when the crossed explanation costs under ``swap_ratio`` of the straight
  one and saves at least ``swap_min_gain_leglen`` per sample. Frames with a doubled label
  say nothing about a swap and are left out of the comparison. The best runs are taken first,
  never two that touch, and the search is repeated until nothing changes (a fix can reveal
  the next one).

A real crossing (a swinging hoof passing the planted one) is not a swap: both labels follow
their own tracks through it, so the crossed explanation is no better. All lengths are fractions
of the leg length, so one setting serves any image size.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..core.limbs import LimbMap
from ..core.points import Points

_FAR = 1 << 40


@dataclass(frozen=True)
class SwapParams:
    swap_ratio: float = 0.5
    swap_min_gain_leglen: float = 0.05
    max_swap_s: float = 0.2  # longest swapped run (at least 3 frames)
    reach_s: float = 0.13  # how far a track may be interpolated across unknown samples (≥ 2 frames)
    double_close_leglen: float = 0.02
    double_apart_leglen: float = 0.06
    max_passes: int = 5


@dataclass
class Repair:
    frame: int
    length: int
    points: tuple[str, ...]
    action: str  # "swap" | "drop"

    def to_dict(self) -> dict:
        return {"frame": self.frame, "frames": self.length, "points": list(self.points),
                "action": self.action}


def side_pairs(points: Points, limb_map: LimbMap) -> list[tuple[int, int, float]]:
    """(left index, right index, leg length) of every left/right counterpart along the legs,
    matched from the extremity up (chains may differ in length at the top)."""
    pairs = []
    for left, right in (("LF", "RF"), ("LH", "RH")):
        a, b = limb_map.limbs[left], limb_map.limbs[right]
        leg = 0.5 * (float(a.length) + float(b.length))
        for x, y in zip(reversed(a.chain), reversed(b.chain), strict=False):
            if x != y:
                pairs.append((points.index[x], points.index[y], leg))
    return pairs


def repair_swaps(points: Points, limb_map: LimbMap, params: SwapParams = SwapParams()
                 ) -> tuple[Points, list[Repair]]:
    """``points`` with the left/right swaps undone and doubled labels dropped (NaN, confidence
    0), and what was changed, in frame order."""
    pos = points.positions.copy()
    conf = None if points.confidence is None else points.confidence.copy()
    fps = points.fps
    max_len = max(3, int(round(params.max_swap_s * fps)))
    reach = max(2, int(round(params.reach_s * fps)))
    log: list[Repair] = []
    for i, j, leg in side_pairs(points, limb_map):
        names = (points.names[i], points.names[j])
        left, right = pos[:, i], pos[:, j]  # views: repairs go straight into pos
        for _ in range(params.max_passes):
            changed = False
            for f, side in _doubled(left, right, leg, reach, params):
                (left if side == 0 else right)[f] = np.nan
                if conf is not None:
                    conf[f, i if side == 0 else j] = 0.0
                log.append(Repair(f, 1, (names[side],), "drop"))
                changed = True
            used = np.zeros(len(left) + 1, bool)
            for f, length in _swaps(left, right, leg, max_len, reach, params):
                if used[max(f - 1, 0):f + length + 1].any():
                    continue  # touches a run already swapped: judged again on the next pass
                used[max(f - 1, 0):f + length + 1] = True
                run = slice(f, f + length)
                left[run], right[run] = right[run].copy(), left[run].copy()
                if conf is not None:
                    conf[run, i], conf[run, j] = conf[run, j].copy(), conf[run, i].copy()
                log.append(Repair(f, length, names, "swap"))
                changed = True
            if not changed:
                break
    log.sort(key=lambda r: (r.frame, r.points))
    return replace(points, positions=pos, confidence=conf), log


def _known_around(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame, the last known frame at or before it and the first at or after it."""
    idx = np.arange(len(p))
    ok = np.isfinite(p).all(axis=1)
    before = np.maximum.accumulate(np.where(ok, idx, -_FAR))
    after = np.minimum.accumulate(np.where(ok, idx, _FAR)[::-1])[::-1]
    return before, after


def _across(p: np.ndarray, around, starts: np.ndarray, length: int, reach: int):
    """``p`` interpolated across each run [start, start + length) from its nearest known
    samples outside it (at most ``reach`` frames away): (runs, length, dims), and which runs
    had both."""
    n = len(p)
    before, after = around
    a = before[starts - 1]
    b = after[np.minimum(starts + length, n - 1)]
    ok = (a >= 0) & (starts - 1 - a <= reach) & (b < n) & (b - (starts + length) <= reach) \
        & (starts + length < n)
    a, b = np.clip(a, 0, n - 1), np.clip(b, 0, n - 1)
    frames = starts[:, None] + np.arange(length)[None, :]
    t = (frames - a[:, None]) / np.maximum(b - a, 1)[:, None]
    return p[a][:, None] + (p[b] - p[a])[:, None] * t[..., None], ok


def _dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sqrt(((a - b) ** 2).sum(axis=-1))


def _doubled(left, right, leg, reach, params) -> list[tuple[int, int]]:
    """(frame, 0 for the left label / 1 for the right) of labels sitting on the other point."""
    n = len(left)
    with np.errstate(invalid="ignore"):
        close = _dist(left, right) < params.double_close_leglen * leg
    f = np.flatnonzero(close)
    f = f[(f > 0) & (f < n - 1)]
    if not len(f):
        return []
    own_l, ok_l = _across(left, _known_around(_without(left, f)), f, 1, reach)
    own_r, ok_r = _across(right, _known_around(_without(right, f)), f, 1, reach)
    own_l, own_r = own_l[:, 0], own_r[:, 0]
    apart = ok_l & ok_r & (_dist(own_l, own_r) >= params.double_apart_leglen * leg)
    worse_left = _dist(left[f], own_l) > _dist(right[f], own_r)
    return [(int(x), 0 if w else 1) for x, w in zip(f[apart], worse_left[apart], strict=True)]


def _without(p: np.ndarray, frames: np.ndarray) -> np.ndarray:
    q = p.copy()
    q[frames] = np.nan
    return q


def _swaps(left, right, leg, max_len, reach, params) -> list[tuple[int, int]]:
    """Candidate swapped runs (start, length), the best (largest saving per sample) first."""
    n = len(left)
    around_l, around_r = _known_around(left), _known_around(right)
    found = []
    for length in range(1, max_len + 1):
        starts = np.arange(1, n - length)
        if not len(starts):
            break
        own_l, ok_l = _across(left, around_l, starts, length, reach)
        own_r, ok_r = _across(right, around_r, starts, length, reach)
        frames = starts[:, None] + np.arange(length)[None, :]
        lab_l, lab_r = left[frames], right[frames]
        with np.errstate(invalid="ignore"):
            doubled = _dist(lab_l, lab_r) < params.double_close_leglen * leg
        seen_l = np.isfinite(lab_l).all(axis=-1) & ~doubled
        seen_r = np.isfinite(lab_r).all(axis=-1) & ~doubled
        count = seen_l.sum(axis=1) + seen_r.sum(axis=1)

        def cost(labels, track, seen):
            return np.where(seen, _dist(labels, track), 0.0).sum(axis=1)

        with np.errstate(invalid="ignore"):
            straight = (cost(lab_l, own_l, seen_l) + cost(lab_r, own_r, seen_r)) / np.maximum(count, 1)
            crossed = (cost(lab_l, own_r, seen_l) + cost(lab_r, own_l, seen_r)) / np.maximum(count, 1)
        # a run starts and ends on a labelled (or doubled) frame
        marked = seen_l | seen_r | doubled
        good = ok_l & ok_r & (count > 0) & marked[:, 0] & marked[:, -1] \
            & (crossed < params.swap_ratio * straight) \
            & (straight - crossed > params.swap_min_gain_leglen * leg)
        for s, gain in zip(starts[good], (straight - crossed)[good], strict=True):
            found.append((float(gain), int(s), length))
    found.sort(key=lambda c: (-c[0], c[1], c[2]))
    return [(s, length) for _, s, length in found]
