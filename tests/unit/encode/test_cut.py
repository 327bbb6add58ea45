"""Cutting bouts and making seamless loops."""

from __future__ import annotations

import numpy as np
import pytest
from testdata import DOG_SAMPLE

from mkmquad_cli.core.source import Source
from mkmquad_cli.detect.limb_map import find_limb_map
from mkmquad_cli.encode.cut import bout_cycle, cut, posture_gap
from mkmquad_cli.encode.generic_skeleton import EncodeError
from mkmquad_cli.encode.reconstruct import reconstruct
from mkmquad_cli.encode.targets import original_target
from mkmquad_cli.gait.params import GaitParams
from mkmquad_cli.gait.synth import SynthSpec, synthesize
from mkmquad_cli.pipelines.classify import classify_detection
from mkmquad_cli.pipelines.detect import run_detect
from mkmquad_cli.pipelines.encode import encode_source
from mkmquad_cli.pipelines.load import load


def encoded(src):
    det = run_detect(src, find_limb_map(src.points))
    return encode_source(src, det), classify_detection(det, GaitParams())


@pytest.fixture(scope="module")
def dog():
    src = load(DOG_SAMPLE)
    nm, ga = encoded(src)
    return src, nm, ga


def seam_jerk(nm, looped):
    """Second difference of every joint across the seam (last frame -> next cycle's first),
    against the largest inside the loop: a seamless loop shows no kink."""
    x = reconstruct(looped, original_target(looped)).positions / nm.body_size
    disp = np.array(looped.loop["displacement"])
    nxt = x[:2] + disp
    seam = np.concatenate([x[-2:], nxt])
    acc_seam = np.abs(np.diff(seam, n=2, axis=0)).max()
    acc_inside = np.abs(np.diff(x, n=2, axis=0)).max()
    return acc_seam, acc_inside


def test_plain_cut_is_the_same_frames(dog):
    src, nm, ga = dog
    b = ga.bouts[1]
    piece = cut(nm, b.start, b.end)
    x = reconstruct(piece, original_target(piece)).positions
    np.testing.assert_allclose(x, src.points.positions[b.start:b.end], atol=1e-9 * nm.body_size)
    assert piece.loop is None


@pytest.mark.parametrize("bout", [0, 1])
def test_loops_of_the_real_dog_are_seamless(dog, bout):
    _, nm, ga = dog
    a, e = bout_cycle(nm, ga, bout)
    looped = cut(nm, a, e, loop=True)
    acc_seam, acc_inside = seam_jerk(nm, looped)
    assert acc_seam <= acc_inside
    # The cycle's own heading change is gone: it ends facing where it began.
    fwd = looped.body_matrices()[:, :, 0]
    assert np.degrees(np.arccos(np.clip(fwd[0] @ fwd[-1], -1, 1))) < 5.0


def test_synth_loop_keeps_the_stride_displacement():
    motion, truth = synthesize(SynthSpec(gait="trot", strides=4, heading_deg=30.0))
    src = Source(points=motion.points(units="m"), motion=motion)
    nm, ga = encoded(src)
    a, e = bout_cycle(nm, ga, 0)
    looped = cut(nm, a, e, loop=True)
    disp = np.linalg.norm(looped.loop["displacement"]) * nm.body_size
    assert disp == pytest.approx(truth.speed * (e - a) / truth.fps, rel=0.02)
    assert looped.loop["heading_removed_deg"] == pytest.approx(0.0, abs=0.5)
    # A steady synthetic trot closes on itself: the loop barely changes the posture.
    assert posture_gap(nm, a, e) < 0.02
    acc_seam, acc_inside = seam_jerk(nm, looped)
    assert acc_seam <= acc_inside


def test_bad_ranges_are_refused(dog):
    _, nm, _ = dog
    with pytest.raises(EncodeError, match="not inside the motion"):
        cut(nm, 10, nm.n_frames + 5)
    with pytest.raises(EncodeError, match="at least 4 frames"):
        cut(nm, 10, 12, loop=True)
