"""`mkmquad track`: gaps of 2-D tracks filled from the video, scored against the DeepLabCut
samples it had to reproduce (held out), in the same run as linear interpolation."""

from __future__ import annotations

import json
import warnings
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from testdata import shared_file
from typer.testing import CliRunner

from mkmquad_cli import TrackOptions, find_limb_map, load
from mkmquad_cli.cli.app import app
from mkmquad_cli.core.errors import TrackFormatError
from mkmquad_cli.detect.track import fill_from_video, keyframe_points

pytestmark = pytest.mark.slow  # real video, the engine's scenes: minutes, not seconds

cv2 = pytest.importorskip("cv2")
runner = CliRunner()
BOB = "horse_dlc/20210201 Bob walk_28_1612213393134"
BOB_H5 = BOB + "DLC_resnet101_Main_Model_FullResNov1shuffle1_1030000.h5"


@pytest.mark.parametrize("gap", [1, 2, 3])
def test_refill_beats_linear_interpolation_on_the_bob_walk(gap):
    pts = load(shared_file(BOB_H5), TrackOptions(min_likelihood=0.9)).points
    video = shared_file(BOB + ".avi")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        withers = find_limb_map(pts).limbs["LF"].length  # withers height above the hooves, px
    known = np.isfinite(pts.positions).all(axis=2)
    pos = pts.positions.copy()
    hidden = []
    for j in range(len(pts.names)):
        for f in range(2, pts.n_frames - 3, 4):
            if known[f - 1:f + gap + 1, j].all():
                pos[f:f + gap, j] = np.nan
                hidden.append((j, f))
    filled, report = fill_from_video(video, replace(pts, positions=pos), withers)
    err_fill, err_line = [], []
    for j, f in hidden:
        a, b = pts.positions[f - 1, j], pts.positions[f + gap, j]
        for i in range(gap):
            t = (i + 1) / (gap + 1)
            truth = pts.positions[f + i, j]
            err_fill.append(np.linalg.norm(filled.positions[f + i, j] - truth) / withers)
            err_line.append(np.linalg.norm(a * (1 - t) + b * t - truth) / withers)
    err_fill, err_line = 100 * np.array(err_fill), 100 * np.array(err_line)
    assert len(err_fill) > 100 and report.by_flow > 0
    if gap == 1:
        assert np.median(err_fill) <= 1.0  # % of the withers height
    assert np.median(err_fill) < np.median(err_line)
    assert np.percentile(err_fill, 90) < np.percentile(err_line, 90)
    assert np.all(filled.confidence[~known] <= 0.9)  # filled samples say they are filled


def test_track_command_repairs_a_pose_file(tmp_path):
    out = tmp_path / "repaired.csv"
    res = runner.invoke(app, ["track", str(shared_file(BOB + ".avi")), "--init-from",
                              str(shared_file(BOB_H5)), "-o", str(out), "--json"])
    assert res.exit_code == 0, res.output
    df = pd.read_csv(out)
    assert len(df) == 46 and "LeftFrontHoof_conf" in df.columns
    for col in df.filter(like="_x"):  # every gap between two known samples is filled
        known = np.flatnonzero(df[col].notna().to_numpy())
        assert df[col].iloc[known[0]:known[-1] + 1].notna().all(), col


def test_keyframes_are_validated(tmp_path):
    kf = tmp_path / "kf.csv"
    kf.write_text("frame,point,x,y\n0,hoof,10,20\n50,hoof,10,20\n")
    with pytest.raises(TrackFormatError, match="past the video"):
        keyframe_points(kf, 46, 15.0, 640, 480)
    kf.write_text("frame,point,x,y\n0,hoof,10,20\n5,hoof,900,20\n")
    with pytest.raises(TrackFormatError, match="outside the 640x480 image"):
        keyframe_points(kf, 46, 15.0, 640, 480)
    kf.write_text("frame,point\n0,hoof\n")
    with pytest.raises(TrackFormatError, match="need columns"):
        keyframe_points(kf, 46, 15.0, 640, 480)


def test_track_needs_one_source_and_a_readable_video(tmp_path):
    res = runner.invoke(app, ["track", str(tmp_path / "v.avi"), "-o", str(tmp_path / "o.csv")])
    assert res.exit_code != 0 and "one of --init-from and --keyframes" in res.output
    (tmp_path / "v.avi").write_bytes(b"junk")
    kf = tmp_path / "kf.csv"
    kf.write_text("frame,point,x,y\n0,hoof,10,20\n")
    res = runner.invoke(app, ["track", str(tmp_path / "v.avi"), "--keyframes", str(kf), "-o",
                              str(tmp_path / "o.csv")])
    assert res.exit_code == 1 and "cannot read this video" in res.stderr


def _boundaries_within(orig: dict, other: dict, frames: int) -> tuple[int, list]:
    """Support starts/ends of ``orig`` that can be judged (not at the clip's ends, no unknown
    sample within two frames in either detection) and those ``other`` misses by > 1 frame."""
    judged, off = 0, []
    for k, limb in orig["limbs"].items():
        unknown = np.zeros(frames, bool)
        for d in (orig, other):
            for s, e in d["limbs"][k]["unknown"]:
                unknown[s:e] = True
        for idx, name in ((0, "start"), (1, "end")):
            theirs = [iv[idx] for iv in other["limbs"][k]["stance"]]
            for iv in limb["stance"]:
                x = iv[idx]
                if x <= 1 or x >= frames - 1 or unknown[max(0, x - 2):x + 2].any():
                    continue
                judged += 1
                miss = min((abs(y - x) for y in theirs), default=frames)
                if miss > 1:
                    off.append((k, name, x, miss))
    return judged, off


def test_track_repair_keeps_the_supports_of_the_pose_file(tmp_path):
    """`track --repair` on the Bob walk: swaps looked for, unsure samples refilled (the pose
    file's own sample kept where one flow direction confirms it). Detection on the result
    against detection on the DeepLabCut file itself: every judged support end within one frame
    (measured 16 of 16)."""
    out = tmp_path / "repaired.csv"
    res = runner.invoke(app, ["track", str(shared_file(BOB + ".avi")), "--init-from",
                              str(shared_file(BOB_H5)), "--repair", "-o", str(out), "--json"])
    assert res.exit_code == 0, res.output
    report = json.loads(res.stdout)
    assert {"swaps", "dropped", "changes"} <= set(report["repairs"])
    assert report["by_pose"] > 0 and report["by_flow"] > 0
    orig = json.loads(runner.invoke(app, ["detect", str(shared_file(BOB_H5)), "--json"]).stdout)
    again = runner.invoke(app, ["detect", str(out), "--fps", "15", "--json"])
    assert again.exit_code == 0, again.output
    again = json.loads(again.stdout)
    judged, off = _boundaries_within(orig, again, orig["frames"])
    assert judged >= 14 and not off, off
    # judged on every sample detect reads, the repair leaves detect nothing to repair (it
    # used to leave 2 doubled labels: a sure hoof on its unsure partner's place)
    assert report["repairs"]["dropped"] >= 2
    assert again["repairs"]["swaps"] == again["repairs"]["dropped"] == 0


def test_repair_needs_a_pose_file(tmp_path):
    kf = tmp_path / "kf.csv"
    kf.write_text("frame,point,x,y\n0,hoof,10,20\n")
    res = runner.invoke(app, ["track", str(shared_file(BOB + ".avi")), "--keyframes", str(kf),
                              "--repair", "-o", str(tmp_path / "o.csv")])
    assert res.exit_code == 2 and "--repair works on a pose file" in res.output


def test_detect_says_what_it_repaired():
    res = runner.invoke(app, ["detect", str(shared_file(BOB_H5)), "--json"])
    assert "repairs" in json.loads(res.stdout)
    res = runner.invoke(app, ["detect", str(shared_file(BOB_H5)), "--json", "--no-repair"])
    assert "repairs" not in json.loads(res.stdout)
    res = runner.invoke(app, ["detect", str(shared_file(BOB_H5))])
    assert "left/right swaps undone" in res.stdout
