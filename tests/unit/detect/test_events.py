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
    # lift-off in seconds (the JSON's values; blank at a clip edge), and classify still reads it.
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
    r = runner.invoke(app, ["classify", str(tmp_path / "s.csv"), "--json"])
    assert r.exit_code == 0, r.output
