"""The vectorized interval helpers against plain loops on random masks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tiers import cases

import mkmquad_cli.core.intervals as iv

masks = st.lists(st.booleans(), min_size=1, max_size=60).map(np.array)


@pytest.mark.slow
@settings(max_examples=cases(300, fast=60), deadline=None)
@given(m=masks, seed=st.integers(0, 10_000))
def test_helpers_match_loops(m, seed):
    rng = np.random.default_rng(seed)
    n = len(m)
    ok = rng.random(n) < 0.4
    allowed = rng.random(n) < 0.8
    s, e = iv.runs(m)
    assert iv.cover(s, e, n).tolist() == m.tolist()
    f, last = iv.first_last(ok, s, e)
    for i, (a, b) in enumerate(zip(s, e, strict=True)):
        hits = [x for x in range(a, b) if ok[x]]
        assert (f[i], last[i]) == ((hits[0], hits[-1] + 1) if hits else (b, b))
    ref = m.copy()
    gs, ge = iv.runs(~m)
    for a, b in zip(gs, ge, strict=True):
        if a > 0 and b < n and b - a <= 3 and allowed[a:b].all():
            ref[a:b] = True
    assert iv.fill_gaps(m, allowed, 3).tolist() == ref.tolist()
    short = iv.drop_short(m, 3)
    ref = m.copy()
    for a, b in zip(s, e, strict=True):
        if b - a < 3:
            ref[a:b] = False
    assert short.tolist() == ref.tolist()
    v = rng.normal(size=n)
    med, _ = iv.median_mad(v, s, e)
    mean = iv.segment_mean(v, s, e)
    for i, (a, b) in enumerate(zip(s, e, strict=True)):
        assert np.isclose(med[i], np.median(v[a:b])) and np.isclose(mean[i], v[a:b].mean())


def test_hysteresis_starts_at_the_first_enter_of_each_run():
    enter = np.array([0, 0, 1, 0, 0, 0, 0, 1, 0, 0], bool)
    keep = np.array([0, 1, 1, 1, 0, 1, 1, 1, 1, 0], bool)
    assert iv.hysteresis(enter, keep).astype(int).tolist() == [0, 0, 1, 1, 0, 0, 0, 1, 1, 0]


intervals = st.lists(st.tuples(st.integers(-3, 45), st.integers(0, 12)), max_size=8)


@settings(max_examples=cases(300, fast=60), deadline=None)
@given(spans=intervals, n=st.integers(0, 40), seed=st.integers(0, 10_000))
def test_cover_and_first_last_on_any_intervals(spans, n, seed):
    """Overlapping, unsorted, empty and out-of-range intervals as well as the sorted disjoint
    ones the detectors make (cover has a fast path for those)."""
    rng = np.random.default_rng(seed)
    s = np.array([a for a, _ in spans], np.int64)
    e = s + np.array([w for _, w in spans], np.int64)
    ref = np.zeros(n, bool)
    for a, b in zip(s, e, strict=True):
        ref[max(a, 0):max(min(b, n), 0)] = True
    assert iv.cover(s, e, n).tolist() == ref.tolist()
    if n:
        ok = rng.random(n) < 0.4
        inside = (s >= 0) & (e <= n)
        f, last = iv.first_last(ok, s[inside], e[inside])
        for i, (a, b) in enumerate(zip(s[inside], e[inside], strict=True)):
            hits = [x for x in range(a, b) if ok[x]]
            assert (f[i], last[i]) == ((hits[0], hits[-1] + 1) if hits else (b, b))


@settings(max_examples=cases(200, fast=60), deadline=None)
@given(m=masks, seed=st.integers(0, 10_000))
def test_clipped_mean_std_matches_a_loop(m, seed):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=len(m))
    v[rng.random(len(m)) < 0.1] = np.nan
    v[rng.random(len(m)) < 0.1] += 50.0  # outliers to clip
    s, e = iv.runs(m)
    mean, std = iv.clipped_mean_std(v, s, e, clip=2.0, iterations=4)
    for i, (a, b) in enumerate(zip(s, e, strict=True)):
        x = v[a:b]
        use = np.isfinite(x)
        mu = sd = np.nan
        for _ in range(4):
            if not use.any():
                mu = sd = np.nan
                break
            mu, sd = x[use].mean(), x[use].std()
            new = np.isfinite(x) & (np.abs(x - mu) <= 2.0 * sd + 1e-300)
            if (new == use).all():
                break
            use = new
        assert np.isclose(mean[i], mu, equal_nan=True) and np.isclose(std[i], sd, equal_nan=True)
