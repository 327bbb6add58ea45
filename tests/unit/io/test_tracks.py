"""Track and marker tables: DeepLabCut CSV/H5, SLEAP, C3D and plain tables into `Points`."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from testdata import DATA, shared_file

from mkmquad_cli import TrackFormatError, TrackOptions, load
from mkmquad_cli.io.registry import detect_format
from mkmquad_cli.io.tracks import read_dlc_csv, read_dlc_h5, read_marker_table

JONES = "horse_dlc/20210201 JONES WALK_12_1612185743461DLC_resnet101_Main_Model_FullResNov1shuffle1_1030000"
BOB = "horse_dlc/20210201 Bob walk_28_1612213393134DLC_resnet101_Main_Model_FullResNov1shuffle1_1030000.h5"
VHDC_COLUMNS = ("Head", "Withers", "Sacrum", "FL", "FR", "HL", "HR")


def test_dlc_csv_and_h5_agree():
    csv = read_dlc_csv(shared_file(JONES + ".csv"), TrackOptions(min_likelihood=0.0))
    h5 = read_dlc_h5(shared_file(JONES + ".h5"), TrackOptions(min_likelihood=0.0))
    assert csv.names == h5.names and len(csv.names) == 16
    assert csv.positions.shape == (128, 16, 2)
    np.testing.assert_allclose(csv.positions, h5.positions, rtol=1e-12)
    np.testing.assert_allclose(csv.confidence, h5.confidence, rtol=1e-12)
    assert csv.up_axis == "-y" and csv.units == "px" and csv.dims == 2


def test_dlc_low_likelihood_is_missing_not_dropped():
    raw = pd.read_csv(shared_file(JONES + ".csv"), header=[0, 1, 2], index_col=0)  # the same
    scorer = raw.columns.get_level_values(0)[0]
    like = raw[(scorer, "LeftHindHoof", "likelihood")].to_numpy()
    pts = read_dlc_h5(shared_file(JONES + ".h5"), TrackOptions(min_likelihood=0.9))
    k = pts.index["LeftHindHoof"]
    assert pts.n_frames == len(raw)
    np.testing.assert_array_equal(np.isnan(pts.positions[:, k, 0]), like < 0.9)
    np.testing.assert_array_equal(pts.confidence[:, k], like)


def test_dlc_fps_from_the_video_beside_it():
    pts = load(shared_file(BOB)).points
    assert pts.fps == 15.0 and pts.meta["fps_source"].startswith("video")
    jones = load(shared_file(JONES + ".h5")).points  # no video beside it
    assert jones.meta["fps_source"].startswith("assumed")
    assert load(shared_file(JONES + ".h5"), TrackOptions(fps=15)).points.fps == 15


def test_multi_animal_dlc_csv(tmp_path):
    cols = pd.MultiIndex.from_tuples(
        [("s", ind, bp, c) for ind in ("a1", "a2") for bp in ("LFhoof", "nose")
         for c in ("x", "y", "likelihood")], names=["scorer", "individuals", "bodyparts", "coords"])
    data = np.arange(3 * 12, dtype=float).reshape(3, 12)
    data[:, 2::3] = 0.95
    pd.DataFrame(data, columns=cols).to_csv(tmp_path / "ma.csv")
    second = read_dlc_csv(tmp_path / "ma.csv", TrackOptions(individual="a2", fps=30))
    np.testing.assert_array_equal(second.positions[:, 0], data[:, 6:8])
    with pytest.raises(TrackFormatError, match="no individual"):
        read_dlc_csv(tmp_path / "ma.csv", TrackOptions(individual="zz"))


def test_vhdc_marker_table_without_header():
    path = DATA / "Horse1_M1_walk1_kinematics.txt"
    pts = load(path, TrackOptions(columns=VHDC_COLUMNS, fps=60, units="m", up_axis="z")).points
    raw = np.loadtxt(path, delimiter=",")
    assert pts.names == VHDC_COLUMNS and pts.positions.shape == (600, 7, 3)
    np.testing.assert_array_equal(pts.positions.reshape(600, 21), raw)
    assert pts.up_axis == "z" and pts.units == "m" and pts.fps == 60
    assert pts.confidence is None


def test_marker_table_wrong_column_count_is_clear():
    with pytest.raises(TrackFormatError, match="3 point names × 3 coordinates = 9 columns"):
        load(DATA / "Horse1_M1_walk1_kinematics.txt", TrackOptions(columns=("a", "b", "c")))


@pytest.mark.parametrize("sep", [",", "\t", ";", " "])
def test_marker_table_with_header_and_confidence(tmp_path, sep):
    # a space-separated header cannot hold spaces in names
    paw, j = ("LF paw", " ") if sep != " " else ("LF.paw", ".")
    text = sep.join(["frame", "nose_x", "nose_y", "nose_conf", f"{paw}{j}X", f"{paw}{j}Y"]) + "\n"
    text += sep.join(["0", "1.5", "2", "0.99", "3", "4"]) + "\n"
    text += sep.join(["1", "1.5", "2", "0.1", "3", "4.25"]) + "\n"
    p = tmp_path / "t.csv"
    p.write_text(text)
    pts = read_marker_table(p, TrackOptions(fps=25))
    assert pts.names == ("nose", paw) and pts.dims == 2
    assert np.isnan(pts.positions[1, 0]).all()  # confidence 0.1 < 0.6
    assert pts.positions[1, 1].tolist() == [3.0, 4.25]
    np.testing.assert_array_equal(pts.confidence[:, 0], [0.99, 0.1])


def test_marker_table_non_numeric_names_the_row(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("a_x,a_y,a_z\n1,2,3\n4,oops,6\n")
    with pytest.raises(TrackFormatError) as e:
        read_marker_table(p)
    assert e.value.line == 3 and "a_y" in e.value.message


def test_not_utf8_is_clear(tmp_path):
    p = tmp_path / "t.csv"
    p.write_bytes(b"\xff\xfe\x00junk\n")
    with pytest.raises(TrackFormatError, match="not UTF-8"):
        load(p)


def test_c3d_through_ezc3d(tmp_path):
    ezc3d = pytest.importorskip("ezc3d", reason="the c3d extra is not installed")
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [120]
    c["parameters"]["POINT"]["LABELS"]["value"] = ("FL", "FR", "HL", "HR")
    pts = np.zeros((4, 4, 5))
    pts[:3] = np.arange(60, dtype=float).reshape(3, 4, 5)
    pts[3] = 1
    c["data"]["points"] = pts
    c.write(str(tmp_path / "m.c3d"))
    got = load(tmp_path / "m.c3d").points
    assert got.names == ("FL", "FR", "HL", "HR") and got.fps == 120 and got.up_axis == "z"
    np.testing.assert_allclose(got.positions, pts[:3].transpose(2, 1, 0))


def test_sleap_through_sleap_io(tmp_path):
    sio = pytest.importorskip("sleap_io", reason="the sleap extra is not installed")
    sk = sio.Skeleton(nodes=["nose", "LFpaw", "RFpaw"])
    video = sio.Video(filename="walk.mp4")
    frames = []
    for f in range(4):
        pts = np.array([[f, 1.0, 0.9], [2, 3, 0.8], [5, 6, 0.1]])
        frames.append(sio.LabeledFrame(video=video, frame_idx=f,
                                       instances=[sio.PredictedInstance.from_numpy(pts, sk)]))
    sio.Labels(labeled_frames=frames).save(str(tmp_path / "t.slp"))
    got = load(tmp_path / "t.slp", TrackOptions(fps=50)).points
    assert got.names == ("nose", "LFpaw", "RFpaw") and got.positions.shape == (4, 3, 2)
    assert got.positions[3, 0].tolist() == [3.0, 1.0]
    assert np.isnan(got.positions[:, 2]).all()  # score 0.1 under the cut
    assert got.fps == 50 and got.up_axis == "-y"


def test_format_detection(tmp_path):
    assert detect_format(DATA / "bad" / "good.bvh") == "bvh"
    assert detect_format(DATA / "Horse1_M1_walk1_kinematics.txt") == "table"
    p = tmp_path / "x.unknown"
    p.write_text("hello")
    from mkmquad_cli.core.errors import UnsupportedFormatError

    with pytest.raises(UnsupportedFormatError, match="unknown file type"):
        detect_format(p)


def test_2d_calibration_turns_pixels_into_metres(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("hoof_x,hoof_y\n100,200\n400,600\n")
    pts = load(p, TrackOptions(fps=10, calibration=(0, 0, 300, 400, 2.5))).points  # 500 px
    assert pts.units == "m" and pts.meta["calibration"]["m_per_px"] == pytest.approx(0.005)
    np.testing.assert_allclose(pts.positions[1, 0], [2.0, 3.0])
    with pytest.raises(TrackFormatError, match="two distinct points"):
        load(p, TrackOptions(fps=10, calibration=(1, 1, 1, 1, 2.0)))
    from mkmquad_cli.core.errors import MkmquadError

    with pytest.raises(MkmquadError, match="applies to 2-D tracks"):
        load(DATA / "bad" / "good.bvh", TrackOptions(calibration=(0, 0, 1, 0, 1.0)))
