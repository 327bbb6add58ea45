"""`--video --overlay`: detection drawn on the video a 2-D track came from."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from testdata import shared_file
from typer.testing import CliRunner

from mkmquad_cli import find_limb_map
from mkmquad_cli.cli.app import app
from mkmquad_cli.core.errors import VideoError
from mkmquad_cli.detect.support import detect_support
from mkmquad_cli.gait.synth import SynthSpec, leg_names, synthesize
from mkmquad_cli.plot.overlay import write_overlay

cv2 = pytest.importorskip("cv2")
runner = CliRunner()
W, H = 640, 360


@pytest.fixture(scope="module")
def side_view(tmp_path_factory):
    """A synthetic walk seen from the side (x right, y down, pixels), its video and tracks."""
    d = tmp_path_factory.mktemp("video")
    motion, truth = synthesize(SynthSpec(gait="walk", fps=30, strides=3))
    pts = motion.points()
    names = [n for k in ("LF", "RF", "LH", "RH") for n in leg_names(k)[2:]]
    idx = [pts.index[n] for n in names]
    xy = pts.positions[:, idx][:, :, :2] * 300.0
    xy[..., 0] += 40 - xy[..., 0].min()
    xy[..., 1] = H - 40 - xy[..., 1]
    cols = {}
    for k, n in enumerate(names):
        cols[f"{n}_x"], cols[f"{n}_y"] = xy[:, k, 0], xy[:, k, 1]
    tracks = d / "tracks.csv"
    pd.DataFrame(cols).to_csv(tracks, index=False)
    video = d / "walk.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30, (W, H))
    for _ in range(len(xy)):
        writer.write(np.full((H, W, 3), 90, np.uint8))
    writer.release()
    limb_file = d / "limbs.toml"
    limb_file.write_text("[limbs]\n" + "".join(
        f'{k} = {list(leg_names(k)[2:])!r}\n'.replace("'", '"') for k in ("LF", "RF", "LH", "RH")))
    return tracks, video, limb_file, len(xy)


def test_overlay_has_every_frame_and_the_strip(side_view, tmp_path):
    tracks, video, limb_file, n = side_view
    out = tmp_path / "overlay.mp4"
    res = runner.invoke(app, ["detect", str(tracks), "--fps", "30", "--limbs", str(limb_file),
                              "--video", str(video), "--overlay", str(out)])
    assert res.exit_code == 0, res.output
    cap = cv2.VideoCapture(str(out))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == n
    assert int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) > H  # the footfall strip below the frame
    ok, frame = cap.read()
    assert ok and frame[H:].mean() > 100  # a mostly white strip with coloured bars
    assert (np.abs(frame[:H].astype(int) - 90) > 40).any()  # something drawn on the picture
    cap.release()


def test_overlay_refuses_mismatched_or_unreadable_video(side_view, tmp_path):
    tracks, video, limb_file, n = side_view
    from mkmquad_cli import TrackOptions, load
    from mkmquad_cli.io.limb_file import read_limb_file

    pts = load(tracks, TrackOptions(fps=30)).points
    lm = find_limb_map(pts, read_limb_file(limb_file), method="file")
    sup = detect_support(pts, lm)
    short = replace(pts, positions=pts.positions[:-5])
    with pytest.raises(VideoError, match="do not belong together"):
        write_overlay(video, short, lm, sup, tmp_path / "o.mp4")
    bad = tmp_path / "bad.avi"
    bad.write_bytes(b"not a video")
    with pytest.raises(VideoError, match="cannot read this video"):
        write_overlay(bad, pts, lm, sup, tmp_path / "o.mp4")
    assert not (tmp_path / "o.mp4").exists()
    res = runner.invoke(app, ["detect", str(tracks), "--fps", "30", "--limbs", str(limb_file),
                              "--video", str(video)])
    assert res.exit_code != 0 and "go together" in res.output


@pytest.mark.slow
def test_overlay_on_the_real_horse_video(tmp_path):
    h5 = shared_file("horse_dlc/20210201 Bob walk_28_1612213393134DLC_resnet101_Main_Model_"
                     "FullResNov1shuffle1_1030000.h5")
    video = shared_file("horse_dlc/20210201 Bob walk_28_1612213393134.avi")
    out = tmp_path / "bob.mp4"
    res = runner.invoke(app, ["classify", str(h5), "--video", str(video), "--overlay", str(out)])
    assert res.exit_code == 0, res.output
    cap = cv2.VideoCapture(str(out))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 46
    cap.release()
