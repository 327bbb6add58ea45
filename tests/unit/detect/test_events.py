"""Sub-frame touchdown and lift-off (`detect.events.subframe_events`) against times known by
construction: a foot that falls and rises at a constant speed onto a flat level."""

from __future__ import annotations

import numpy as np
import pytest

from mkmquad_cli.detect.events import subframe_events


def _trace(t_down: float, t_up: float, v: float, n: int = 40) -> np.ndarray:
    """Height of a foot falling at ``v`` per frame, on the ground (0) from ``t_down`` to
    ``t_up`` (frames), rising at ``v`` after: the events are exactly t_down and t_up."""
    f = np.arange(n, dtype=float)
    return np.maximum(0.0, np.maximum(v * (t_down - f), v * (f - t_up)))


@pytest.mark.parametrize("t_down,t_up", [(10.3, 25.6), (10.2, 25.85), (10.8, 25.2), (10.6, 25.4)])
def test_event_where_the_fall_meets_the_level_not_at_the_band(t_down, t_up):
    # The band (floor) is 1.5 frames of fall, as at 240 fps on a large animal: the fall crosses
    # the top of the band a frame or more before it reaches the ground. The event is where it
    # reaches the ground (it was placed at the band's crossing, up to a frame early).
    v = 1.0
    h = _trace(t_down, t_up, v)
    a, b = int(np.ceil(t_down)), int(np.ceil(t_up))
    td, lo = subframe_events(h, np.array([a]), np.array([b]), floor=1.5 * v, fps=240.0)
    # (a last fall under a tenth of the band is taken as noise: within 0.15 frame here)
    assert td[0] == pytest.approx(t_down, abs=0.02 if t_down % 1 > 0.15 else 0.15)
    assert lo[0] == pytest.approx(t_up, abs=0.02 if t_up % 1 < 0.85 else 0.15)


def test_a_resting_foot_at_its_level_does_not_move_the_event():
    # Exact zeros in stance (and their rounding) are no fall: the event stays at the crossing.
    v = 4.0  # a frame's fall is larger than the band: the crossing is the event
    h = _trace(10.4, 25.7, v)
    h[11:25] += np.array([1e-15, -1e-15] * 7)
    td, lo = subframe_events(h, np.array([11]), np.array([26]), floor=1.0, fps=60.0)
    assert td[0] == pytest.approx(10.4, abs=0.02)
    assert lo[0] == pytest.approx(25.7, abs=0.02)


@pytest.mark.slow
def test_support_table_carries_the_continuous_events(tmp_path):
    # `detect -o` wrote whole frames only; the table now adds each support's touchdown and
    # lift-off in seconds (the JSON's values; blank at a clip edge), and classify reads them.
    import json

    import pandas as pd
    from typer.testing import CliRunner

    from mkmquad_cli.cli.app import app
    from mkmquad_cli.gait.synth import SynthSpec, write_synth

    truth = write_synth(SynthSpec(gait="trot", fps=30, strides=4, subframe_offset=0.4),
                        tmp_path / "t.bvh")
    runner = CliRunner()
    r = runner.invoke(app, ["detect", str(tmp_path / "t.bvh"), "-o", str(tmp_path / "s.csv"),
                            "--json"])
    assert r.exit_code == 0, r.output
    js = json.loads(r.output[r.output.index("{"):])
    df = pd.read_csv(tmp_path / "s.csv")
    assert list(df.columns[:5]) == ["limb", "start_frame", "end_frame", "start_s", "end_s"]
    for k in ("LF", "RF", "LH", "RH"):
        rows = df[df.limb == k]
        want_td = [np.nan if v is None else v for v in js["limbs"][k]["touchdown_s"]]
        want_lo = [np.nan if v is None else v for v in js["limbs"][k]["lift_off_s"]]
        np.testing.assert_allclose(rows.touchdown_s, want_td, atol=1e-6)
        np.testing.assert_allclose(rows.lift_off_s, want_lo, atol=1e-6)
        # blank exactly where the support touches the clip's edge
        assert (rows.touchdown_s.isna() == (rows.start_frame == 0)).all()
        # the continuous touchdowns are the true ones (s), not the frames'
        true = np.asarray(truth.limbs[k]["touchdown_frames"]) / 30.0
        inside = rows.touchdown_s.dropna().to_numpy()
        err = np.abs(inside[:, None] - true[None, :]).min(axis=1)
        assert np.median(err) < 0.5 / 30
    # classify reads the events back: the table gives the strides the file gives (β, D from
    # the continuous times; from the frames they differed)
    by = {}
    for name in ("t.bvh", "s.csv"):
        r = runner.invoke(app, ["classify", str(tmp_path / name), "--json"])
        assert r.exit_code == 0, r.output
        out = json.loads(r.output[r.output.index("{"):])
        by[name] = [(st["start_s"], st["beta"], st["limb_phase"]) for st in out["strides"]]
    assert len(by["s.csv"]) == len(by["t.bvh"]) > 0
    np.testing.assert_allclose(np.array(by["s.csv"], float), np.array(by["t.bvh"], float),
                               atol=1e-4)


def _contact_trace(settle_last: float):
    """A foot falling 0.1 leg lengths a frame, meeting the ground (0) at frame 20.4 (hand
    placed: the fall's line from 0.04 at frame 20 reaches 0 at 20.4), then settling slowly
    (``settle_last``: its height at frame 21), still for 12 frames, then lifting."""
    n = 50
    h = np.full(n, 0.3)
    h[17:21] = [0.34, 0.24, 0.14, 0.04]
    h[21] = settle_last
    h[22:34] = 0.0
    h[34:38] = [0.03, 0.12, 0.22, 0.32]
    s = np.where(h > 0.045, 5.0, 0.2)  # leg lengths/s: fast while falling, slow on the ground
    s[20] = 3.0  # the last sample of the fall: slower, but still under the enter threshold
    return h, s


def test_contact_starts_after_the_last_sample_of_the_fall():
    # At 60 fps a galloping dog's paw is sampled 1-1.6 cm above its level, still falling ~4 cm a
    # frame (D1_010: RF 415, LF 492): the impact's kink is on that sample, but the foot met the
    # ground after it. The contact starts at the next frame (the truth's 416 and 493).
    from mkmquad_cli.detect.contacts import stance_mask
    from mkmquad_cli.detect.params import SupportParams

    h, s = _contact_trace(settle_last=0.0004)  # (a settling under a tenth of the band: noise)
    n = len(h)
    thresholds = (np.full(n, 4.0), np.full(n, 6.0))
    stance = stance_mask(h, s, thresholds, np.ones(n, bool), 60.0, SupportParams())
    assert np.flatnonzero(stance)[0] == 21  # first frame after the fall meets the ground (20.4)
    td, _ = subframe_events(h, np.array([21]), np.array([34]), floor=0.005, fps=60.0)
    assert td[0] == pytest.approx(20.4, abs=0.05)


def test_a_foot_already_on_its_level_at_the_kink_keeps_its_frame():
    # The same fall ending on the ground at frame 20 (0.0 there, within its band): frame 20.
    from mkmquad_cli.detect.contacts import stance_mask
    from mkmquad_cli.detect.params import SupportParams

    h, s = _contact_trace(settle_last=0.0)
    h[20] = 0.002
    n = len(h)
    thresholds = (np.full(n, 4.0), np.full(n, 6.0))
    stance = stance_mask(h, s, thresholds, np.ones(n, bool), 60.0, SupportParams())
    assert np.flatnonzero(stance)[0] == 20


def test_a_short_contact_does_not_grow_into_the_end_of_the_fall():
    # A 60 fps rotary gallop (synth, leg 0.15 m, 0.1° noise): a six-sample contact whose last
    # sample is already lifting. Its clipped SD cannot set that sample aside (one outlier in six
    # is at most 2.04 SDs out), so its band reached 0.04 leg lengths and the contact grew back
    # over two falling samples (touchdown 2 frames early; that stride's D read 13 points off).
    from mkmquad_cli.detect.contacts import stance_mask
    from mkmquad_cli.detect.params import SupportParams

    n = 40
    h = np.full(n, 0.3)
    h[14:28] = [0.12, 0.090, 0.063, 0.0352, 0.0087, 0.00075, 0.00034, 0.00009, -0.0011,
                0.0022, 0.0319, 0.066, 0.09, 0.12]
    s = np.full(n, 8.0)
    s[15:19] = [6.5, 6.5, 3.0, 2.9]  # falling: slower than the exit threshold, not the enter
    s[19:26] = [0.25, 0.04, 0.06, 0.07, 0.1, 2.9, 2.9]
    thresholds = (np.full(n, 2.5), np.full(n, 6.0))
    stance = stance_mask(h, s, thresholds, np.ones(n, bool), 60.0, SupportParams())
    # 0.0352 (frame 17) is the fall; the ground is reached between 18 (0.0087) and 19
    assert np.flatnonzero(stance)[0] >= 18


def _leaving_a_stand(glide_in_place: float):
    """A paw standing still (frames 0-169), whose tip then rises 0.4 -> 2 cm over 13 frames
    (leg 44.8 cm) before it moves off (frame 183): D1_009 LH 172-185 in leg lengths. Speeds in
    leg lengths/s: the 3-D speed (the rise) and the speed along the ground (``glide``)."""
    n = 200
    rng = np.random.default_rng(0)
    h = rng.normal(0.0, 0.0003, n)
    h[170:183] = np.linspace(0.01, 0.046, 13)
    h[183:] = 0.055 + 0.02 * np.arange(n - 183)
    s = np.full(n, 0.05)
    s[170:183] = 0.2
    s[183:] = 3.0
    glide = np.full(n, 0.03)
    glide[170:183] = glide_in_place
    glide[183:] = 2.9
    return h, s, glide


def test_a_tip_rising_in_place_is_still_down():
    # A toe-less paw leaving a stand: the tip rises while the digits, not in the skeleton, are
    # down; the refinement trimmed the contact where the tip left its level (frame 30), 13
    # frames before the paw moves (the label's toe-off: D1_009 LH 172 against 185).
    from mkmquad_cli.detect.contacts import stance_mask
    from mkmquad_cli.detect.params import SupportParams

    h, s, glide = _leaving_a_stand(0.05)
    n = len(h)
    thresholds = (np.full(n, 0.6), np.full(n, 1.0))
    known = np.ones(n, bool)
    plain = stance_mask(h, s, thresholds, known, 60.0, SupportParams())
    rolled = stance_mask(h, s, thresholds, known, 60.0, SupportParams(), glide=glide)
    assert np.flatnonzero(plain)[-1] == 169
    assert np.flatnonzero(rolled)[-1] == 182


def test_a_tip_rising_as_it_moves_along_the_ground_is_lifting():
    # The same rise, the tip moving along the ground at half the enter speed or more: lifting.
    from mkmquad_cli.detect.contacts import stance_mask
    from mkmquad_cli.detect.params import SupportParams

    h, s, glide = _leaving_a_stand(0.3)
    n = len(h)
    thresholds = (np.full(n, 0.6), np.full(n, 1.0))
    rolled = stance_mask(h, s, thresholds, np.ones(n, bool), 60.0, SupportParams(), glide=glide)
    assert np.flatnonzero(rolled)[-1] == 169


def test_a_tip_rising_in_place_above_the_exit_height_is_off():
    # In place but higher than the hysteresis holds (0.08 leg lengths): not a pivot on the toes.
    from mkmquad_cli.detect.contacts import stance_mask
    from mkmquad_cli.detect.params import SupportParams

    h, s, glide = _leaving_a_stand(0.05)
    h[170:183] = np.linspace(0.01, 0.13, 13)
    n = len(h)
    thresholds = (np.full(n, 0.6), np.full(n, 1.0))
    rolled = stance_mask(h, s, thresholds, np.ones(n, bool), 60.0, SupportParams(), glide=glide)
    last = np.flatnonzero(rolled)[-1]
    assert h[last] < 0.08 <= h[last + 1]
