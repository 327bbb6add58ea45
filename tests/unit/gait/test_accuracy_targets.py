"""The synthetic targets of issue 16, asserted on the fast subset of benchmarks/accuracy.py
(the whole grid and the real clips: `python benchmarks/accuracy.py`, docs/accuracy.md)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))

import accuracy  # noqa: E402


@pytest.fixture(scope="module")
def fast_rows():
    return [(s, accuracy.synth_case(s)) for s in accuracy.synth_grid(fast=True)]


@pytest.mark.slow
@pytest.mark.parametrize("fps,points", [(30.0, 4.0), (60.0, 2.0)])
def test_synthetic_targets(fast_rows, fps, points):
    p = accuracy.pool([r for s, r in fast_rows if s.fps == fps])
    assert p["gait_n"] >= 30 and p["gait_ok"] == p["gait_n"], p["confusions"]
    assert p["lead_n"] >= 9 and p["lead_ok"] == p["lead_n"]
    assert p["beta"].max() <= points and p["d"].max() <= points
    assert np.median(p["td"]) <= 0.5 and np.percentile(p["td"], 95) <= 1.0
    assert p["lost"] == 0, p["lost_why"]
    assert p["steady_blank"] == 0


@pytest.mark.slow
def test_touchdown_at_240_fps_is_where_the_foot_meets_the_ground():
    # At 240 fps a large animal's landing falls less than the contact band in a frame: the
    # events were placed where the fall entered the band, ~1.1 frames early (p95 1.04 frames
    # over the grid), now where it meets the contact's level.
    rows = [(s, accuracy.synth_case(s)) for s in accuracy.synth_grid(fast=False)
            if s.fps == 240.0]
    clean = accuracy.pool([r for s, r in rows if s.noise_deg == 0.0 and s.leg_length_m == 0.5])
    assert np.median(clean["td"]) <= 0.1 and np.median(clean["lo"]) <= 0.1
    assert np.percentile(clean["td"], 90) <= 0.3, np.percentile(clean["td"], 90)
    every = accuracy.pool([r for _, r in rows])  # the target: p95 within a frame at every rate
    assert np.percentile(every["td"], 95) <= 1.0 and np.median(every["td"]) <= 0.5


def test_the_labels_resolution_scores_by_hand():
    # A stance [10, 20) labelled, [11, 21) detected: 9 frames shared of 10 + 10 (F1 0.9); with
    # each labelled end free to move a frame the two agree; the crossings 10.4 and 20.2 lie
    # within half a frame of the frames off (10 and 20), 9.4 and 19.3 do not.
    n, window = 40, (0, 40)
    assert accuracy.stance_f1([(10, 20)], [(11, 21)], n, window) == pytest.approx(0.9)
    assert accuracy.f1_within([(10, 20)], [(11, 21)], n, window) == 1.0
    assert accuracy.f1_within([(10, 20)], [(12, 21)], n, window) == pytest.approx(18 / 19)
    assert accuracy.near_crossings([(10, 20)], [(11, 21)], [10.4, 20.2], n, window) == (2, 2)
    assert accuracy.near_crossings([(10, 20)], [(11, 21)], [9.4, 19.3], n, window) == (2, 0)
