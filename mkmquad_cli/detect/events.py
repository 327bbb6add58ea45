"""Touchdown and lift-off in continuous time: each contact's ends to a fraction of a frame.

The support intervals are whole frames (a foot is down or not in a sample), but the event
between two samples is not: at 30 fps a stride of 0.3 s is 9 frames, and placing each event on
a frame biases duty factors and pair lags by up to a frame (11% of that stride). The contact
signal is the foot's height above its contact level. The descent (rise) is found where that
signal crosses the contact's own top (its lowest sample plus four robust SDs of the limb's resting
noise, at least a floor); the event is where it meets the contact's *level* (the lowest sample
plus two SDs), linearly interpolated between the two samples around that meeting:

* touchdown: the first descent through the top within a frame or so of the detected start
  (frames ``a - 2 .. a + 1``); from there, while the foot is still falling by more than the
  noise (`_walk`), the samples step on to the last one above the level, and the event is at
  ``k - 1 + (h[k-1] - level) / v`` with ``v`` the descent per frame there (`_slope`). At a high
  rate a slow landing falls less than the band in one frame, so the band's crossing comes a
  frame or more before the ground (it was taken for the event: 1.1 frames early at 240 fps);
* lift-off: the last rise through the top near the detected end (frames ``b - 2 .. b + 1``),
  likewise backwards.

A crossing that is not seen there (an unknown sample, a foot whose height stays above its top
while it rolls, a contact at a clip edge) leaves the event at the middle of the frame interval
that must hold it (``a - 0.5``, ``b - 0.5``): unbiased, and never more than half a frame from the
truth that the integer frames imply. Times are in frames (float); seconds = frames / fps.
"""

from __future__ import annotations

import numpy as np

from ..core import intervals as iv

#: How far the crossing may lie from the detected frame on either side: one frame, or this
#: long where frames are shorter (at 240 fps a detected end can be two frames off).
REACH_S = 0.006


def _slope(here: np.ndarray, beyond: np.ndarray) -> np.ndarray:
    """The foot's vertical speed (per frame) at the crossing: the step across it, or the step
    before it (touchdown) / after it (lift-off) when that is steeper. A foot that lands between
    two samples is on its level at the second: the step across the crossing then understates
    the descent and puts the event late; the neighbouring step's speed does not."""
    return np.fmax(here, np.where(beyond > 0, beyond, 0.0))


def _walk(h: np.ndarray, j: np.ndarray, level: np.ndarray, step: int, bound: np.ndarray,
          reach: int, margin: float) -> np.ndarray:
    """From each crossing of the top (touchdown: ``j`` the first sample under it, ``step`` +1;
    lift-off: the last, -1), step towards the contact while the foot is still falling onto it
    (rising off it): the sample is above the contact's level and the next one lower by more
    than ``margin`` (the noise), inside the contact (``bound``), at most ``reach`` frames."""
    j = j.copy()
    n = len(h)
    for _ in range(reach):
        nxt = j + step
        inside = (step * (bound - nxt) >= 0) & (nxt >= 0) & (nxt < n)
        here, there = h[np.clip(j, 0, n - 1)], h[np.clip(nxt, 0, n - 1)]
        with np.errstate(invalid="ignore"):
            go = inside & (here - np.fmax(there, level) > margin)
        if not go.any():
            break
        j[go] = nxt[go]
    return j


def subframe_events(h: np.ndarray, starts: np.ndarray, ends: np.ndarray, floor: float,
                    fps: float = 60.0, sigmas: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Continuous touchdown and lift-off times (frames) of the contacts ``[starts, ends)`` of
    one limb, from its height ``h`` above the ground (any unit; ``floor``: the least band in the
    same unit). A contact running from frame 0 has touchdown NaN; one running to the last frame
    has lift-off NaN (no event inside the clip)."""
    a = np.asarray(starts, np.int64)
    b = np.asarray(ends, np.int64)
    n = len(h)
    td = np.full(len(a), np.nan)
    lo = np.full(len(a), np.nan)
    if not len(a):
        return td, lo
    # Each contact's floor is its lowest sample; the noise is the limb's (the median of its
    # contacts' robust SDs): a short contact's first and last samples, still falling or already
    # lifting, would widen its own spread and put its top above them.
    _, mad = iv.median_mad(h, a, b)
    noise = float(np.nanmedian(mad)) if np.isfinite(mad).any() else 0.0
    idx, gid = iv.members(a, b)
    v = h[idx]
    low = np.full(len(a), np.inf)
    np.minimum.at(low, gid[np.isfinite(v)], v[np.isfinite(v)])
    low = np.where(np.isfinite(low), low, np.nan)
    top = low + max(2 * sigmas * noise, floor)
    # the crossing of the top finds the event; its time is where the descent (rise) meets the
    # contact's level (the lowest sample, less its own noise), at the speed of that step
    level = low + sigmas * noise
    margin = max(2 * sigmas * noise, 0.1 * floor)  # a fall that is more than noise
    reach = max(1, int(np.ceil(REACH_S * fps - 1e-9)))
    offsets = np.arange(-reach, reach + 2)  # k = a-1 .. a+1 (crossing between k-1 and k)
    prev_end = np.concatenate([[0], b[:-1]])
    next_start = np.concatenate([a[1:], [n]])

    # touchdown: first k with h[k-1] > top >= h[k]
    k = a[:, None] + offsets[None, :-1]
    ok = (k >= np.maximum(prev_end, 1)[:, None]) & (k < b[:, None])
    kc = np.clip(k, 1, n - 1)
    with np.errstate(invalid="ignore"):
        cross = ok & (h[kc - 1] > top[:, None]) & (h[kc] <= top[:, None])
    first = np.argmax(cross, axis=1)
    rows = np.arange(len(a))
    found = cross[rows, first]
    # the top crossing finds the descent; the event is where it meets the level, which may be
    # a frame or more later (a foot landing slowly at a high rate falls less than the band in a
    # frame): step on while the next sample is still above the level (at most ``reach``)
    j = kc[rows, first]
    j = _walk(h, j, level, +1, np.minimum(b, n) - 1, reach, margin)
    hp, hpp = h[j - 1], h[np.maximum(j - 2, 0)]
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.clip((hp - level) / _slope(hp - h[j], hpp - hp), 0.0, 1.0)
    td[:] = a - 0.5
    td[found] = (j - 1 + frac)[found]
    td[a == 0] = np.nan

    # lift-off: last k with h[k] <= top < h[k+1] (crossing between k and k+1)
    k = b[:, None] - 1 + offsets[None, :-1]  # k = b-2 .. b
    ok = (k >= a[:, None]) & (k + 1 < np.minimum(next_start, n)[:, None] + 1) & (k + 1 < n)
    kc = np.clip(k, 0, n - 2)
    with np.errstate(invalid="ignore"):
        cross = ok & (h[kc] <= top[:, None]) & (h[kc + 1] > top[:, None])
    last = cross.shape[1] - 1 - np.argmax(cross[:, ::-1], axis=1)
    found = cross[rows, last]
    j = _walk(h, kc[rows, last], level, -1, a, reach, margin)  # the last sample at the level
    jn = np.minimum(j + 1, n - 1)
    hn, hnn = h[jn], h[np.minimum(j + 2, n - 1)]
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.clip(1.0 - (hn - level) / _slope(hn - h[j], hnn - hn), 0.0, 1.0)
    lo[:] = b - 0.5
    lo[found] = (j + frac)[found]
    lo[b >= n] = np.nan
    return td, lo

