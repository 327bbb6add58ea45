"""The synthetic generator: its truth must hold in its own output (no foot slides, feet on the
ground in stance, the gait's duty factor and limb phase), or it could not score anything."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mkmquad_cli import find_limb_map, read_bvh
from mkmquad_cli.core.vocabulary import GAIT_NAMES, gaits
from mkmquad_cli.gait.synth import (
    POSTURES,
    SynthSpec,
    leg_names,
    synthesize,
    truth_path,
    write_synth,
)


@pytest.mark.parametrize("gait", GAIT_NAMES)
@pytest.mark.parametrize("posture", POSTURES)
def test_stance_feet_do_not_slide_and_touch_the_ground(gait, posture):
    motion, truth = synthesize(SynthSpec(gait=gait, posture=posture, fps=120))
    pts = motion.points()
    leg = truth.leg_length
    for info in truth.limbs.values():
        k = pts.index[info["point"]]
        for a, b in info["stance"]:
            foot = pts.positions[a:b, k]
            assert np.abs(foot - foot[0]).max() < 1e-9 * leg  # no slide at all
            assert np.abs(foot[:, 1]).max() < 1e-9 * leg  # on the floor (y = 0)
        swing = np.ones(truth.frames, bool)
        for a, b in info["stance"]:
            swing[a:b] = False
        assert (pts.positions[swing, k, 1] > 0).all()  # off the ground whenever in swing


@pytest.mark.parametrize("gait", GAIT_NAMES)
def test_truth_follows_the_vocabulary(gait):
    ex = gaits()[gait].example
    _, truth = synthesize(SynthSpec(gait=gait, fps=240, strides=8))
    period_frames = truth.period_s * truth.fps
    for info in truth.limbs.values():
        inner = [iv for iv in info["stance"] if iv[0] > 0 and iv[1] < truth.frames]
        durations = [b - a for a, b in inner]
        assert np.mean(durations) == pytest.approx(ex.duty * period_frames, abs=1.0)
    td_lh = truth.limbs["LH"]["stance"][1][0]
    td_lf = min((a for a, _ in truth.limbs["LF"]["stance"] if a >= td_lh), default=None)
    d = ((td_lf - td_lh) / period_frames) % 1.0
    assert d == pytest.approx(ex.touchdown["LF"] % 1.0, abs=1.5 / period_frames)


def test_skeleton_is_mapped_automatically():
    for posture in POSTURES:
        motion, _ = synthesize(SynthSpec(posture=posture))
        lm = find_limb_map(motion.points())
        assert {k: v.chain for k, v in lm.limbs.items()} == {k: leg_names(k) for k in lm.limbs}


def test_units_scale_positions_exactly():
    m_m, _ = synthesize(SynthSpec(units="m"))
    m_cm, _ = synthesize(SynthSpec(units="cm"))
    np.testing.assert_allclose(m_cm.points().positions, 100 * m_m.points().positions, atol=1e-9)


def test_heading_floor_and_slope_place_the_scene():
    _, t0 = synthesize(SynthSpec())
    m, t1 = synthesize(SynthSpec(heading_deg=120, floor=3.0, slope_deg=5))
    assert t0.limbs == t1.limbs
    pts = m.points()
    toe = pts.positions[t1.limbs["LH"]["stance"][1][0], pts.index["LeftHindPhalanx_end"]]
    assert toe[1] != pytest.approx(0.0)  # the floor moved and tilted


def test_noise_is_seeded_and_mild():
    a, _ = synthesize(SynthSpec(noise_deg=0.1, seed=1))
    b, _ = synthesize(SynthSpec(noise_deg=0.1, seed=1))
    c, _ = synthesize(SynthSpec(noise_deg=0.1, seed=2))
    np.testing.assert_array_equal(a.values, b.values)
    assert not np.array_equal(a.values, c.values)


def test_write_synth_writes_bvh_and_truth(tmp_path):
    truth = write_synth(SynthSpec(gait="pace", fps=60), tmp_path / "pace.bvh")
    m = read_bvh(tmp_path / "pace.bvh")
    assert m.n_frames == truth.frames and m.fps == pytest.approx(60)
    data = json.loads(truth_path(tmp_path / "pace.bvh").read_text())
    assert data["gait"] == "pace" and set(data["limbs"]) == {"LF", "RF", "LH", "RH"}


def test_bad_spec_is_refused():
    with pytest.raises(ValueError, match="unknown gait"):
        SynthSpec(gait="moonwalk")
    with pytest.raises(ValueError, match="posture"):
        SynthSpec(posture="tiptoe")
