"""Contacts of one limb: hysteresis on height and speed, then each contact's ends refined to
where the foot reaches and leaves its contact level (a settling paw down from its landing, a tip
rising in place still down); unknown gaps bridged, non-steps merged."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..core import intervals as iv
from .params import SupportParams

#: How many frames further back than three the impact may lie (a start trimmed by refinement).
IMPACT_BACK = 4
#: A foot above this fraction of its contact band's top and still fast is not yet down.
FAST_BAND = 0.25


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    return iv.run_list(mask)


_hysteresis = iv.hysteresis


def speed_thresholds(body: np.ndarray, p: SupportParams) -> tuple[np.ndarray, np.ndarray]:
    """Enter and exit speed thresholds per frame (leg lengths/s) for a body speed (same unit)."""
    body = np.nan_to_num(body, nan=0.0)
    return (np.maximum(p.speed_enter_leglen_s, p.speed_enter_body * body),
            np.maximum(p.speed_exit_leglen_s, p.speed_exit_body * body))


def stance_mask(h: np.ndarray, s: np.ndarray, thresholds: tuple[np.ndarray, np.ndarray],
            known: np.ndarray, fps: float, p: SupportParams,
            measured: np.ndarray | None = None,
            bridge: Callable[[np.ndarray], np.ndarray] | None = None,
            glide: np.ndarray | None = None) -> np.ndarray:
    """Stance mask from normalized height (leg lengths) and speed (leg lengths/s), with the
    enter and exit speed thresholds of every frame (`speed_thresholds`); ``measured``: frames
    where the foot's extremity itself has a sample (None: all); ``bridge``: joins the parts of
    one support split by unknown samples (`bridge_unknown`), so that it is refined as one;
    ``glide``: the speed along the ground (leg lengths/s; None: no `roll`)."""
    s_enter, s_exit = thresholds
    # (an unknown sample, NaN, compares False: never enters nor keeps)
    enter = (h < p.height_enter_leglen) & (s < s_enter)
    keep = (h < p.height_exit_leglen) & (s < s_exit)
    stance = _hysteresis(enter, keep)
    min_swing = int(np.ceil(p.min_swing_s * fps))
    # Close short gaps first, so that a contact split by one noisy sample is refined as one.
    stance = iv.fill_gaps(stance, known, min_swing - 1)
    if p.refine and stance.any():
        stance = _refine(stance if bridge is None else bridge(stance), h, s, s_exit, known, p,
                         measured)
        stance = settle(stance, h, s, s_enter, known, fps, p)
        if glide is not None:
            stance = roll(stance, h, s, glide, thresholds, known, fps, p)
    stance = iv.fill_gaps(stance, known, min_swing - 1)
    stance = iv.drop_short(stance, int(np.ceil(p.min_stance_s * fps)))
    return stance & known


def _refine(stance: np.ndarray, h: np.ndarray, s: np.ndarray, s_exit: np.ndarray,
            known: np.ndarray, p: SupportParams, measured: np.ndarray | None = None
            ) -> np.ndarray:
    """Move each contact's ends to where the foot reaches or leaves its level, within noise.

    Threshold detection is late at touchdown and lift-off (the foot is down but not yet slow,
    or already lifting but still low). During one contact the foot's height scatters about its
    level (marker noise, a paw rolling over its tip), so each contact is trimmed where the foot
    is above ``level + band`` and grown into neighbouring samples below it that are not fast,
    with level and band measured on that contact alone (all contacts at once).
    """
    n = len(stance)
    a, b = iv.runs(stance)
    lo, hi = a.copy(), b.copy()
    top = np.full(len(a), np.inf)
    todo = np.arange(len(a))  # contacts whose samples changed: the others' statistics stand
    for _ in range(3):  # the first estimate is widened by the late, lifting samples
        level, sigma = iv.clipped_mean_std(h, lo[todo], hi[todo], iterations=3)
        new_top = level + np.maximum(p.refine_sigma * np.nan_to_num(sigma), p.refine_floor_leglen)
        better = np.isfinite(new_top) & (new_top < top[todo])
        if not better.any():
            break
        todo = todo[better]
        top[todo] = new_top[better]
        with np.errstate(invalid="ignore"):
            below = np.zeros(n, bool)
            idx, gid = iv.members(lo[todo], hi[todo])
            below[idx] = h[idx] <= top[todo][gid]
        new_lo, new_hi = iv.first_last(below, lo[todo], hi[todo])
        moved = (new_lo != lo[todo]) | (new_hi != hi[todo])
        lo[todo], hi[todo] = new_lo, new_hi
        # a contact whose samples stay the same would measure the same top again: it is done
        todo = todo[moved]
        if not len(todo):
            break
    settled = (hi > lo) & np.isfinite(top)  # a foot that never settles stays as detected
    lo, hi = np.where(settled, lo, a), np.where(settled, hi, b)
    prev_end = np.concatenate([[0], b[:-1]])
    next_start = np.concatenate([a[1:], [n]])
    with np.errstate(invalid="ignore"):
        fast_ok = known & (s < s_exit)

    # Growing takes a sample into the contact only within the contact's band by median and MAD
    # as well: a short contact's SD (a gallop's 6-8 samples) is widened by its own lifting
    # sample, which clipping cannot set aside, and would take in the end of the fall before it.
    med, mad = iv.median_mad(h, lo, hi)
    grow_top = np.fmin(top, med + np.fmax(p.refine_sigma * mad, p.refine_floor_leglen))
    grow_top = np.where(np.isfinite(grow_top), grow_top, top)

    def grows(f, r):
        with np.errstate(invalid="ignore"):
            return fast_ok[f] & (h[f] <= grow_top[r])

    rid = np.arange(len(a))
    moving = settled & (lo > prev_end)
    while moving.any():  # backwards, all contacts one frame per step
        r = rid[moving]
        ok = grows(lo[r] - 1, r)
        lo[r[ok]] -= 1
        moving[r[~ok]] = False
        moving &= lo > prev_end
    moving = settled & (hi < next_start)
    while moving.any():
        r = rid[moving]
        ok = grows(hi[r], r)
        hi[r[ok]] += 1
        moving[r[~ok]] = False
        moving &= hi < next_start
    # The impact is looked for from three frames before the detected start as well as the
    # refined one: a paw that lands and then settles, creeping, by a few millimetres (D1_007 LF
    # at 173: 0.7 cm above its level, 0.3 cm three frames later) is trimmed to where it rests,
    # after its landing.
    anchor = np.minimum(lo, np.maximum(a, prev_end))
    lo = _impact(h, lo, np.maximum(prev_end, np.minimum(lo, anchor) - 3),
                 np.minimum(hi - 1, lo + 3), p, measured, top, fast=~fast_ok)
    return iv.cover(lo, hi, n)


def settle(stance: np.ndarray, h: np.ndarray, s: np.ndarray, s_enter: np.ndarray,
           known: np.ndarray, fps: float, p: SupportParams) -> np.ndarray:
    """Touchdown is the first frame of contact, not the frame the paw stops moving: a paw that
    settles slowly (down within ``settle_height_leglen`` of the ground, slower than
    ``settle_speed`` of the enter speed threshold, no longer sinking faster than
    ``settle_sink_leglen_s``) is in contact although the refinement, measuring the contact's
    level on its resting frames, put those frames above its band. Each contact's start moves
    back over such frames (at most ``settle_max_s``, never into the contact before)."""
    a, b = iv.runs(stance)
    if not len(a):
        return stance
    n = len(stance)
    with np.errstate(invalid="ignore"):
        sink = np.concatenate([[0.0], h[:-1] - h[1:]]) * fps  # > 0 while descending into f
        sinking_next = np.concatenate([sink[1:], [0.0]])  # descent from f to f + 1
        ok = known & (h <= p.settle_height_leglen) & (s < p.settle_speed * s_enter) & \
            (sinking_next <= p.settle_sink_leglen_s)
    prev_end = np.concatenate([[0], b[:-1]])
    limit = np.maximum(prev_end, a - int(round(p.settle_max_s * fps)))
    return iv.cover(_extend(a, ok, limit, -1), b, n)


def roll(stance: np.ndarray, h: np.ndarray, s: np.ndarray, glide: np.ndarray,
         thresholds: tuple[np.ndarray, np.ndarray], known: np.ndarray, fps: float,
         p: SupportParams) -> np.ndarray:
    """Lift-off is where the foot leaves its footprint, not where its tip leaves its level: a
    tip that rises while it stays in place along the ground (slower along it than
    ``settle_speed`` of the enter speed threshold) is a foot pivoting on what is still down (a
    digitigrade paw leaving a stand: its metapodial inclines, and the tip, a point behind the
    toes of a toe-less skeleton, rises up to 2.5 cm in place). Each contact's end moves forward
    over such samples that the hysteresis holds (under the exit height and speed), at most
    ``settle_max_s``, never into the next contact."""
    a, b = iv.runs(stance)
    if not len(a):
        return stance
    n = len(stance)
    s_enter, s_exit = thresholds
    with np.errstate(invalid="ignore"):
        ok = known & (h < p.height_exit_leglen) & (s < s_exit) & \
            (glide < p.settle_speed * s_enter)
    next_start = np.concatenate([a[1:], [n]])
    limit = np.minimum(next_start, b + int(round(p.settle_max_s * fps)))
    return iv.cover(a, _extend(b, ok, limit, +1), n)


def _extend(edge: np.ndarray, ok: np.ndarray, limit: np.ndarray, step: int) -> np.ndarray:
    """Each contact's start (``step`` -1, backwards) or half-open end (+1, forwards) moved over
    the samples where ``ok`` holds, up to its ``limit``: all contacts one frame per step."""
    edge = edge.copy()
    moving = (limit - edge) * step > 0
    rid = np.arange(len(edge))
    while moving.any():
        r = rid[moving]
        grow = ok[edge[r] - 1] if step < 0 else ok[edge[r]]
        edge[r[grow]] += step
        moving[r[~grow]] = False
        moving &= (limit - edge) * step > 0
    return edge


def _impact(h: np.ndarray, lo: np.ndarray, first: np.ndarray, last: np.ndarray,
            p: SupportParams, measured: np.ndarray | None,
            top: np.ndarray | None = None, fast: np.ndarray | None = None) -> np.ndarray:
    """Touchdown at the impact: the frame near each contact's start where the foot's descent
    stops most sharply (largest upward second difference of its height).

    A paw keeps settling for a few millimetres after it lands (pads compress), so "reached its
    final level" is late; the end of the fall is not. Candidates are the frames within three of
    the current start whose height is under the exit threshold and whose four heights c-1 … c+2
    all measure the foot's extremity (``measured``: where its sample is missing the lowest
    point is another joint, and the height "falls" onto the extremity when it comes back); a
    kink under ``impact_min_leglen`` (noise) changes nothing.
    """
    n = len(h)
    out = lo.copy()
    if not len(lo):
        return out
    offsets = np.arange(-3 - IMPACT_BACK, 4)
    cand = lo[:, None] + offsets[None, :]  # (R, 7 + IMPACT_BACK)
    valid = (cand >= np.maximum(first, 1)[:, None]) & (cand <= np.minimum(last, n - 3)[:, None])
    c = np.clip(cand, 1, n - 3)
    before, here, next1, next2 = h[c - 1], h[c], h[c + 1], h[c + 2]
    with np.errstate(invalid="ignore"):
        fall = before - here
        kink = next1 - 2 * here + before
        # a fall that ends at c: the foot came down into c and stays down after it
        after_hi = np.maximum(next1, next2)
        after_lo = np.minimum(next1, next2)
        fall_pos = np.maximum(fall, 0)
        stays = (after_hi <= here + 0.25 * fall_pos) & (here - after_lo <= 0.5 * fall_pos)
        low = (here <= p.height_exit_leglen) & (fall > 0) & stays
    if measured is not None:
        valid &= measured[c - 1] & measured[c] & measured[c + 1] & measured[c + 2]
    score = np.where(valid & low & np.isfinite(kink), kink, -np.inf)
    best = np.argmax(score, axis=1)
    gain = score[np.arange(len(lo)), best]
    # The kink must stand out of the noise of a resting foot's height (its second differences
    # over all contacts), as well as exceed the floor.
    idx = iv.frames(lo, np.maximum(lo, last))
    idx = idx[(idx >= 1) & (idx <= n - 2)]
    rest = h[idx + 1] - 2 * h[idx] + h[idx - 1]
    rest = rest[np.isfinite(rest)]
    noise = 1.4826 * np.median(np.abs(rest - np.median(rest))) if len(rest) else 0.0
    strong = np.isfinite(gain) & (gain > max(p.impact_min_leglen, 4 * noise))
    c = cand[np.arange(len(lo)), best]
    # The kink's sample is the last of the fall; the foot met the ground at or before it only if
    # the fall's line (c-1 -> c) meets the settling's line (c+1 -> c+2) no later than c. When
    # they meet after c and the foot is above its contact's band (``top``) at c, it was still in
    # the air there (a dog's gallop paw 1-1.6 cm above its level, falling 4 cm a frame) and the
    # first frame of contact is c + 1.
    cc = np.clip(c, 1, n - 3)
    with np.errstate(invalid="ignore", divide="ignore"):
        v_fall = h[cc - 1] - h[cc]
        v_settle = h[cc + 1] - h[cc + 2]
        # fall: h[c] - v_fall x; settle: h[c+1] - v_settle (x - 1); they meet at x
        x = (h[cc] - h[cc + 1] - v_settle) / (v_fall - v_settle)
        above = np.ones(len(c), bool) if top is None else h[cc] > top  # not yet in its band
    if fast is not None and top is not None:
        # or inside it, well off the level, sweeping past faster than a foot that is down (a
        # gallop's paw 2.0 cm up at 226 cm/s; a landed paw 0.05 cm up, whose smoothed speed is
        # still the swing's, is down)
        above |= fast[cc] & (h[cc] > FAST_BAND * top)
    late = strong & above & (v_fall > v_settle) & (x > 0) & (c + 1 <= last) & np.isfinite(x)
    if measured is not None:
        late &= measured[np.clip(c + 1, 0, n - 1)]
    out[strong] = c[strong]
    out[late] = c[late] + 1
    return out


def bridge_unknown(stance: np.ndarray, known: np.ndarray, tip: np.ndarray, leg: float,
                    p: SupportParams, fps: float) -> np.ndarray:
    """A short unknown gap inside one support (the foot's extremity in the same place on both
    sides) does not split it: the support runs through, and the gap is still listed as unknown."""
    max_gap = max(2, int(round(p.bridge_unknown_s * fps)))
    gs, ge = iv.runs(~known)
    n = len(stance)
    inner = (gs > 0) & (ge < n) & (ge - gs <= max_gap)
    gs, ge = gs[inner], ge[inner]
    both = stance[gs - 1] & stance[ge]
    gs, ge = gs[both], ge[both]
    moved = np.linalg.norm(tip[ge] - tip[gs - 1], axis=-1) / leg
    still = moved <= p.bridge_max_move_leglen
    return stance | iv.cover(gs[still], ge[still], n)


def fill_non_steps(stance: np.ndarray, known: np.ndarray, tip: np.ndarray, leg: float,
                    belt: np.ndarray, p: SupportParams, fps: float) -> np.ndarray:
    """Merge supports separated by a brief 'swing' that did not carry the foot anywhere."""
    a, b = iv.runs(stance)
    if len(a) < 3:
        return stance
    gap_start, gap_end = b[:-1], a[1:]
    gaps = gap_end - gap_start
    short = gaps < 0.5 * np.median(gaps)
    # where the foot was at the end of one contact and at the start of the next
    moved = tip[gap_end] - tip[gap_start - 1] - belt * (gaps / fps)[:, None]
    dist = np.linalg.norm(moved, axis=-1) / leg
    # A step carries the foot about a stride; the longer steps of this limb say how far that is
    # (robust to the fragments being judged), and a quarter of it is no step.
    finite = dist[np.isfinite(dist)]
    typical = np.percentile(finite, 75) if len(finite) else 0.0
    limit = max(p.min_step_leglen, 0.25 * typical)
    fill = short & np.isfinite(dist) & (dist < limit)
    return stance | iv.cover(gap_start[fill], gap_end[fill], len(stance))
