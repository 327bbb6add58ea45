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
    a third of what following the need at once would (the trunk jumped so, issue 19)."""
    from types import SimpleNamespace

    from mkmquad_cli.core.workspace import Workspace
    from mkmquad_cli.engine.adaptation import GIRDLE_OMEGA, Adaptation

    dt = 1.0 / FPS
    state = SimpleNamespace(_drop=np.zeros((2, 1)), _drop_v=np.zeros((2, 1)), _dt=dt)
    rate = 3.0  # units per second, as a dragged leg makes it
    need = [min(k, 10) * rate * dt if k <= 10 else 0.0 for k in range(60)]
    ws, out = Workspace(), []
    for n in need:
        x = Adaptation._follow_drop(state, ws, np.array([[n], [0.0]]))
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
