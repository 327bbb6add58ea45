"""The hand-labelled truth files (tests/data/truth) are well formed and self-consistent."""

from __future__ import annotations

import tomllib

import pytest
from testdata import DATA

TRUTH = sorted((DATA / "truth").glob("*.toml"))


def test_every_clip_is_labelled():
    assert {p.stem for p in TRUTH} == {"D1_001", "D1_007", "D1_009", "D1_010", "walk1", "trot1",
                                       "jones_walk"}


@pytest.mark.parametrize("path", TRUTH, ids=lambda p: p.stem)
def test_truth_file_is_consistent(path):
    t = tomllib.loads(path.read_text())
    n, fps = t["frames"], t["fps"]
    assert fps > 0 and n > 0 and t["rule"] and t["judged_by"] and t["notes"]["doubts"]
    assert set(t["limbs"]) == {"LF", "RF", "LH", "RH"}
    for limb, lt in t["limbs"].items():
        st = lt["stance"]
        assert st, limb
        for (a, b), nxt in zip(st, st[1:] + [[n + 1, n + 1]], strict=True):
            assert 0 <= a < b <= n and b < nxt[0], (limb, a, b)      # ordered, disjoint, swing between
        assert lt["starts_in_stance"] == (st[0][0] == 0)
        assert lt["ends_in_stance"] == (st[-1][1] == n)
        assert lt["touchdown"] == [a for a, _ in st if a > 0]
        assert lt["lift_off"] == [b for _, b in st if b < n]
        for kind in ("touchdown", "lift_off"):
            # the crossing lies between the frame before the event and the event's frame
            for k, t_sub in zip(lt[kind], lt[kind + "_subframe"], strict=True):
                assert k - 1 <= t_sub <= k, (limb, kind, k, t_sub)
