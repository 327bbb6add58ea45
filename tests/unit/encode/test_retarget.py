"""Retargeting to other morphologies: planted feet on the ground, reachable legs, the target's
posture, and the same gait detected back on the result."""

from __future__ import annotations

import numpy as np
import pytest
from testdata import DOG_SAMPLE, SAMPLES

from mkmquad_cli.core.intervals import run_list
from mkmquad_cli.core.kinematics import forward_kinematics
from mkmquad_cli.core.limbs import LIMBS
from mkmquad_cli.core.source import Source
from mkmquad_cli.detect.limb_map import find_limb_map
from mkmquad_cli.encode.retarget import RAISED_MIN_LEGLEN, _Ground, retarget
from mkmquad_cli.encode.targets import skeleton_target
from mkmquad_cli.gait.params import GaitParams
from mkmquad_cli.gait.synth import SynthSpec, synthesize
from mkmquad_cli.pipelines.classify import classify_detection
from mkmquad_cli.pipelines.detect import run_detect
from mkmquad_cli.pipelines.encode import encode_source
from mkmquad_cli.pipelines.load import load

#: The issue's bar: stance feet slide at most 1% of the leg length and stay on the ground.
SLIDE_LEGLEN = 0.01


def encoded(src):
    det = run_detect(src, find_limb_map(src.points))
    return encode_source(src, det), det


def synth_target(posture, leg_m):
    motion, _ = synthesize(SynthSpec(gait="walk", posture=posture, leg_length_m=leg_m,
                                     strides=2))
    return skeleton_target(motion, find_limb_map(motion.points()))


def dog_target():
    src = load(DOG_SAMPLE)
    return skeleton_target(src.motion, find_limb_map(src.points))


CASES = {
    "dog_on_horse": (lambda: load(DOG_SAMPLE), lambda: synth_target("unguligrade", 1.5),
                     "unguligrade"),
    "dog_on_bear": (lambda: load(DOG_SAMPLE), lambda: synth_target("plantigrade", 0.9),
                    "plantigrade"),
    "horse_on_dog": (lambda: load(SAMPLES / "synth_horse_gallop.bvh"), dog_target, "digitigrade"),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    make_src, make_target, pattern = CASES[request.param]
    src = make_src()
    nm, det = encoded(src)
    target = make_target()
    result = retarget(nm, target, pattern)
    positions = forward_kinematics(result.motion.skeleton, result.motion.values)
    return request.param, src, nm, det, target, result, positions, pattern


def test_feet_stay_planted_on_the_ground(case):
    _, _, nm, _, target, result, pos, _ = case
    ground = _Ground(nm, target.generic.body_size)
    phases = 0
    for j, k in enumerate(LIMBS):
        leg = target.generic.legs[k]
        tip = pos[:, leg.joints[4]]
        for a, b in run_list(nm.support[:, j] == 1):
            phases += 1
            slide = np.linalg.norm(tip[a:b] - tip[a:b].mean(axis=0), axis=1).max()
            assert slide <= SLIDE_LEGLEN * leg.full, (k, a, b)
            assert np.abs(ground.height(tip[a:b])).max() <= SLIDE_LEGLEN * leg.full
    assert phases >= 20
    assert np.isfinite(pos).all()


def test_legs_stay_in_reach(case):
    _, _, nm, _, target, result, pos, _ = case
    stance_frames = int((nm.support == 1).sum())
    assert sum(result.clamped.values()) <= 0.01 * stance_frames
    for k in LIMBS:  # the realized legs never stretch: shoulder-wrist within the upper leg
        leg = target.generic.legs[k]
        d = np.linalg.norm(pos[:, leg.joints[2]] - pos[:, leg.joints[0]], axis=1)
        assert d.max() <= leg.upper * (1 + 1e-9)


def test_the_target_posture_decides_what_lies_on_the_ground(case):
    name, _, nm, _, target, _, pos, pattern = case
    ground = _Ground(nm, target.generic.body_size)
    for j, k in enumerate(LIMBS):
        leg = target.generic.legs[k]
        stance = nm.support[:, j] == 1
        wrist_h = ground.height(pos[stance, leg.joints[2]]) / leg.full
        if pattern == "plantigrade":  # metapodials down
            assert np.abs(wrist_h).max() < 1e-6
        else:  # metapodials raised
            assert wrist_h.min() >= RAISED_MIN_LEGLEN - 1e-9
        if leg.joints[3] is not None:
            phal_h = ground.height(pos[stance, leg.joints[3]]) / leg.full
            if pattern == "unguligrade":
                assert phal_h.min() >= RAISED_MIN_LEGLEN - 1e-9
            else:
                assert np.abs(phal_h).max() < 1e-6


def test_detect_and_classify_find_the_same_gait_and_the_target_posture(case, tmp_path):
    name, _, nm, det, target, result, _, pattern = case
    from mkmquad_cli.io.bvh import write_bvh

    path = tmp_path / f"{name}.bvh"
    write_bvh(result.motion, path)
    out = load(path)
    det2 = run_detect(out, find_limb_map(out.points))
    assert det2.support.pattern == pattern
    gaits = {b.gait for b in classify_detection(det, GaitParams()).bouts}
    gaits2 = {b.gait for b in classify_detection(det2, GaitParams()).bouts}
    assert gaits2 & gaits, (gaits, gaits2)


def test_same_body_needs_no_constraint():
    """Retargeting onto the source's own skeleton is the identity."""
    src = load(SAMPLES / "synth_horse_gallop.bvh")
    nm, _ = encoded(src)
    own = skeleton_target(src.motion, find_limb_map(src.points))
    result = retarget(nm, own, "unguligrade")
    err = np.abs(result.positions - src.points.positions).max() / nm.body_size
    assert err < 1e-6
    assert sum(result.clamped.values()) == 0


def test_synth_motion_at_another_size_keeps_its_footprint_spacing():
    """A trot retargeted onto the same build at 1.5x: footprints planted, travel ~1.5x."""
    motion, _ = synthesize(SynthSpec(gait="trot", posture="digitigrade", strides=4))
    src = Source(points=motion.points(units="m"), motion=motion)
    nm, _ = encoded(src)
    big, _ = synthesize(SynthSpec(gait="walk", posture="digitigrade", leg_length_m=0.75,
                                  strides=1))
    result = retarget(nm, skeleton_target(big, find_limb_map(big.points())), "digitigrade")
    travel_src = np.ptp(src.points.positions[:, 0, 0])
    travel = np.ptp(result.positions[:, 0, 0])
    assert travel == pytest.approx(1.5 * travel_src, rel=0.05)
