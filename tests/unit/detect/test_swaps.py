"""Left/right identity swaps and doubled labels, injected into side-view tracks whose truth is
known (a `synth` motion seen from the side), then found and undone."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mkmquad_cli import find_limb_map
from mkmquad_cli.core.points import Points
from mkmquad_cli.detect.swaps import repair_swaps, side_pairs
from mkmquad_cli.gait.synth import SynthSpec, synthesize


def side_view(gait: str, fps: float = 30.0) -> Points:
    """The synth motion seen from its right side, in pixels-like units, with a confidence."""
    motion, _ = synthesize(SynthSpec(gait=gait, posture="unguligrade", fps=fps, strides=6,
                                     leg_length_m=1.0))
    pts = motion.points(units="m")
    xy = pts.positions[..., :2] * 300.0  # body frame: x forward, y up
    return Points(pts.names, xy, fps, up_axis="y", units="px",
                  confidence=np.ones(xy.shape[:2]), source=f"synth {gait}")


@pytest.mark.parametrize("gait", ["walk", "trot", "pace", "rotary_gallop"])
def test_clean_tracks_are_left_alone(gait):
    """Hooves cross in every side-view stride; a crossing is not a swap."""
    pts = side_view(gait)
    fixed, log = repair_swaps(pts, find_limb_map(pts))
    assert log == []
    np.testing.assert_array_equal(fixed.positions, pts.positions)


@pytest.mark.parametrize("seed", range(4))
def test_injected_swaps_and_doubled_labels_are_undone(seed):
    pts = side_view("walk")
    lm = find_limb_map(pts)
    rng = np.random.default_rng(seed)
    pos = pts.positions.copy()
    n = pts.n_frames
    pairs = side_pairs(pts, lm)
    hooves = [(i, j, leg) for i, j, leg in pairs[:1]] + [p for p in pairs if
                                                         p[0] == pts.index[lm.limbs["LH"].chain[-1]]]
    injected, doubled = [], []
    free = np.ones(n, bool)
    free[:4] = free[-4:] = False
    for _ in range(200):
        if len(injected) + len(doubled) >= 10:
            break
        i, j, leg = hooves[rng.integers(len(hooves))]
        f, length = int(rng.integers(4, n - 8)), int(rng.integers(1, 4))
        span = slice(f - 3, f + length + 3)
        apart = np.linalg.norm(pts.positions[span, i] - pts.positions[span, j], axis=1)
        if not free[span].all() or apart.min() < 0.3 * leg:
            continue  # where the hooves are close a swap changes (and means) nothing
        free[span] = False
        if rng.random() < 0.3:
            pos[f, i] = pos[f, j]  # both labels on the right hoof
            doubled.append((f, i))
        else:
            pos[f:f + length, [i, j]] = pos[f:f + length, [j, i]]
            injected.append((f, length, i, j))
    assert len(injected) >= 4 and doubled
    fixed, log = repair_swaps(replace(pts, positions=pos), lm)
    swaps = {(r.frame, r.length) for r in log if r.action == "swap"}
    drops = {(r.frame, pts.index[r.points[0]]) for r in log if r.action == "drop"}
    assert swaps == {(f, length) for f, length, _, _ in injected}
    assert drops == set(doubled)
    gone = np.zeros(pos.shape[:2], bool)
    for f, i in doubled:
        gone[f, i] = True
    assert np.isnan(fixed.positions[gone]).all() and (fixed.confidence[gone] == 0).all()
    np.testing.assert_array_equal(fixed.positions[~gone], pts.positions[~gone])


def test_side_pairs_match_the_legs_from_the_hoof_up():
    pts = side_view("trot")
    lm = find_limb_map(pts)
    pairs = side_pairs(pts, lm)
    names = {(pts.names[i], pts.names[j]) for i, j, _ in pairs}
    for a, b in (("LF", "RF"), ("LH", "RH")):
        assert (lm.limbs[a].chain[-1], lm.limbs[b].chain[-1]) in names
    assert all(leg > 0 for _, _, leg in pairs)
