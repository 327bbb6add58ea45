"""Encoding on the generic skeleton and reconstruction on the same body: exact round trips."""

from __future__ import annotations

import numpy as np
import pytest
from testdata import DOG_SAMPLE, SAMPLES, shared_file

from mkmquad_cli.core.kinematics import forward_kinematics
from mkmquad_cli.core.source import Source
from mkmquad_cli.detect.limb_map import find_limb_map
from mkmquad_cli.encode.generic_skeleton import EncodeError
from mkmquad_cli.encode.reconstruct import reconstruct
from mkmquad_cli.encode.targets import original_target
from mkmquad_cli.gait.synth import SynthSpec, synthesize
from mkmquad_cli.pipelines.detect import run_detect
from mkmquad_cli.pipelines.encode import encode_source
from mkmquad_cli.pipelines.load import load

#: The issue's bar: every joint within 1e-6 of the body size.
ROUND_TRIP_BODY = 1e-6


def encoded(src: Source):
    return encode_source(src, run_detect(src, find_limb_map(src.points)))


def round_trip_error(src: Source) -> float:
    nm = encoded(src)
    r = reconstruct(nm, original_target(nm))
    again = forward_kinematics(r.motion.skeleton, r.motion.values)
    return float(np.abs(again - src.points.positions).max() / nm.body_size)


def synth_source(**kw) -> Source:
    motion, _ = synthesize(SynthSpec(**kw))
    return Source(points=motion.points(units="m"), motion=motion)


@pytest.mark.parametrize("name", ["D1_007_KAN01_001.bvh", "D1_010_KAN01_001.bvh"])
def test_round_trip_on_the_real_dog_clips(name):
    assert round_trip_error(load(shared_file(f"dog_mann/{name}"))) < ROUND_TRIP_BODY


def test_round_trip_on_the_bundled_dog_and_horse():
    assert round_trip_error(load(DOG_SAMPLE)) < ROUND_TRIP_BODY
    assert round_trip_error(load(SAMPLES / "synth_horse_gallop.bvh")) < ROUND_TRIP_BODY


@pytest.mark.parametrize("gait,posture", [("walk", "plantigrade"), ("trot", "digitigrade"),
                                          ("rotary_gallop", "unguligrade"),
                                          ("pace", "unguligrade")])
def test_round_trip_on_synth_with_noise_heading_and_slope(gait, posture):
    src = synth_source(gait=gait, posture=posture, noise_deg=2.0, heading_deg=37.0,
                       slope_deg=4.0, strides=3, fps=60.0)
    assert round_trip_error(src) < ROUND_TRIP_BODY


def test_dog_roles_and_the_missing_phalanx_rule():
    nm = encoded(load(DOG_SAMPLE))
    lf = nm.morphology["LF"]
    # The scapula (LeftShoulder) is a girdle segment; the leg starts at the shoulder joint.
    assert lf["joints"] == ["LeftArm", "LeftForeArm", "LeftHand", None, "LeftHand_end"]
    assert lf["phalanx"] == 0.0 and lf["metacarpal"] == pytest.approx(7.2)
    assert "LeftShoulder" in nm.segments
    # No phalanx joint: the distal part is rigid, s2 is 1 and the distal plane is unused.
    np.testing.assert_allclose(nm.leg_scalars[:, :, 1], 1.0, atol=1e-9)
    assert not nm.plane_distal.any()
    assert nm.body_size == pytest.approx(np.mean([40.2, 40.2, 44.8, 44.8]))


def test_normalized_channels_are_body_size_free():
    """The same motion at another scale and unit encodes to the same numbers."""
    a = encoded(synth_source(gait="trot", units="m", strides=2))
    b = encoded(synth_source(gait="trot", units="cm", strides=2))
    assert b.body_size == pytest.approx(100 * a.body_size)
    for key in ("leg_scalars", "leg_direction", "plane_upper", "spine_points", "root_position"):
        np.testing.assert_allclose(a.arrays[key], b.arrays[key], atol=1e-9)
    for key in ("leg_direction", "plane_leg", "plane_upper", "spine_lateral"):
        np.testing.assert_allclose(np.linalg.norm(a.arrays[key], axis=-1), 1.0, atol=1e-9)
    assert np.all(a.leg_scalars <= 1 + 1e-9) and np.all(a.leg_scalars > 0)


def test_support_and_pattern_are_stored():
    nm = encoded(synth_source(gait="walk", posture="plantigrade", strides=3))
    assert nm.pattern["pattern"] == "plantigrade"
    assert set(np.unique(nm.support)) <= {0, 1, 2}
    duty = (nm.support == 1).mean(axis=0)
    assert np.all((duty > 0.5) & (duty < 0.9))  # a walk


def test_points_with_a_hierarchy_encode_like_the_bvh():
    src = synth_source(gait="trot", strides=2)
    det = run_detect(src, find_limb_map(src.points))
    a = encode_source(src, det)
    b = encode_source(Source(points=src.points), det)
    for key in ("leg_scalars", "leg_direction", "plane_upper", "spine_points", "root_position"):
        np.testing.assert_allclose(a.arrays[key], b.arrays[key], atol=1e-9)
    assert b.skeleton is None


def test_missing_samples_are_refused():
    src = synth_source(strides=1)
    pos = src.points.positions.copy()
    pos[3, 7] = np.nan
    from dataclasses import replace

    bad = Source(points=replace(src.points, positions=pos))  # points with a hierarchy, no BVH
    det = run_detect(src, find_limb_map(src.points))
    with pytest.raises(EncodeError, match="missing at frame 3"):
        encode_source(bad, det)


def test_blocks_and_threads_do_not_change_the_result(monkeypatch):
    """Small blocks (many seams) and two threads give what one big block gives; the Euler
    channels stay continuous across block seams."""
    import mkmquad_cli.encode.reconstruct as rec

    src = load(DOG_SAMPLE)
    nm = encoded(src)
    target = original_target(nm)
    whole = reconstruct(nm, target)
    monkeypatch.setattr(rec, "BLOCK_FRAMES", 64)
    for threads in (1, 2):
        parts = reconstruct(nm, target, threads=threads)
        np.testing.assert_allclose(parts.points, whole.points, atol=1e-12 * nm.body_size)
        np.testing.assert_allclose(parts.motion.values, whole.motion.values, atol=1e-9)
        assert parts.clamped == whole.clamped
    jumps = np.abs(np.diff(whole.motion.values[:, 3:], axis=0))
    assert jumps.max() < 180.0  # no 360° wrap left in any angle curve


def test_posture_only_places_every_joint_where_the_full_walk_does():
    """Without channels the walk skips the rotations no position needs; the positions must not
    change, on the source's own body and on another one (a synth horse: other spine, girdles)."""
    from mkmquad_cli.encode.targets import skeleton_target

    nm = encoded(load(DOG_SAMPLE))
    horse, _ = synthesize(SynthSpec(gait="walk", posture="unguligrade", leg_length_m=1.5,
                                    strides=1))
    for target in (original_target(nm), skeleton_target(horse, find_limb_map(horse.points()))):
        full = reconstruct(nm, target)
        posture = reconstruct(nm, target, channels=False)
        scale = target.generic.body_size
        np.testing.assert_allclose(posture.points, full.points, atol=1e-12 * scale)
        assert posture.clamped == full.clamped
        assert not posture.motion.values.any()  # no channels asked, none written
