"""`mkmquad info` and `mkmquad points` as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from testdata import DATA, DOG_SAMPLE, shared_data_dir
from typer.testing import CliRunner

from mkmquad_cli import load
from mkmquad_cli.cli.app import app

runner = CliRunner()

SHARED = sorted(p for p in shared_data_dir().glob("*/*")
                if p.suffix in (".bvh", ".h5", ".csv", ".txt") and "reference" not in str(p))
VHDC_OPTS = ["--columns", "Head,Withers,Sacrum,FL,FR,HL,HR", "--fps", "60", "--units", "m",
             "--up", "z"]


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def opts_for(path):
    return VHDC_OPTS if "kinematics" in path.name else []


@pytest.mark.skipif(not SHARED, reason="shared test data not found (set MKMQUAD_TEST_DATA)")
@pytest.mark.parametrize("path", SHARED, ids=lambda p: p.name[:40])
def test_info_works_on_every_shared_file(path):
    res = run("info", path, "--json", *opts_for(path))
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    assert info["frames"] > 0 and info["fps"] > 0 and info["points"]
    assert info["format"] in ("bvh", "dlc", "table")
    if "human" in str(path):
        assert info["limbs"] is None and "leaf chain" in info["limb_error"]
    else:
        assert set(info["limbs"]) == {"LF", "RF", "LH", "RH"}
        for limb in info["limbs"].values():
            assert limb["chain"] and limb["length"] > 0


def test_info_json_shape_on_the_dog():
    res = run("info", DOG_SAMPLE, "--json")
    info = json.loads(res.stdout)
    assert info["format"] == "bvh" and info["frames"] == 548
    assert info["fps"] == pytest.approx(60, rel=1e-5)
    assert len(info["points"]) == 27 and "LeftHand_end" in info["points"]
    assert info["limbs"]["LF"]["chain"] == ["LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
                                            "LeftHand_end"]
    assert info["limbs"]["LH"]["length"] == pytest.approx(44.8)
    assert info["units"] == "cm" and info["up_axis"] == "y"
    assert any("root OFFSET is not zero" in w for w in info["warnings"])


def test_info_text_is_readable():
    res = run("info", DOG_SAMPLE)
    assert res.exit_code == 0
    assert "LF  LeftShoulder > LeftArm" in res.stdout and "60 fps" in res.stdout


def test_info_flags_a_rest_pose_first_frame(tmp_path):
    text = (DATA / "bad" / "good.bvh").read_text().replace(
        "1 20 0 0 0 5 20 0 0", "1 20 0 10 0 5 20 0 0").replace("0 20 0 0 0 0 10 0 0",
                                                              "0 20 0 0 0 0 0 0 0")
    p = tmp_path / "tpose.bvh"
    p.write_text(text)
    info = json.loads(run("info", p, "--json").stdout)
    assert any("rest/T-pose" in w for w in info["warnings"])


def test_info_reports_missing_runs(tmp_path):
    p = tmp_path / "gappy.csv"
    rows = ["a_x,a_y,b_x,b_y"] + [f"{i},{i},{'' if 5 <= i < 30 else i},{i}" for i in range(40)]
    p.write_text("\n".join(rows) + "\n")
    info = json.loads(run("info", p, "--json", "--fps", "25").stdout)
    assert info["missing"]["b"]["longest_gap_frames"] == 25
    assert info["missing"]["b"]["longest_gap_start"] == 5
    assert any("b: 62% missing" in w for w in info["warnings"])


@pytest.mark.parametrize("suffix", [".csv", ".parquet", ".npy"])
def test_points_table_matches_fk(tmp_path, suffix):
    out = tmp_path / f"dog{suffix}"
    res = run("points", DOG_SAMPLE, "-o", out)
    assert res.exit_code == 0, res.output
    pts = load(DOG_SAMPLE).points
    if suffix == ".csv":
        df = pd.read_csv(out)
    elif suffix == ".parquet":
        df = pd.read_parquet(out)
    else:
        df = pd.DataFrame(np.load(out))
    assert list(df.columns[:5]) == ["frame", "time", "Hips_x", "Hips_y", "Hips_z"]
    assert len(df.columns) == 2 + 27 * 3
    np.testing.assert_array_equal(df["frame"], np.arange(548))
    np.testing.assert_array_equal(df["LeftHand_end_y"].to_numpy(),
                                  pts["LeftHand_end"][:, 1])  # exact, whatever the format


def test_points_of_2d_tracks_have_no_z_and_keep_confidence(tmp_path):
    src = tmp_path / "t.csv"
    src.write_text("nose_x,nose_y,nose_likelihood\n1,2,0.9\n3,4,0.2\n")
    out = tmp_path / "o.csv"
    assert run("points", src, "-o", out, "--fps", "10").exit_code == 0
    df = pd.read_csv(out)
    assert list(df.columns) == ["frame", "time", "nose_x", "nose_y", "nose_conf"]
    assert np.isnan(df["nose_x"][1]) and df["nose_conf"][1] == 0.2
    assert df["time"][1] == 0.1


@pytest.mark.parametrize("name", ["short_row.bvh", "two_roots.bvh", "binary_junk.bvh"])
def test_bad_file_is_one_line_and_nonzero(name):
    res = run("info", DATA / "bad" / name)
    assert res.exit_code == 1
    assert res.stderr.startswith("mkmquad: error: ") and res.stderr.count("\n") == 1
    assert "Traceback" not in res.output


def test_missing_file_and_bad_output_suffix(tmp_path):
    res = run("info", tmp_path / "none.bvh")
    assert res.exit_code == 1 and "no such file" in res.stderr
    res = run("points", DOG_SAMPLE, "-o", tmp_path / "x.xlsx")
    assert res.exit_code == 1 and "output must end in" in res.stderr
    assert not (tmp_path / "x.xlsx").exists()


def test_limb_option_with_a_missing_joint_is_an_error():
    res = run("info", DOG_SAMPLE, "--limb", "LF=Nope")
    assert res.exit_code == 1 and "'Nope', which is not a point" in res.stderr


@pytest.mark.slow  # a fresh interpreter
def test_python_dash_m_works():
    res = subprocess.run([sys.executable, "-m", "mkmquad_cli", "info", str(DOG_SAMPLE), "--json"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["frames"] == 548
