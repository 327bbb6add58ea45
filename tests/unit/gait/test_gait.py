"""Strides, Hildebrand parameters and the Howell classifier against answers known independently:
hand-made footfall tables, the synthetic generator's truth, and its detected supports."""

from __future__ import annotations

import numpy as np
import pytest
from tiers import grid

from mkmquad_cli import find_limb_map
from mkmquad_cli.core.gait_types import state_name, support_states
from mkmquad_cli.core.vocabulary import GAIT_NAMES, gaits
from mkmquad_cli.detect.support import detect_support
from mkmquad_cli.gait.automata import canonical_automaton
from mkmquad_cli.gait.params import GaitParams
from mkmquad_cli.gait.strides import analyze_gait
from mkmquad_cli.gait.synth import POSTURES, SynthSpec, synthesize

ASYMMETRIC = {"canter", "transverse_gallop", "rotary_gallop", "half_bound", "bound"}
LEADS = {"canter": ("L", "L"), "transverse_gallop": ("L", "L"), "rotary_gallop": ("R", "L")}


def table(period: int, duty: float, phases: dict, strides: int = 6, offset: int = 10):
    """A footfall table: limb -> [start, end) for touchdowns at ``phases`` of each stride."""
    out = {}
    for k, ph in phases.items():
        out[k] = [(int(offset + (i + ph) * period), int(offset + (i + ph) * period
                   + round(duty * period))) for i in range(strides)]
    return out


def test_lateral_walk_beta_75_d_25_has_three_feet_down_always():
    """GAITS.md's known answer: β = 75%, D = 25% -> exactly three feet down at every instant."""
    t = table(100, 0.75, {"LH": 0.0, "LF": 0.25, "RH": 0.5, "RF": 0.75})
    states = support_states(t, 800)[150:550]
    assert {bin(s).count("1") for s in states} == {3}
    ga = analyze_gait(t, 100.0, 800)
    s = ga.strides[1]
    assert s.limb_phase == pytest.approx(25) and s.duty_hind == pytest.approx(75)
    assert (s.gait, s.subtype) == ("walk", "lateral_singlefoot")
    assert s.fore_phase == pytest.approx(50) and s.hind_phase == pytest.approx(50)


@pytest.mark.parametrize("phases,duty,gait,sub", [
    ({"LH": 0, "LF": 0.05, "RH": 0.5, "RF": 0.55}, 0.6, "pace", "LSLC"),
    ({"LH": 0, "RF": 0.0, "RH": 0.5, "LF": 0.5}, 0.4, "trot", "DSDC"),
    ({"LH": 0, "LF": 0.65, "RH": 0.5, "RF": 0.15}, 0.65, "walk", "DSDC"),
    ({"LH": 0, "LF": 0.35, "RH": 0.5, "RF": 0.85}, 0.40, "amble", "LSDC"),
])
def test_symmetric_gaits_by_hand(phases, duty, gait, sub):
    s = analyze_gait(table(100, duty, phases), 100.0, 800).strides[1]
    assert (s.gait, s.subtype) == (gait, sub)


def test_speed_class_of_two_beat_gaits():
    fast = analyze_gait(table(100, 0.35, {"LH": 0, "RF": 0, "RH": .5, "LF": .5}), 100, 800)
    slow = analyze_gait(table(100, 0.6, {"LH": 0, "RF": 0, "RH": .5, "LF": .5}), 100, 800)
    assert fast.strides[1].speed_class == "running" and slow.strides[1].speed_class == "walking"


def test_suspension_and_beats():
    ga = analyze_gait(table(100, 0.3, {"LH": 0, "RH": 0.88, "RF": 0.3, "LF": 0.42}), 100, 800)
    s = ga.strides[1]
    assert s.gait == "transverse_gallop" and (s.fore_lead, s.hind_lead) == ("L", "L")
    assert s.suspensions == 1 and s.suspension_fraction == pytest.approx(0.16, abs=0.011)
    assert s.beats == 4


def test_bouts_and_transition_by_hand():
    pace = table(60, 0.5, {"LH": 0, "LF": 0.03, "RH": 0.5, "RF": 0.53}, strides=4)
    trot = table(50, 0.42, {"LH": 0, "RF": 0.0, "RH": 0.5, "LF": 0.5}, strides=4, offset=10 + 240)
    merged = {k: pace[k] + trot[k] for k in pace}
    ga = analyze_gait(merged, 100.0, 500)
    assert [b.gait for b in ga.bouts] == ["pace", "trot"]
    (t,) = ga.transitions
    assert (t["from"], t["to"]) == ("pace", "trot")
    assert ga.bouts[0].end <= t["start"] <= t["end"] <= ga.bouts[1].start + 1


def test_unsteady_strides_are_not_forced_into_a_class():
    t = table(100, 0.4, {"LH": 0, "RF": 0, "RH": .5, "LF": .5})
    t["LH"][3] = (t["LH"][3][0] + 45, t["LH"][3][1] + 45)  # one stride far longer
    ga = analyze_gait(t, 100.0, 800)
    odd = [s for s in ga.strides if not s.steady]
    assert odd and all(s.gait is None for s in odd)
    assert all("period" in s.unsteady_reason for s in odd)


def test_too_few_strides_says_so():
    ga = analyze_gait(table(100, 0.4, {"LH": 0, "RF": 0, "RH": .5, "LF": .5}, strides=2), 100, 400)
    assert ga.bouts == [] and any("too few strides" in w for w in ga.warnings)


def test_canonical_automata():
    assert canonical_automaton("trot").names() == ["RF+LH", "none", "LF+RH", "none"]
    assert canonical_automaton("pronk").names() == ["LF+RF+LH+RH", "none"]
    walk = canonical_automaton("walk")
    assert len(walk.cycle) == 8 and len(walk.transitions) == 8  # deterministic, cyclic
    assert walk.match(walk) == 1.0
    assert canonical_automaton("trot").match(canonical_automaton("pace")) < 1.0
    assert state_name(0) == "none"


# --------------------------------------------------------------------------- synth


def synth_case(gait, fps, posture="digitigrade", detect=False, units="m"):
    motion, truth = synthesize(SynthSpec(gait=gait, posture=posture, fps=fps, units=units,
                                         noise_deg=0.1 if detect else 0.0, strides=8))
    if detect:
        pts = motion.points()
        sup = detect_support(pts, find_limb_map(pts))
        intervals = {k: v.stance for k, v in sup.limbs.items()}
    else:
        intervals = {k: [tuple(iv) for iv in v["stance"]] for k, v in truth.limbs.items()}
    return analyze_gait(intervals, fps, truth.frames), truth


@pytest.mark.parametrize("gait,fps", grid(GAIT_NAMES, [60, 120, 240], fast=9))
def test_synth_truth_every_steady_stride_right(gait, fps):
    ga, _ = synth_case(gait, fps)
    steady = [s for s in ga.strides if s.steady]
    assert len(steady) >= 5
    assert all(s.gait == gait for s in steady), [s.gait for s in steady]
    if gait in LEADS:
        assert all((s.fore_lead, s.hind_lead) == LEADS[gait] for s in steady)


@pytest.mark.parametrize("gait,posture", grid(GAIT_NAMES, POSTURES, fast=9))
def test_detected_supports_every_steady_stride_right(gait, posture):
    ga, _ = synth_case(gait, 120, posture, detect=True, units="cm")
    steady = [s for s in ga.strides if s.steady]
    assert len(steady) >= 5
    assert all(s.gait == gait for s in steady), [s.gait for s in steady]
    if gait in LEADS:
        assert all((s.fore_lead, s.hind_lead) == LEADS[gait] for s in steady)
    ex = gaits()[gait].example
    beta = np.mean([s.duty_hind for s in steady])
    assert beta == pytest.approx(100 * ex.duty, abs=2.0)
    if gait not in ASYMMETRIC | {"pronk"}:
        d = np.mean([s.limb_phase for s in steady])
        assert d == pytest.approx(100 * (ex.touchdown["LF"] % 1), abs=2.0)


@pytest.mark.parametrize("gait,posture", grid(GAIT_NAMES, POSTURES, fast=9))
def test_low_frame_rate_every_steady_stride_right(gait, posture):
    """At 30 fps one frame is 3-6% of a stride: a gallop's 12% hind lag and a half-bound's 2%
    both sample as one frame in some strides. Pooling the lags over neighbouring strides keeps
    them apart; β stays within two frames' worth (each end of a contact may be off by one)."""
    ga, _ = synth_case(gait, 30, posture, detect=True)
    steady = [s for s in ga.strides if s.steady]
    assert len(steady) >= 4
    assert all(s.gait == gait for s in steady), [s.gait for s in steady]
    if gait in LEADS:
        assert all((s.fore_lead, s.hind_lead) == LEADS[gait] for s in steady)
    ex = gaits()[gait].example
    beta = np.mean([s.duty_hind for s in steady])
    res = np.mean([s.frame_pct for s in steady])
    assert abs(beta - 100 * ex.duty) <= 2 * res + 2.0


@pytest.mark.parametrize("change", [{"units": "mm"}, {"fps": 60}, {"heading_deg": 140.0},
                                    {"floor": 0.3}])
def test_gait_labels_are_invariant(change):
    base = SynthSpec(gait="rotary_gallop", fps=120, noise_deg=0.1)
    labels = []
    for spec in (base, SynthSpec(**{**base.__dict__, **change})):
        motion, truth = synthesize(spec)
        pts = motion.points()
        sup = detect_support(pts, find_limb_map(pts))
        ga = analyze_gait({k: v.stance for k, v in sup.limbs.items()}, spec.fps, truth.frames)
        labels.append([b.gait for b in ga.bouts])
    assert labels[0] == labels[1] == ["rotary_gallop"]


def test_reference_limb_is_selectable():
    t = table(100, 0.4, {"LH": 0, "RF": 0, "RH": .5, "LF": .5})
    ga = analyze_gait(t, 100.0, 800, params=GaitParams(reference="LF"))
    assert ga.strides[0].start == t["LF"][0][0] and ga.gait == "trot"


def test_spatial_parameters_and_symmetry_on_synth():
    """Trot of the synthetic digitigrade: step length is half the stride, the base of support is
    the skeleton's own girdle width, and left and right are symmetric."""
    from mkmquad_cli.core.source import Source
    from mkmquad_cli.gait.synth import HIP_WIDTH_LEGLEN, SHOULDER_WIDTH_LEGLEN
    from mkmquad_cli.pipelines.classify import classify_detection
    from mkmquad_cli.pipelines.detect import run_detect

    motion, truth = synthesize(SynthSpec(gait="trot", fps=120, units="cm", strides=8))
    pts = motion.points(units="cm")
    ga = classify_detection(run_detect(Source(pts, motion), find_limb_map(pts)))
    steady = [s for s in ga.strides if s.steady]
    leg = truth.leg_length
    stride = truth.speed * truth.period_s
    for s in steady:
        assert s.stride_length == pytest.approx(stride, rel=0.02)
        assert s.speed == pytest.approx(truth.speed, rel=0.02)
        assert s.step_length["hind"] == pytest.approx(stride / 2, rel=0.05)
        assert s.step_width["fore"] == pytest.approx(SHOULDER_WIDTH_LEGLEN * leg, rel=0.02)
        assert s.step_width["hind"] == pytest.approx(HIP_WIDTH_LEGLEN * leg, rel=0.02)
        assert abs(s.symmetry["duty_hind"]) < 5 and abs(s.symmetry["step_time_hind"]) < 5
        assert s.froude is not None and 0 < s.froude < 2


def test_joint_angles_by_hand():
    from mkmquad_cli.core.points import Points
    from mkmquad_cli.gait.angles import joint_angles

    pos = np.array([[[0, 1.0, 0], [0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]]] * 3)
    pts = Points(("a", "b", "c", "d"), pos, fps=10.0)
    ang = joint_angles(pts, ("a", "b", "c", "d"))
    np.testing.assert_allclose(ang["b"], 90.0)  # a right angle
    np.testing.assert_allclose(ang["c"], 180.0)  # straight


def test_bout_angle_curves_on_synth():
    from mkmquad_cli.gait.angles import PERCENT, bout_angle_curves

    motion, truth = synthesize(SynthSpec(gait="walk", fps=60, strides=6))
    pts = motion.points()
    lm = find_limb_map(pts)
    ga = analyze_gait({k: [tuple(iv) for iv in v["stance"]] for k, v in truth.limbs.items()},
                      60, truth.frames)
    (curves,) = bout_angle_curves(pts, lm, ga)
    mean, sd = curves.curves["LF"]["LeftElbow"]
    assert mean.shape == PERCENT.shape
    assert np.median(sd) < 2.0  # the strides repeat (up to where the frames fall in each)
    assert 45 < mean.min() < mean.max() < 180 and mean.max() - mean.min() > 30  # it flexes
