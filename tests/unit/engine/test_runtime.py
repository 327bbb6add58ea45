"""The engine's runtime step: a mixed crowd on flat, sloped and bumpy ground, every foot planted
on the terrain during support, every segment at its length, travelling at the loop's speed."""

from __future__ import annotations

import numpy as np
import pytest

from mkmquad_cli.core.source import Source
from mkmquad_cli.detect.limb_map import find_limb_map
from mkmquad_cli.encode.targets import skeleton_target
from mkmquad_cli.engine.runtime import Crowd, MotionBank
from mkmquad_cli.engine.terrain import Flat, HeightMap, Slope
from mkmquad_cli.gait.synth import SynthSpec, synthesize
from mkmquad_cli.pipelines.cut import source_loop

FPS = 60.0


@pytest.fixture(scope="module")
def trot_loop():
    m, truth = synthesize(SynthSpec(gait="trot", posture="digitigrade", strides=4, fps=FPS))
    return source_loop(Source(points=m.points(units="m"), motion=m)), truth


def body(posture, leg_m):
    m, _ = synthesize(SynthSpec(gait="walk", posture=posture, leg_length_m=leg_m, strides=1))
    return skeleton_target(m, find_limb_map(m.points()))


@pytest.fixture(scope="module")
def bodies():
    return [body("digitigrade", 0.5), body("unguligrade", 1.4), body("plantigrade", 0.9)]


TERRAINS = {"flat": Flat(0.2), "slope": Slope(6.0, 30.0),
            "bumps": HeightMap(np.random.default_rng(1).normal(0, 0.04, (60, 60)), cell=0.4)}


def run(crowd, steps):
    poses = [crowd.step(k / FPS).copy() for k in range(steps)]  # a step reuses its arrays
    return poses


@pytest.mark.parametrize("name", sorted(TERRAINS))
def test_feet_are_planted_on_the_terrain(trot_loop, bodies, name):
    loop, _ = trot_loop
    terrain = TERRAINS[name]
    crowd = Crowd.of(MotionBank.of({"trot": loop}), bodies, terrain,
                     position=np.array([[1.0, 0, 1.0], [1.0, 0, 5.0], [1.0, 0, 9.0]]).T,
                     start_s=np.array([0.0, 0.13, 0.31]))
    poses = run(crowd, 240)
    ext = np.array([p.extremity for p in poses])  # (T, 3, 4, C)
    stance = np.array([p.stance for p in poses])  # (T, 4, C)
    assert 0.3 < stance.mean() < 0.6
    leg = crowd.upper + crowd.distal  # (4, C)
    phases = 0
    for j in range(4):
        for c in range(3):
            on = np.flatnonzero(np.diff(np.concatenate([[0], stance[:, j, c], [0]]).astype(int)))
            for a, b in zip(on[::2], on[1::2], strict=True):
                x = ext[a:b, :, j, c]
                phases += 1
                assert np.linalg.norm(x - x[0], axis=1).max() <= 0.01 * leg[j, c]
                assert np.abs(x[:, 1] - terrain(x[:, 0], x[:, 2])).max() <= 0.01 * leg[j, c]
    assert phases > 30
    swing = ~stance
    below = ext[:, 1][swing] - terrain(ext[:, 0][swing], ext[:, 2][swing])
    assert below.min() >= -1e-9  # swinging feet never go through the ground


def test_segments_keep_their_lengths_and_the_crowd_travels_at_the_loop_speed(trot_loop, bodies):
    loop, truth = trot_loop
    crowd = Crowd.of(MotionBank.of({"trot": loop}), bodies, Flat())
    poses = run(crowd, 180)
    p = poses[-1]
    for seg, (a, b) in enumerate([("shoulder", "elbow"), ("elbow", "wrist")]):
        d = np.linalg.norm(getattr(p, b) - getattr(p, a), axis=0)
        np.testing.assert_allclose(d[~p.clamped], crowd.lengths[seg][~p.clamped], rtol=1e-6)
    travelled = np.linalg.norm(poses[-1].root - poses[60].root, axis=0)  # over 2 s
    per_size = travelled / crowd.size / 2.0  # body sizes per second
    np.testing.assert_allclose(per_size, per_size[0], rtol=1e-6)  # same gait, same pace
    assert per_size[0] == pytest.approx(truth.speed / loop.body_size, rel=0.05)


def test_the_step_is_deterministic_and_independent_of_the_crowd_size(trot_loop, bodies):
    loop, _ = trot_loop
    bank = MotionBank.of({"trot": loop})
    one = run(Crowd.of(bank, bodies[:1], TERRAINS["bumps"]), 90)[-1]
    many = run(Crowd.of(bank, bodies * 40, TERRAINS["bumps"]), 90)[-1]
    np.testing.assert_array_equal(one.extremity[..., 0], many.extremity[..., 0])
    np.testing.assert_array_equal(many.wrist[..., 0], many.wrist[..., 3])


def test_phi_and_the_weights_are_the_formula():
    from mkmquad_cli.engine.runtime import blend_weights, phi

    assert phi(2.0, 1.0) == 1.0 and phi(1.0, 1.0) == 1.0 and phi(0.0, 1.5) == 0.0
    assert phi(1.0, 1.5) == pytest.approx(0.01 ** 0.25)  # exp(ln ε · (0.5/ΔP)²)
    on = np.ones((2, 1), bool)
    np.testing.assert_allclose(blend_weights(np.array([[1.0], [1.0]]), on)[:, 0], [0.5, 0.5])
    np.testing.assert_allclose(blend_weights(np.array([[1.0], [2.5]]), on)[:, 0], [0.0, 1.0])
    low = 0.01 ** 0.25
    np.testing.assert_allclose(blend_weights(np.array([[1.0], [1.5]]), on)[:, 0],
                               [low / (1 + low), 1 / (1 + low)])
    assert blend_weights(np.array([[1.0], [9.0]]), np.array([[True], [False]]))[0, 0] == 1.0


@pytest.mark.slow
def test_concurrent_actions_blend_by_priority(bodies):
    walk, _ = synthesize(SynthSpec(gait="walk", posture="digitigrade", strides=4, fps=FPS))
    trot, _ = synthesize(SynthSpec(gait="trot", posture="digitigrade", strides=4, fps=FPS))
    loops = {g: source_loop(Source(points=m.points(units="m"), motion=m))
             for g, m in (("walk", walk), ("trot", trot))}
    bank = MotionBank.of(loops)

    def speed(extra_priority):
        crowd = Crowd.of(bank, bodies[:1], Flat())
        if extra_priority is not None:
            crowd.add_action(0, 1, extra_priority)
        poses = run(crowd, 300)
        return np.linalg.norm(poses[-1].root - poses[60].root) / (239 / FPS)

    alone, even, above = speed(None), speed(1.0), speed(2.5)
    trot_alone = np.linalg.norm(bank.displacement[:, 1]) * bodies[0].generic.body_size / (
        bank.length[1] / FPS)
    assert above == pytest.approx(trot_alone, rel=0.02)  # the walk is negligible
    assert even == pytest.approx(0.5 * (alone + trot_alone), rel=0.03)  # an even blend
    assert alone < even < above


def test_the_root_never_jumps_back_at_a_loop_seam(trot_loop, bodies):
    loop, _ = trot_loop
    crowd = Crowd.of(MotionBank.of({"trot": loop}), bodies[:1], Flat())
    roots = np.array([p.root[:, 0] for p in run(crowd, 400)])
    step = np.diff(roots[:, 0])
    assert step.min() > 0  # always forward
    assert step.max() < 2.0 * np.median(step)  # no spike either


def _step_allocation(bank, bodies, count: int) -> int:
    """Peak bytes allocated over three steps of a crowd of ``count``, after the first steps
    (each branch allocates its workspace once: a gait change, a concurrent action)."""
    import tracemalloc

    rng = np.random.default_rng(0)
    crowd = Crowd.of(bank, [bodies[i % 3] for i in range(count)], TERRAINS["bumps"],
                     start_s=rng.uniform(0, 1, count),
                     position=np.stack([rng.uniform(0, 20, count), np.zeros(count),
                                        rng.uniform(0, 20, count)]))
    crowd.pattern[:] = np.arange(count) % 4  # every foot posture rule
    crowd.change_gait(1, 1, 0.0, 5, 0.05, 1.0)  # a gait change under way
    crowd.add_action(2, 1, [0.5, 1.0, 1.0, 0.0, 0.0])  # and a concurrent action
    for k in range(4):
        crowd.step(k / FPS)
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for k in range(4, 7):
            pose = crowd.step(k / FPS)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert np.isfinite(pose.extremity).all() and pose.stance.any()
    return peak - before


def test_a_step_allocates_no_arrays(trot_loop, bodies):
    """A step works in the crowd's reused arrays: what it allocates (Python's own small
    objects, measured ~2.4 kB) does not grow with the crowd, where one bool temporary of
    5,000 characters is 5 kB and the step before this workspace made ~70 MB at 20,000."""
    loop, _ = trot_loop
    bank = MotionBank.of({"trot": loop, "again": loop})
    small, large = (_step_allocation(bank, bodies, n) for n in (500, 5000))
    assert large < 8_000 and large - small < 1_000, (small, large)


def test_the_girdle_turn_is_scipys_rotation():
    from scipy.spatial.transform import Rotation

    from mkmquad_cli.core.workspace import Workspace
    from mkmquad_cli.engine.runtime import _turn

    rng = np.random.default_rng(3)
    v, axis = rng.normal(size=(3, 50)), rng.normal(size=(3, 50))
    axis /= np.linalg.norm(axis, axis=0)
    angle = rng.uniform(-0.6, 0.6, 50)
    want = Rotation.from_rotvec((axis * angle).T).apply(v.T).T
    got = _turn(v.copy(), axis, np.cos(angle), np.sin(angle), Workspace())
    np.testing.assert_allclose(got, want, atol=1e-14)


def test_the_girdle_drop_follows_the_need_without_a_jump():
    """A stance leg's need to lower its girdle rises for 10 frames, then vanishes at once (the
    stretched leg lifts): the drop never falls below the need, returns to zero within half a
    second, and its velocity changes between frames by the follower's bound (ω² x + 2ω v)·dt,
    a third of what following the need at once would (the trunk jumped so, issue 19); let go,
    it goes on down a little first, slowing at the release's bound."""
    from types import SimpleNamespace

    from mkmquad_cli.core.workspace import Workspace
    from mkmquad_cli.engine.adaptation import (
        GIRDLE_OMEGA,
        GIRDLE_RELEASE_ACCEL,
        GIRDLE_RELEASE_OVER,
        NO_NEED,
        Adaptation,
    )

    dt = 1.0 / FPS
    reach = 1.0  # the upper legs' reach
    state = SimpleNamespace(_drop=np.zeros((2, 1)), _drop_v=np.zeros((2, 1)), _dt=dt,
                            _raw_need=np.full((4, 1), NO_NEED), _reach2=np.full((4, 1), reach ** 2))
    rate = 3.0  # units per second, as a dragged leg makes it
    need = [min(k, 10) * rate * dt if k <= 10 else 0.0 for k in range(60)]
    ws, out = Workspace(), []
    for n in need:
        x = Adaptation._follow_drop(state, ws, np.array([[n], [0.0]]),
                                    np.array([[n], [NO_NEED], [0.0], [NO_NEED]]))
        out.append(float(x[0, 0]))
        assert x[0, 0] >= n - 1e-12 and x[1, 0] == 0.0
    out = np.array(out)
    assert out[40:].max() < 0.02 * out.max()  # settled within 0.5 s of the release
    dv = np.abs(np.diff(out, 2)) / dt  # velocity change per frame
    w = GIRDLE_OMEGA
    bound = (w * w * out[10] + 2 * w * rate) * dt
    assert dv.max() <= bound * 1.01
    at_once = np.abs(np.diff(need, 2)).max() / dt
    assert dv.max() < at_once / 3
    # let go while coming down at `rate`, it goes on down, slowing at most at
    # max(RELEASE_ACCEL, rate² / (2 RELEASE_OVER)) reaches, and at most RELEASE_OVER further
    slow = max(GIRDLE_RELEASE_ACCEL * reach, rate * rate / (2 * GIRDLE_RELEASE_OVER * reach))
    assert dv[9] <= slow * dt * 1.01 < bound / 2  # (the frame after the release)
    assert out[10] <= out.max() <= out[10] + rate * dt + GIRDLE_RELEASE_OVER * reach


def test_plane_heights_are_the_triangles_heights():
    """The heights weighting a blend of half-planes, against Heron's formula."""
    from types import SimpleNamespace

    from mkmquad_cli.core.workspace import Workspace
    from mkmquad_cli.engine.blending import Blending

    lengths = np.zeros((4, 4, 1))
    lengths[:, :, 0] = [[2.0], [2.5], [1.5], [1.0]]  # l0..l3 for every leg
    crowd = SimpleNamespace(lengths=lengths, upper=lengths[0] + lengths[1],
                            distal=lengths[2] + lengths[3])
    s = np.zeros((3, 4, 1))
    s[:, :, 0] = [[0.8], [0.9], [0.75]]
    h = Blending._plane_heights(crowd, Workspace(), s)

    def heron(base, a, b):
        p = (base + a + b) / 2
        return 2 * np.sqrt(max(p * (p - base) * (p - a) * (p - b), 0.0)) / base

    up, dist = 4.5, 2.5
    assert h[0, 0, 0] == pytest.approx(heron(7.0 * 0.75, up * 0.8, dist * 0.9))
    assert h[1, 0, 0] == pytest.approx(heron(up * 0.8, 2.0, 2.5))
    assert h[2, 0, 0] == pytest.approx(heron(dist * 0.9, 1.5, 1.0))


def test_a_gait_change_across_a_straight_leg_does_not_swing_the_wrist(bodies):
    """The sample walk's left fore leg passes straight (its half-plane flips side between two
    frames); across that moment, inside a walk → trot change, no wrist's velocity changes by
    more than twice the most the walk or the trot show played alone (a plain mix of the two
    motions' planes swung the wrist round in a frame: 20 leg lengths/s on dog_slope, 22 here;
    issue 19)."""
    from testdata import SAMPLES

    from mkmquad_cli.io.s4d import read_s4d

    scenes = SAMPLES / "scenarios"
    bank = MotionBank.of({"walk": read_s4d(scenes / "walk_loop.s4d"),
                          "trot": read_s4d(scenes / "trot_loop.s4d")})
    p = bank.legs["plane_leg"][:, 0, :bank.length[0]]
    flip = int(np.flatnonzero(np.einsum("ij,ij->j", p[:, :-1], p[:, 1:]) < 0)[2])
    legs = bodies[0].generic.legs["LF"].full
    steps = round(1.5 * FPS)

    def wrist_jumps(motion, change):
        crowd = Crowd.of(bank, [bodies[0]], Flat(), motion=np.array([motion]))
        crowd.phase[:] = flip - 30  # the flip half a second in (the walk's frames are 60 Hz)
        poses = []
        for k in range(steps):
            if change and k == 5:  # a change blending from 5 frames in, for 1.2 s
                crowd.change_gait(0, 1, k / FPS, 0, 0.0, 1.2)
            poses.append(crowd.step(k / FPS).wrist[:, :, 0].copy())
        w = np.array(poses)
        return np.linalg.norm(w[2:] - 2 * w[1:-1] + w[:-2], axis=1) * FPS / legs

    assert bank.fps[0] == FPS
    alone = max(wrist_jumps(0, False).max(), wrist_jumps(1, False).max())
    around = wrist_jumps(0, True)[30 - 8:30 + 14]  # the flips at 30 and 36 frames in
    assert around.max() <= 2.0 * alone, (around.max(axis=0), alone)


def _leg_jumps(bank, bodies, a, b, phases=6, steps=120):
    """The largest velocity change (leg lengths/s) of any leg joint below the girdle, per body,
    of ``bodies`` playing motion ``a`` from ``phases`` phases of it, changed to motion ``b`` half
    a second in (its first frame, blended over 0.5 s; None: no change)."""
    c = len(bodies) * phases
    crowd = Crowd.of(bank, [t for t in bodies for _ in range(phases)], Flat(),
                     motion=np.full(c, a))
    crowd.phase[:] = np.tile(np.arange(phases) * bank.length[a] / phases, len(bodies))
    poses = []
    for k in range(steps):
        if b is not None and k == 30:
            for i in range(c):
                crowd.change_gait(i, b, k / FPS, 0, 0.0, 0.5)
        p = crowd.step(k / FPS)
        poses.append(np.stack([p.elbow, p.wrist, p.phalanx, p.extremity]))
    x = np.array(poses)  # (T, joint, 3, leg, C)
    jump = np.linalg.norm(x[2:] - 2 * x[1:-1] + x[:-2], axis=2) * FPS
    jump /= (crowd.upper + crowd.distal).mean(axis=0)
    return jump.max(axis=(0, 1, 2)).reshape(len(bodies), phases).max(axis=1)


@pytest.mark.parametrize("change", [("walk", "trot"), ("trot", "gallop"), ("gallop", "trot")])
def test_gait_changes_at_any_phase_move_no_leg_joint_more_than_the_motions_do(bodies, change):
    """Changes begun at six phases of the old gait, on the three bodies: no elbow, wrist,
    phalanx joint or tip changes its velocity between frames by more than twice the most the
    two motions show played alone by that body (issue 19). Before, a blend of wrists on
    opposite sides of their leg's axis turned the wrist round it in a few frames (walk → trot:
    2.3 times, the dog-sized body's wrist)."""
    from testdata import SAMPLES

    from mkmquad_cli.io.s4d import read_s4d

    scenes = SAMPLES / "scenarios"
    files = {"walk": "walk_loop.s4d", "trot": "trot_loop.s4d", "gallop": "rotary_gallop_loop.s4d"}
    bank = MotionBank.of({k: read_s4d(scenes / files[k]) for k in change})
    alone = np.maximum(_leg_jumps(bank, bodies, 0, None), _leg_jumps(bank, bodies, 1, None))
    changed = _leg_jumps(bank, bodies, 0, 1)
    assert (changed <= 2.0 * alone).all(), (changed, alone)


def test_a_planned_swing_folds_its_leg_as_the_motion_does(trot_loop, bodies):
    """`Adaptation._planned_fold`: mid-swing (weight 1) the wrist makes with the hip and tip,
    as they now are, the motion's leg triangle scaled by |tip − hip| / the motion's (its sides at
    most the segments' lengths), on the motion's side of the leg; at lift-off and touchdown
    (weight 0) the wrist is left where the translation with the tip put it."""
    crowd = Crowd.of(MotionBank.of({"trot": trot_loop[0]}), [bodies[0]], Flat())
    shape = (4, 1)
    hip_m = np.zeros((3,) + shape)
    wrist_m = np.zeros((3,) + shape)
    wrist_m[0], wrist_m[1] = 0.05, -0.2  # the motion's knee-forward fold
    tip_m = np.zeros((3,) + shape)
    tip_m[1] = -0.4
    hip = hip_m.copy()
    hip[1] = -0.1  # the girdle lowered
    tip = tip_m.copy()
    tip[0] = -0.05  # the tip held back
    start = np.full((3,) + shape, 9.0)
    c = crowd.contacts
    c.planned[:] = True
    c.landing[:] = False
    for progress, weight in ((0.0, 0.0), (0.5, 1.0)):
        c.progress[:] = progress
        wrist = start.copy()
        crowd._planned_fold(crowd._ws.sub("test"), np.stack([hip_m, wrist_m, tip_m]), hip,
                            wrist, tip, np.ones(shape, bool))
        if weight == 0.0:
            assert (wrist == start).all()
            continue
        k = np.linalg.norm(tip - hip, axis=0) / 0.4
        r1 = np.minimum(np.hypot(0.05, 0.2) * k, crowd.upper)
        r2 = np.minimum(np.hypot(0.05, 0.2) * k, crowd.distal)
        assert np.linalg.norm(wrist - hip, axis=0) == pytest.approx(r1, rel=1e-9)
        assert np.linalg.norm(tip - wrist, axis=0) == pytest.approx(r2, rel=1e-9)
        axis = (tip - hip) / np.linalg.norm(tip - hip, axis=0)
        off = (wrist - hip) - np.sum((wrist - hip) * axis, axis=0) * axis
        assert (off[0] > 0).all()  # forward of the leg's axis, as the motion's


@pytest.mark.parametrize("pattern", [1, 2, 3])
def test_a_stance_posture_is_taken_without_a_jump(trot_loop, bodies, pattern):
    """A foot whose stance posture is not the motion's (plantigrade: laid flat; digitigrade,
    unguligrade: raised) takes it over after touchdown and gives it back after lift-off
    (`Adaptation._eased_foot`): no leg joint changes its velocity by more than twice what the
    same body shows keeping the motion's own feet. Applied at once, a laid-flat foot moved the
    wrist in one frame at every touchdown (22.5 leg lengths/s here, 4.2 times; a bear's own
    walk 20-23 at its knees)."""
    loop, _ = trot_loop

    def jumps(p):
        crowd = Crowd.of(MotionBank.of({"trot": loop}), bodies, Flat())
        crowd.pattern[:] = p
        x = np.array([np.stack([q.elbow, q.wrist, q.phalanx]) for q in
                      (crowd.step(k / FPS) for k in range(240))])
        jump = np.linalg.norm(x[2:] - 2 * x[1:-1] + x[:-2], axis=2) * FPS
        return (jump / (crowd.upper + crowd.distal).mean(axis=0)).max(axis=(0, 1, 2))

    assert (jumps(pattern) <= 2.0 * jumps(0)).all(), (jumps(pattern), jumps(0))
