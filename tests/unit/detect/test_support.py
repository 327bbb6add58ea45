"""Support detection scored against synthetic motions with known footfalls, invariances, and
edge cases; real clips are in tests/integration/test_detect_real.py."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from tiers import spread

from mkmquad_cli import Motion, find_limb_map
from mkmquad_cli.core.limbs import LIMBS
from mkmquad_cli.core.vocabulary import GAIT_NAMES
from mkmquad_cli.detect.contacts import _hysteresis
from mkmquad_cli.detect.params import DetectionError, SupportParams
from mkmquad_cli.detect.posture import foot_roles
from mkmquad_cli.detect.support import detect_support
from mkmquad_cli.detect.velocity import despike_tracks
from mkmquad_cli.gait.synth import POSTURES, SynthSpec, synthesize

FPS = (30, 60, 120, 240)
UNITS = ("m", "cm", "mm")
MILD_NOISE_DEG = 0.1  # about 1 mm at the paw of a 50 cm leg: optical motion capture


def detect(motion: Motion, params=SupportParams()):
    pts = motion.points()
    return detect_support(pts, find_limb_map(pts), params)


def boundary_errors(truth, support):
    """Signed touchdown and lift-off errors (frames) of every interior true support."""
    td, lo = [], []
    for limb, info in truth.limbs.items():
        found = support.limbs[limb].stance
        for a, b in info["stance"]:
            if a == 0 or b == truth.frames:
                continue
            if not found:
                td.append(99)
                lo.append(99)
                continue
            s, e = min(found, key=lambda iv: abs(iv[0] - a) + abs(iv[1] - b))
            td.append(s - a)
            lo.append(e - b)
    return np.array(td), np.array(lo)


def f1(truth, support, limb):
    t = np.zeros(truth.frames, bool)
    d = np.zeros(truth.frames, bool)
    for a, b in truth.limbs[limb]["stance"]:
        t[a:b] = True
    for a, b in support.limbs[limb].stance:
        d[a:b] = True
    tp = (t & d).sum()
    return 2 * tp / (t.sum() + d.sum())


CASES = [(g, p, fps, UNITS[(i + j + k) % 3]) for i, g in enumerate(GAIT_NAMES)
         for j, p in enumerate(POSTURES) for k, fps in enumerate(FPS)]


@pytest.fixture(scope="module")
def grid():
    """Every gait × posture × frame rate, units rotating, mild noise: detected once (the fast
    tier: 18 of the 108 cases, spread over the grid)."""
    out = []
    for gait, posture, fps, units in spread(CASES, fast=18):
        motion, truth = synthesize(SynthSpec(gait=gait, posture=posture, fps=fps, units=units,
                                             noise_deg=MILD_NOISE_DEG, seed=len(out)))
        out.append(((gait, posture, fps, units), truth, detect(motion)))
    return out


def test_touchdown_and_liftoff_within_one_frame_median_two_p95(grid):
    td = np.concatenate([boundary_errors(t, s)[0] for _, t, s in grid])
    lo = np.concatenate([boundary_errors(t, s)[1] for _, t, s in grid])
    assert len(td) > 1000 * len(grid) / len(CASES)
    for name, err in (("touchdown", td), ("lift-off", lo)):
        assert np.median(np.abs(err)) <= 1, name
        assert np.percentile(np.abs(err), 95) <= 2, name


def test_no_case_is_badly_wrong(grid):
    for case, truth, sup in grid:
        td, lo = boundary_errors(truth, sup)
        assert np.percentile(np.abs(np.concatenate([td, lo])), 90) <= 3, case


def test_stance_f1_at_high_frame_rates(grid):
    for case, truth, sup in grid:
        if case[2] >= 120:
            for limb in LIMBS:
                assert f1(truth, sup, limb) >= 0.95, (case, limb)


def test_posture_pattern_right_in_every_case(grid):
    for case, truth, sup in grid:
        assert sup.pattern == truth.posture, case
        assert sup.pattern_basis == "wrist_and_phalanx"


@pytest.mark.parametrize("seed", range(4))
def test_almost_noiseless_supports_keep_the_ground_flat(seed):
    """A nearly noiseless bound: the supports found by the first pass hold a few landing and
    lifting samples, and the refit judged outliers about zero rather than about the residuals'
    median, so it kept only those few. Seed 0 tilted the ground by 84 degrees and missed half
    the supports (errors of 127 frames)."""
    motion, truth = synthesize(SynthSpec(gait="bound", posture="plantigrade", fps=60, units="cm",
                                         noise_deg=0.003, strides=8, seed=seed))
    sup = detect(motion)
    assert sup.ground.tilt_deg < 0.1
    td, lo = boundary_errors(truth, sup)
    assert np.abs(np.concatenate([td, lo])).max() <= 1


def test_a_short_walk_down_a_slope_keeps_every_support():
    """Three strides down a 6-degree slope: the feet's lowest samples along the up axis are all
    at the downhill end, so a first fit to them tilted the ground by 30 degrees and the first two
    supports of every limb were lost. The first fit takes the slow samples instead."""
    motion, truth = synthesize(SynthSpec(gait="pace", posture="plantigrade", fps=240, units="cm",
                                         noise_deg=0.003, heading_deg=-26, slope_deg=-6,
                                         strides=3, seed=14))
    sup = detect(motion)
    assert abs(sup.ground.tilt_deg - 6) < 0.1
    td, lo = boundary_errors(truth, sup)
    assert len(td) == sum(len(v["stance"]) for v in truth.limbs.values()) - 1  # (one at frame 0)
    assert np.abs(np.concatenate([td, lo])).max() <= 2


# --------------------------------------------------------------------------- invariances


def same_supports(a, b, tol=1):
    for limb in LIMBS:
        x, y = a.limbs[limb].stance, b.limbs[limb].stance
        assert len(x) == len(y), limb
        for (s0, e0), (s1, e1) in zip(x, y, strict=True):
            assert abs(s0 - s1) <= tol and abs(e0 - e1) <= tol, (limb, (s0, e0), (s1, e1))


@pytest.fixture(scope="module")
def reference():
    spec = SynthSpec(gait="trot", posture="digitigrade", fps=120, noise_deg=MILD_NOISE_DEG)
    return spec, detect(synthesize(spec)[0])


@pytest.mark.parametrize("change", [
    {"units": "cm"}, {"units": "mm"}, {"heading_deg": 73.0}, {"heading_deg": 200.0},
    {"floor": 0.37}, {"floor": -2.0}, {"slope_deg": 6.0},
])
def test_invariance(reference, change):
    spec, ref = reference
    got = detect(synthesize(replace(spec, **change))[0])
    same_supports(ref, got)
    if "slope_deg" in change:
        assert got.ground.tilt_deg == pytest.approx(change["slope_deg"], abs=0.3)


def test_translation_invariance(reference):
    spec, ref = reference
    motion, _ = synthesize(spec)
    values = motion.values.copy()
    values[:, :3] += [123.0, 4.5, -67.0]  # root position channels
    same_supports(ref, detect(Motion(motion.skeleton, values, motion.frame_time)))


def test_frame_rate_invariance(reference):
    spec, ref = reference
    low = detect(synthesize(replace(spec, fps=60))[0])
    for limb in LIMBS:
        a = np.array(ref.limbs[limb].stance) / 120.0
        b = np.array(low.limbs[limb].stance) / 60.0
        assert a.shape == b.shape
        assert np.abs(a - b).max() <= 1 / 60 + 1e-9  # within one frame of the lower rate


# --------------------------------------------------------------------------- treadmill


def in_place(motion: Motion, speed: float) -> Motion:
    """The same motion on a treadmill: the body stays, the belt carries the feet back."""
    values = motion.values.copy()
    values[:, 0] -= speed * np.arange(len(values)) * motion.frame_time
    return Motion(motion.skeleton, values, motion.frame_time)


def test_treadmill_detected_and_given(reference):
    spec, ref = reference
    motion, truth = synthesize(spec)
    belt = in_place(motion, truth.speed)
    found = detect(belt)
    assert found.treadmill["mode"] == "detected"
    assert found.treadmill["belt_speed"] == pytest.approx(truth.speed, rel=0.05)
    same_supports(ref, found)
    given = detect(belt, SupportParams(treadmill_speed=truth.speed))
    assert given.treadmill["mode"] == "given"
    same_supports(ref, given)


# --------------------------------------------------------------------------- unknown samples


def test_missing_samples_are_unknown_not_swing(reference):
    spec, ref = reference
    motion, _ = synthesize(spec)
    pts = motion.points()
    lm = find_limb_map(pts)
    a, b = ref.limbs["LF"].stance[2]
    gap = slice(a + 5, a + 9)  # four frames inside a support
    late = slice(b + 20, b + 30)  # ten frames of swing
    pos = pts.positions.copy()
    for i in lm.limbs["LF"].chain[2:]:
        pos[gap, pts.index[i]] = np.nan
        pos[late, pts.index[i]] = np.nan
    sup = detect_support(replace(pts, positions=pos), lm)
    unknown = sup.limbs["LF"].unknown
    assert (gap.start, gap.stop) in unknown and (late.start, late.stop) in unknown
    # the support is not split by the short gap where the foot did not move
    assert (a, b) in [(s, e) for s, e in sup.limbs["LF"].stance] or any(
        s <= a + 1 and e >= b - 1 for s, e in sup.limbs["LF"].stance)
    assert len(sup.limbs["LF"].stance) == len(ref.limbs["LF"].stance)


@pytest.mark.parametrize("gait", ["walk", "trot"])
def test_a_support_split_by_one_missing_sample_keeps_its_ends(gait):
    """One sample missing mid-support: the support is refined as one (its level and noise band
    measured across the gap), so its touchdown and lift-off stay where they were. Measured
    before that change: 19 of 24 limbs' supports moved (6 seeds, walk and trot); after, 2 of
    24, by one frame."""
    moved = 0
    for seed in range(3):
        motion, _ = synthesize(SynthSpec(gait=gait, fps=60, noise_deg=0.3, seed=seed))
        pts = motion.points()
        lm = find_limb_map(pts)
        ref = detect_support(pts, lm)
        pos = pts.positions.copy()
        for k in ("LF", "RH"):
            for a, b in ref.limbs[k].stance:
                if b - a > 6:
                    for name in lm.limbs[k].chain[1:]:
                        pos[(a + b) // 2, pts.index[name]] = np.nan
        split = detect_support(replace(pts, positions=pos), lm)
        for k in ("LF", "RH"):
            got, want = np.array(split.limbs[k].stance), np.array(ref.limbs[k].stance)
            assert got.shape == want.shape and np.abs(got - want).max() <= 1, (seed, k)
            moved += int((got != want).any())
    assert moved <= 1


def test_despiking_keeps_a_sample_surer_than_its_neighbours():
    rng = np.random.default_rng(1)
    pos = rng.normal(size=(9, 2, 2))
    pos[4, 0] += 5.0  # a one-frame jump on point 0
    conf = np.full((9, 2), 0.95)
    np.testing.assert_allclose(despike_tracks(pos, conf)[4, 0], np.median(pos[3:6, 0], axis=0))
    conf[[3, 5], 0] = 0.5  # ... but frame 4 is a keyframe between two filled samples
    np.testing.assert_array_equal(despike_tracks(pos, conf)[4, 0], pos[4, 0])


# --------------------------------------------------------------------------- pieces


def test_hysteresis_by_hand():
    enter = np.array([0, 0, 1, 0, 0, 0, 0, 1, 0, 0], bool)
    keep = np.array([0, 1, 1, 1, 0, 1, 1, 1, 1, 0], bool)
    # run 1-3 starts at its first enter (2); run 5-8 at 7
    np.testing.assert_array_equal(_hysteresis(enter, keep),
                                  [0, 0, 1, 1, 0, 0, 0, 1, 1, 0])


def test_foot_roles_from_names_and_position():
    mann_fore = ("LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftHand_end")
    r = foot_roles(mann_fore, fore=True)
    assert (r.wrist, r.phalanx, r.basis) == (3, None, "names")
    horse = ("LeftKnee", "LeftFrontFetlock", "LeftFrontHoof")
    r = foot_roles(horse, fore=True)
    assert (r.wrist, r.phalanx) == (0, 1) or (r.wrist, r.phalanx) == (None, 1)
    anon = ("a", "b", "c", "d", "e")
    r = foot_roles(anon, fore=False)
    assert (r.wrist, r.phalanx, r.basis) == (2, 3, "position")
    assert foot_roles(("FL",), fore=True).wrist is None


@pytest.mark.parametrize("bad", [{"height_enter_leglen": -0.1}, {"speed_enter_leglen_s": 0.0},
                                 {"height_enter_leglen": 0.2, "height_exit_leglen": 0.1},
                                 {"pattern_override": "tiptoe"}])
def test_thresholds_out_of_range_are_refused(bad):
    with pytest.raises(DetectionError):
        SupportParams(**bad)


def test_too_few_frames():
    motion, _ = synthesize(SynthSpec(fps=30, strides=1))
    short = Motion(motion.skeleton, motion.values[:2], motion.frame_time)
    with pytest.raises(DetectionError, match="too few frames"):
        detect(short)


@pytest.mark.parametrize("fps,smooth", [(60, 0.04), (120, 0.04), (240, 0.04), (30, 0.3)])
def test_lowest_point_velocity_is_the_full_filter_taken_at_the_lowest_point(fps, smooth):
    """The fast path filters each foot's chosen series and redoes the frames where the choice
    changes within the window; it must equal filtering every point and picking afterwards, with
    the filter's end fits and with a gap (the full path)."""
    from mkmquad_cli.detect.foot_points import choose, lowest
    from mkmquad_cli.detect.velocity import picked_velocity, velocity_of

    rng = np.random.default_rng(fps)
    n = 600
    coords = rng.normal(size=(12, 3, n)).cumsum(axis=-1)  # 4 feet of 3 points, (M, dims, F)
    low = [lowest(coords[3 * j:3 * j + 3, 1]) for j in range(4)]
    columns = np.stack([3 * j + low[j] for j in range(4)])  # (4, F)

    def picked():
        return np.stack([choose(coords[3 * j:3 * j + 3], low[j]) for j in range(4)])

    full = velocity_of(coords.reshape(36, n).T, fps, smooth).T.reshape(coords.shape)
    want = full[columns, :, np.arange(n)].transpose(0, 2, 1)  # (4, dims, F)
    scale = np.abs(want).max()
    np.testing.assert_allclose(picked_velocity(coords, columns, picked(), fps, smooth), want,
                               atol=1e-12 * scale)
    coords[4, :, 100] = np.nan  # a gap: the full path, NaN where the chosen point is missing
    got = picked_velocity(coords, columns, picked(), fps, smooth)
    assert np.isfinite(got[..., :90]).all()
    missing = columns[:, 100] == 4  # the limb whose chosen point is the one with the gap
    assert np.isnan(got[missing, :, 100]).all() and np.isfinite(got[~missing, :, 100]).all()
