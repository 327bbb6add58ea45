"""The hand-off to movement (issue 17, point 6): its poses dataset (.nc) read and written, and
the round trip DLC -> mkmquad -> movement -> mkmquad with the same numbers. Skipped cleanly
when the optional extra (pip install ".[movement]") is not installed."""

from __future__ import annotations

import numpy as np
import pytest
from testdata import shared_file

xr = pytest.importorskip("xarray", reason="the movement extra is not installed")

from mkmquad_cli.io.movement import read_movement, write_movement  # noqa: E402
from mkmquad_cli.io.tracks import TrackOptions  # noqa: E402
from mkmquad_cli.pipelines.load import load  # noqa: E402

DLC = ("horse_dlc/20210201 JONES WALK_12_1612185743461DLC_resnet101_Main_Model_"
       "FullResNov1shuffle1_1030000.h5")


def test_dlc_to_movement_and_back_gives_the_same_numbers(tmp_path):
    dlc = load(shared_file(DLC), TrackOptions(fps=15.0, min_likelihood=0.0))
    nc = tmp_path / "horse.nc"
    write_movement(dlc.points, nc, individual="Jones")
    ds = xr.open_dataset(nc)  # what a movement user opens
    assert ds.attrs["ds_type"] == "poses" and ds.attrs["fps"] == 15.0
    assert ds["position"].dims == ("time", "space", "keypoints", "individuals")
    assert list(ds["individuals"].values) == ["Jones"]
    assert np.allclose(ds["time"].values[:3], [0, 1 / 15, 2 / 15])
    ds.close()
    back = load(nc)
    assert back.points.names == dlc.points.names and back.points.fps == 15.0
    np.testing.assert_array_equal(back.points.positions, dlc.points.positions)
    np.testing.assert_array_equal(back.points.confidence, dlc.points.confidence)
    assert back.points.up_axis == "-y" and back.points.units == "px"
    assert back.points.meta["assumptions"]["fps"]["source"] == "file"
    assert back.points.meta["assumptions"]["individual"]["value"] == "Jones"


def test_movement_itself_reads_the_file_mkmquad_wrote(tmp_path):
    movement = pytest.importorskip("movement", reason="movement is not installed")
    from movement.io import load_poses

    dlc_path = shared_file(DLC)
    theirs = load_poses.from_dlc_file(dlc_path, fps=15)  # movement's own DLC reader
    ours = load(dlc_path, TrackOptions(fps=15.0, min_likelihood=0.0)).points
    got = theirs["position"].sel(individuals=theirs["individuals"].values[0])
    np.testing.assert_allclose(got.transpose("time", "keypoints", "space").values,
                               ours.positions, rtol=0, atol=1e-9)
    nc = tmp_path / "theirs.nc"
    theirs.to_netcdf(nc)
    again = read_movement(nc)
    np.testing.assert_allclose(again.positions, ours.positions, rtol=0, atol=1e-9)
    assert again.fps == pytest.approx(15.0)
    assert movement.__version__


def test_a_two_animal_dataset_is_read_per_individual(tmp_path):
    n = 20
    pos = np.random.default_rng(1).normal(size=(n, 2, 3, 2))
    ds = xr.Dataset({"position": (("time", "space", "keypoints", "individuals"), pos),
                     "confidence": (("time", "keypoints", "individuals"), np.ones((n, 3, 2)))},
                    coords={"time": np.arange(n) / 25.0, "space": ["x", "y"],
                            "keypoints": ["nose", "LF", "RF"], "individuals": ["a", "b"]},
                    attrs={"ds_type": "poses", "fps": 25.0})
    path = tmp_path / "two.nc"
    ds.to_netcdf(path)
    b = load(path, TrackOptions(individual="b"))
    np.testing.assert_array_equal(b.points.positions, pos[..., 1].transpose(0, 2, 1))
    src = load(path)
    assert any("holds 2 animals (a, b)" in w for w in src.points.meta["warnings"])


def test_points_writes_a_movement_file_the_cli_reads_back(tmp_path):
    import json

    from typer.testing import CliRunner

    from mkmquad_cli.cli.app import app

    dlc = shared_file(DLC)
    nc = tmp_path / "out.nc"
    res = CliRunner().invoke(app, ["points", str(dlc), "--fps", "15", "-o", str(nc)])
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(app, ["info", str(nc), "--json"])
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    assert info["format"] == "movement" and info["fps"] == 15.0 and info["frames"] == 128
    assert info["assumptions"]["fps"]["source"] == "file"
