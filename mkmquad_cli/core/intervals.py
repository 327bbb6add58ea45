"""Half-open frame intervals ``[start, end)`` and per-interval statistics, vectorized.

Support detection and the gait analysis handle thousands of contacts in an hour of capture; every
helper here works on all intervals at once (no Python loop per interval or per frame).
"""

from __future__ import annotations

import numpy as np


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Starts and ends of the runs of True in ``mask``."""
    m = np.asarray(mask, bool)
    padded = np.concatenate([[False], m, [False]])
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return edges[::2].astype(np.int64), edges[1::2].astype(np.int64)


def run_list(mask: np.ndarray) -> list[tuple[int, int]]:
    return as_list(*runs(mask))


def as_list(starts: np.ndarray, ends: np.ndarray) -> list[tuple[int, int]]:
    """Interval arrays as the ``[(start, end), ...]`` lists the results carry."""
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def cover(starts: np.ndarray, ends: np.ndarray, n: int) -> np.ndarray:
    """Mask of length ``n`` that is True inside any of the intervals."""
    starts = np.clip(np.asarray(starts, np.int64), 0, n)
    ends = np.clip(np.asarray(ends, np.int64), 0, n)
    if np.all(ends >= starts) and np.all(starts[1:] >= ends[:-1]):
        # sorted and disjoint (the common case): alternate runs of False and True
        edges = np.empty(2 * len(starts) + 2, np.int64)
        edges[0], edges[1:-1:2], edges[2:-1:2], edges[-1] = 0, starts, ends, n
        return np.repeat(np.tile([False, True], len(starts) + 1)[:-1], np.diff(edges))
    d = np.bincount(starts, minlength=n + 1) - np.bincount(ends, minlength=n + 1)
    return np.cumsum(d[:-1]) > 0


def members(starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frame indices of all intervals concatenated, and the interval each belongs to."""
    lengths = np.maximum(np.asarray(ends, np.int64) - np.asarray(starts, np.int64), 0)
    return frames(starts, ends), np.repeat(np.arange(len(lengths)), lengths)


def frames(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Frame indices of all intervals concatenated (`members` without the intervals)."""
    starts = np.asarray(starts, np.int64)
    lengths = np.maximum(np.asarray(ends, np.int64) - starts, 0)
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]) if len(lengths) else lengths
    # the n-th member of interval g is frame starts[g] + (n - offsets[g])
    idx = np.arange(int(lengths.sum()), dtype=np.int64)
    idx += np.repeat(starts - offsets, lengths)
    return idx


def median_mad(values: np.ndarray, starts: np.ndarray, ends: np.ndarray):
    """Median and robust SD (1.4826 MAD) of the finite ``values`` inside each interval (NaN for
    an interval with none)."""
    idx, gid = members(starts, ends)
    v = values[idx]
    ok = np.isfinite(v)
    v, gid = v[ok], gid[ok]
    k = len(starts)
    med = _grouped_median(v, gid, k)
    mad = _grouped_median(np.abs(v - med[gid]), gid, k) if len(v) else np.full(k, np.nan)
    return med, 1.4826 * mad


def clipped_mean_std(values: np.ndarray, starts: np.ndarray, ends: np.ndarray,
                     clip: float = 2.5, iterations: int = 5):
    """Sigma-clipped mean and SD of the finite ``values`` inside each interval: samples beyond
    ``clip`` SDs of their interval's mean are set aside and the statistics redone, up to
    ``iterations`` times. Robust to a minority of outliers (a lifting foot at a contact's ends).

    The intervals' samples are gathered one after the other, so each sum is a sequential
    ``reduceat``; each round redoes only the intervals whose samples in use changed in the last
    (an interval's statistics depend on its own samples alone, so the others' stand)."""
    starts = np.asarray(starts, np.int64)
    lengths = np.maximum(np.asarray(ends, np.int64) - starts, 0)
    k = len(starts)
    mean = np.full(k, np.nan)
    std = np.full(k, np.nan)
    full = np.flatnonzero(lengths > 0)
    if not len(full):
        return mean, std
    idx = frames(starts, starts + lengths)
    v = values[idx]
    use = np.isfinite(v)
    complete = bool(use.all())
    counts = lengths[full]  # the intervals in play (``full``): their samples, block by block
    for i in range(iterations):
        offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
        w = np.empty(len(v))
        if complete and i == 0:  # every sample in use: the counts are the lengths
            cnt = counts.astype(float)
            s1 = np.add.reduceat(v, offsets)
            np.multiply(v, v, out=w)
        else:
            if complete:
                np.multiply(v, use, out=w)
            else:
                w = np.where(use, v, 0.0)
            cnt = np.add.reduceat(use, offsets, dtype=np.int64).astype(float)
            s1 = np.add.reduceat(w, offsets)
            w *= w
        s2 = np.add.reduceat(w, offsets)
        with np.errstate(invalid="ignore", divide="ignore"):
            m = s1 / cnt
            sd = np.sqrt(np.maximum(s2 / cnt - m**2, 0.0))
        mean[full], std[full] = m, sd
        if i == iterations - 1:
            break
        with np.errstate(invalid="ignore"):
            dev = np.subtract(v, np.repeat(m, counts), out=w)
            np.abs(dev, out=dev)
            # (a NaN sample compares False: never used)
            new_use = dev <= np.repeat(clip * sd + 1e-300, counts)
        changed = np.logical_or.reduceat(new_use != use, offsets)
        if not changed.any():
            break
        keep = np.repeat(changed, counts)
        v, use = v[keep], new_use[keep]
        full, counts = full[changed], counts[changed]
    return mean, std


def _grouped_median(v: np.ndarray, gid: np.ndarray, k: int) -> np.ndarray:
    out = np.full(k, np.nan)
    if not len(v):
        return out
    order = np.lexsort((v, gid))
    v, gid = v[order], gid[order]
    counts = np.bincount(gid, minlength=k)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    has = counts > 0
    lo = first[has] + (counts[has] - 1) // 2
    hi = first[has] + counts[has] // 2
    out[has] = (v[lo] + v[hi]) / 2
    return out


def segment_mean(values: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """NaN-aware mean of ``values`` (frames, ...) over each interval, by cumulative sums."""
    v = np.asarray(values, float)
    ok = np.isfinite(v)
    c = np.concatenate([np.zeros((1,) + v.shape[1:]), np.cumsum(np.where(ok, v, 0.0), 0)])
    n = np.concatenate([np.zeros((1,) + v.shape[1:]), np.cumsum(ok, 0)])
    with np.errstate(invalid="ignore", divide="ignore"):
        return (c[ends] - c[starts]) / (n[ends] - n[starts])


def first_last(ok: np.ndarray, starts: np.ndarray, ends: np.ndarray):
    """First and last index (exclusive end) of True in ``ok`` within each interval; an interval
    with none gets ``(end, end)``. By counting the hits before each end: the first hit of
    ``[s, e)`` is hit number ``#hits < s``, its last is number ``#hits < e`` minus one."""
    starts = np.asarray(starts, np.int64)
    ends = np.asarray(ends, np.int64)
    first, last = ends.copy(), ends.copy()
    ok = np.asarray(ok, bool)
    hits = np.flatnonzero(ok)
    if not len(hits) or not len(starts):
        return first, last
    c0, c1 = np.searchsorted(hits, starts), np.searchsorted(hits, ends)
    some = c1 > c0
    first[some] = hits[c0[some]]
    last[some] = hits[c1[some] - 1] + 1
    return first, last


def hysteresis(enter: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """True from the first ``enter`` of each run of ``keep | enter`` to the run's end."""
    keep = np.asarray(keep, bool) | np.asarray(enter, bool)
    starts, ends = runs(keep)
    first, _ = first_last(np.asarray(enter, bool), starts, ends)
    return cover(first, ends, len(keep))


def fill_gaps(mask: np.ndarray, allowed: np.ndarray, max_len: int) -> np.ndarray:
    """Close the gaps of at most ``max_len`` frames between two runs, where all ``allowed``."""
    if max_len < 1:
        return mask
    gs, ge = runs(~np.asarray(mask, bool))
    inner = (gs > 0) & (ge < len(mask)) & (ge - gs <= max_len)
    if np.any(inner):
        a, b = gs[inner], ge[inner]
        allowed = np.asarray(allowed, bool)
        if not allowed.all():
            not_allowed = np.concatenate([[0], np.cumsum(~allowed)])
            keep = (not_allowed[b] - not_allowed[a]) == 0
            a, b = a[keep], b[keep]
        return mask | cover(a, b, len(mask))
    return mask


def drop_short(mask: np.ndarray, min_len: int) -> np.ndarray:
    """Remove the runs shorter than ``min_len`` frames."""
    if min_len <= 1:
        return mask
    s, e = runs(mask)
    long = e - s >= min_len
    return cover(s[long], e[long], len(mask))
