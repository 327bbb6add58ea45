"""The vectorized interval helpers against plain loops on random masks."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import mkmquad_cli.intervals as iv

masks = st.lists(st.booleans(), min_size=1, max_size=60).map(np.array)


@settings(max_examples=300, deadline=None)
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
