"""Which animal (issue 17, point 4): a multi-animal DeepLabCut or SLEAP file is read one
individual at a time, lists its individuals, and says so when none was chosen."""

from __future__ import annotations

import numpy as np
import pytest

from mkmquad_cli.core.errors import MkmquadError
from mkmquad_cli.io.tracks import TrackOptions
from mkmquad_cli.pipelines.load import load

PARTS = ("nose", "withers", "LF", "RF", "LH", "RH")


def _two_animal_dlc(path, frames=40):
    """A multi-animal DeepLabCut CSV (scorer, individuals, bodyparts, coords): ``a`` at x = 100 +
    frame, ``b`` 500 px to its right; likelihoods 0.9."""
    head = ["scorer", "individuals", "bodyparts", "coords"]
    cols = [(who, p, c) for who in ("a", "b") for p in PARTS for c in ("x", "y", "likelihood")]
    rows = [[h] + [{"scorer": "net", "individuals": w, "bodyparts": p, "coords": c}[h]
                   for w, p, c in cols] for h in head]
    for f in range(frames):
        row = [str(f)]
        for who, p, c in cols:
            base = 100.0 + f + (500.0 if who == "b" else 0.0) + 10 * PARTS.index(p)
            row.append(str({"x": base, "y": 200.0 + PARTS.index(p), "likelihood": 0.9}[c]))
        rows.append(row)
    path.write_text("\n".join(",".join(r) for r in rows) + "\n")
    return path


def test_a_multi_animal_dlc_file_is_read_per_individual(tmp_path):
    path = _two_animal_dlc(tmp_path / "twoDLC_resnet50_x.csv")
    a = load(path, TrackOptions(individual="a", fps=30.0))
    b = load(path, TrackOptions(individual="b", fps=30.0))
    assert a.points.names == PARTS and a.points.n_frames == 40
    assert np.allclose(b.points.positions[..., 0] - a.points.positions[..., 0], 500.0)
    got = b.points.meta["assumptions"]["individual"]
    assert got == {"value": "b", "source": "option", "choices": ["a", "b"]}
    assert not any("animals" in w for w in b.points.meta["warnings"])


def test_without_individual_the_file_says_it_holds_several(tmp_path):
    path = _two_animal_dlc(tmp_path / "twoDLC_resnet50_x.csv")
    src = load(path, TrackOptions(fps=30.0))
    got = src.points.meta["assumptions"]["individual"]
    assert got["source"] == "default" and got["value"] == "a" and got["choices"] == ["a", "b"]
    assert any("holds 2 animals (a, b)" in w and "--individual" in w
               for w in src.points.meta["warnings"])
    with pytest.raises(MkmquadError, match="no individual 'c'; the file has a, b"):
        load(path, TrackOptions(individual="c", fps=30.0))


def _two_horses(tmp_path):
    """The DLC horse walk twice in one multi-animal file (``b`` 300 px to the right of ``a``)."""
    import pandas as pd
    from testdata import shared_file

    one = pd.read_csv(shared_file("horse_dlc/20210201 JONES WALK_12_1612185743461DLC_resnet101_"
                                  "Main_Model_FullResNov1shuffle1_1030000.csv"),
                      header=[0, 1, 2], index_col=0)
    parts = []
    for who, dx in (("a", 0.0), ("b", 300.0)):
        df = one.copy()
        xs = [c for c in df.columns if c[2] == "x"]
        df[xs] = df[xs] + dx
        df.columns = pd.MultiIndex.from_tuples([(c[0], who, c[1], c[2]) for c in df.columns],
                                               names=["scorer", "individuals", "bodyparts",
                                                      "coords"])
        parts.append(df)
    path = tmp_path / "two_horsesDLC_resnet.csv"
    pd.concat(parts, axis=1).to_csv(path)
    return path


def test_batch_runs_each_individual_as_its_own_rows(tmp_path):
    """batch --each-individual gives both animals' supports, the same ones."""
    import pandas as pd

    from mkmquad_cli.pipelines.batch import BatchOptions, process_file
    from mkmquad_cli.pipelines.load import InputOptions

    path = _two_horses(tmp_path)
    got = process_file(str(path), BatchOptions(task="detect", inputs=InputOptions(fps=15.0),
                                               each_individual=True), str(tmp_path / "out"))
    assert got["error"] is None
    rows = pd.DataFrame(got["rows"])
    assert set(rows["individual"]) == {"a", "b"} and not rows["fps_assumed"].any()
    key = ["limb", "start_frame", "end_frame"]
    a = rows[rows.individual == "a"][key].reset_index(drop=True)
    b = rows[rows.individual == "b"][key].reset_index(drop=True)
    assert len(a) >= 8
    pd.testing.assert_frame_equal(a, b)


def test_detect_names_the_individual_in_its_support_table(tmp_path):
    import pandas as pd
    from typer.testing import CliRunner

    from mkmquad_cli.cli.app import app

    path = _two_horses(tmp_path)
    out = tmp_path / "supports.csv"
    res = CliRunner().invoke(app, ["detect", str(path), "--fps", "15", "--individual", "b",
                                   "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "animals" not in res.stderr  # chosen: nothing to warn about
    table = pd.read_csv(out)
    assert list(table.columns[:2]) == ["individual", "limb"] and set(table.individual) == {"b"}
    res = CliRunner().invoke(app, ["detect", str(path), "--fps", "15"])
    assert res.exit_code == 0 and "holds 2 animals (a, b)" in res.stderr
    res = CliRunner().invoke(app, ["classify", str(out)])  # the table reads back
    assert res.exit_code == 0, res.output


# --------------------------------------------------------------------------- SLEAP, two tracks


def _two_horse_slp(tmp_path):
    """The DLC horse walk as a SLEAP file of two tracks, built with sleap-io: track ``a`` as
    tracked, ``b`` 300 px to its right (the truth is known)."""
    import pandas as pd
    from testdata import shared_file

    sio = pytest.importorskip("sleap_io", reason="the sleap extra is not installed")
    one = pd.read_csv(shared_file("horse_dlc/20210201 JONES WALK_12_1612185743461DLC_resnet101_"
                                  "Main_Model_FullResNov1shuffle1_1030000.csv"),
                      header=[0, 1, 2], index_col=0)
    parts = list(dict.fromkeys(one.columns.get_level_values(1)))
    xyz = np.stack([one.xs(p, axis=1, level=1).to_numpy(float) for p in parts], axis=1)
    skeleton = sio.Skeleton(nodes=list(parts))  # (sleap-io turns the list into Nodes)
    tracks = [sio.Track(name="a"), sio.Track(name="b")]
    video = sio.Video(filename="two_horses.mp4")
    frames = []
    for f in range(len(xyz)):
        instances = []
        for track, dx in zip(tracks, (0.0, 300.0), strict=True):
            pts = xyz[f].copy()
            pts[:, 0] += dx
            instances.append(sio.PredictedInstance.from_numpy(
                pts[:, :2], skeleton, point_scores=pts[:, 2], score=1.0, track=track))
        frames.append(sio.LabeledFrame(video=video, frame_idx=f, instances=instances))
    path = tmp_path / "two_horses.slp"
    sio.Labels(labeled_frames=frames, videos=[video], skeletons=[skeleton],
               tracks=tracks).save(str(path))
    return path, parts, xyz


def test_a_two_track_sleap_file_is_read_per_individual(tmp_path):
    path, parts, xyz = _two_horse_slp(tmp_path)
    a = load(path, TrackOptions(individual="a", fps=15.0)).points
    b = load(path, TrackOptions(individual="b", fps=15.0)).points
    assert a.names == tuple(parts) and a.n_frames == len(xyz)
    seen = xyz[..., 2] >= 0.6  # DeepLabCut's cut-off: the rest are missing samples
    np.testing.assert_allclose(a.positions[seen], xyz[seen][:, :2], atol=1e-3)
    np.testing.assert_allclose(b.positions[seen][:, 0] - a.positions[seen][:, 0], 300.0,
                               atol=1e-3)
    assert np.isnan(a.positions[~seen]).all()
    assert b.meta["assumptions"]["individual"] == {"value": "b", "source": "option",
                                                   "choices": ["a", "b"]}
    assert not any("animals" in w for w in b.meta["warnings"])
    with pytest.raises(MkmquadError, match="no track 'c'; the file has a, b"):
        load(path, TrackOptions(individual="c", fps=15.0))


def test_a_two_track_sleap_file_without_individual_warns_and_info_lists_both(tmp_path):
    import json

    from typer.testing import CliRunner

    from mkmquad_cli.cli.app import app

    path, _, _ = _two_horse_slp(tmp_path)
    src = load(path, TrackOptions(fps=15.0))
    assert src.points.meta["assumptions"]["individual"]["source"] == "default"
    assert any("holds 2 animals (a, b)" in w and "--individual" in w
               for w in src.points.meta["warnings"])
    res = CliRunner().invoke(app, ["info", str(path), "--fps", "15", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    got = doc["assumptions"]["individual"]
    assert got == {"value": "a", "source": "default", "choices": ["a", "b"]}
    assert any("holds 2 animals (a, b)" in w for w in doc["warnings"])


def test_batch_each_individual_on_a_two_track_sleap_file(tmp_path):
    import pandas as pd

    from mkmquad_cli.pipelines.batch import BatchOptions, process_file
    from mkmquad_cli.pipelines.load import InputOptions

    path, _, _ = _two_horse_slp(tmp_path)
    got = process_file(str(path), BatchOptions(task="classify", inputs=InputOptions(fps=15.0),
                                               each_individual=True), str(tmp_path / "out"))
    assert got["error"] is None, got["error"]
    rows = pd.DataFrame(got["rows"])
    assert set(rows["individual"]) == {"a", "b"}
    key = ["start_frame", "end_frame", "gait"]
    a = rows[rows.individual == "a"][key].reset_index(drop=True)
    b = rows[rows.individual == "b"][key].reset_index(drop=True)
    assert len(a) >= 2
    pd.testing.assert_frame_equal(a, b)  # the same walk, 300 px apart: the same strides
    # each animal's own stride table names it in its first column
    tables = sorted((tmp_path / "out").glob("*/strides.csv"))
    assert len(tables) == 2
    assert {tuple(pd.read_csv(t)["individual"].unique()) for t in tables} == {("a",), ("b",)}


def test_classify_names_the_individual_in_its_stride_table_csv_and_json(tmp_path):
    """The stride table (CSV, standard output and JSON) of one animal of a multi-animal file
    has an individual column; a single-animal file's has none."""
    import io
    import json

    import pandas as pd
    from typer.testing import CliRunner

    from mkmquad_cli.cli.app import app

    path = _two_horses(tmp_path)
    out = tmp_path / "strides.csv"
    res = CliRunner().invoke(app, ["classify", str(path), "--fps", "15", "--individual", "b",
                                   "-o", str(out), "--json"])
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out)
    assert table.columns[0] == "individual" and set(table.individual) == {"b"} and len(table)
    doc = json.loads(res.stdout)
    assert doc["individual"] == "b" and doc["strides"]
    assert all(s["individual"] == "b" for s in doc["strides"])
    res = CliRunner().invoke(app, ["classify", str(path), "--fps", "15", "--individual", "a",
                                   "-o", "-"])
    assert res.exit_code == 0, res.output
    assert set(pd.read_csv(io.StringIO(res.stdout)).individual) == {"a"}
    from testdata import DOG_SAMPLE

    res = CliRunner().invoke(app, ["classify", str(DOG_SAMPLE), "-o", "-"])
    assert "individual" not in pd.read_csv(io.StringIO(res.stdout)).columns
