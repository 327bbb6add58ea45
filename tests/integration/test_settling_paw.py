"""Touchdown on a settling paw and on a paw sweeping in at speed (issue 30.4), against the hand
labels of tests/data/truth: the named cases of benchmarks/accuracy.py, and stance F1 per limb
where it reaches 0.97."""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from testdata import shared_file

from mkmquad_cli import find_limb_map, load
from mkmquad_cli.pipelines.detect import run_detect

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

import accuracy  # noqa: E402

_support: dict = {}


def support(clip):
    if clip not in _support:
        t = tomllib.loads((accuracy.TRUTH / f"{clip}.toml").read_text())
        src = load(shared_file(t["source"]), accuracy.REAL[clip])
        _support[clip] = (t, run_detect(src, find_limb_map(src.points)).support)
    return _support[clip]


@pytest.mark.parametrize("clip,limb,event,frame,what", accuracy.CASES)
def test_named_case_within_half_a_frame_of_its_label(clip, limb, event, frame, what):
    t, sup = support(clip)
    lt = t["limbs"][limb]
    true = lt[f"{event}_subframe"][lt[event].index(frame)]
    found = np.asarray(sup.limbs[limb].touchdown_t if event == "touchdown"
                       else sup.limbs[limb].lift_off_t, float)
    got = found[np.argmin(np.abs(np.nan_to_num(found, nan=-1e9) - true))]
    assert abs(got - true) <= 0.5, (what, got, true)
    starts = [a for a, _ in sup.limbs[limb].stance]
    assert frame in starts  # the first frame in contact is the labelled one


@pytest.mark.parametrize("clip,limbs", [("D1_007", "LF RF LH RH"), ("D1_001", "LF RF LH RH"),
                                        ("D1_009", "LF RF LH RH"), ("D1_010", "LF RF")])
def test_stance_f1_at_least_097(clip, limbs):
    """Where the target of issue 30.4 is met (docs/accuracy.md says where it is not: D1_010's
    hind paws, whose gallop stances of 6-8 frames disagree with the labels by one frame at an
    end, within the labels' own resolution)."""
    t, sup = support(clip)
    for k in limbs.split():
        lt = t["limbs"][k]
        events = lt["touchdown"] + lt["lift_off"]
        f1 = accuracy.stance_f1([tuple(iv) for iv in lt["stance"]], sup.limbs[k].stance,
                                t["frames"], (min(events), max(events)))
        assert f1 >= 0.97, (clip, k, f1)


#: The first lift-off of a hind paw leaving a stand or a sit (its labelled frame): the tip rises
#: 1.5-2.5 cm in place before the paw moves (`contacts.roll`); the stance ended where it left its
#: level, 5-13 frames early.
FIRST_STEPS = [("D1_009", "LH", 185), ("D1_009", "RH", 165), ("D1_010", "LH", 386),
               ("D1_010", "RH", 385)]


@pytest.mark.parametrize("clip,limb,lift_off", FIRST_STEPS)
def test_a_paw_leaving_a_stand_lifts_off_where_it_moves(clip, limb, lift_off):
    t, sup = support(clip)
    assert lift_off in t["limbs"][limb]["lift_off"]
    ends = np.array([b for _, b in sup.limbs[limb].stance])
    assert np.min(np.abs(ends - lift_off)) <= 2  # the labels' doubt on first steps: +-2 frames
