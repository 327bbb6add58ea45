"""`mkmquad encode`, `reconstruct`, `cut` and `info` on S4D files, as a user runs them."""

from __future__ import annotations

import json

import numpy as np
from testdata import DOG_SAMPLE
from typer.testing import CliRunner

from mkmquad_cli.cli.app import app
from mkmquad_cli.pipelines.load import load

runner = CliRunner()

HORSE_TOML = """units = "cm"
pattern = "unguligrade"
fore = [36.0, 38.0, 31.0, 14.0]
hind = [40.0, 40.0, 29.0, 12.0]
"""


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_encode_info_reconstruct_round_trip(tmp_path):
    s4d = tmp_path / "dog walk.s4d"  # a space in the name, as in the DLC files
    res = run("encode", DOG_SAMPLE, "-o", s4d, "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["frames"] == 548 and summary["pattern"] == "digitigrade"
    res = run("info", s4d, "--json")
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    assert info["format"] == "s4d" and info["version"] == "1.0" and info["has_skeleton"]
    assert info["legs"]["LF"]["joints"][0] == "LeftArm"
    assert "S4D 1.0" in run("info", s4d).stdout
    out = tmp_path / "back.bvh"
    res = run("reconstruct", s4d, "-o", out)
    assert res.exit_code == 0, res.output
    a, b = load(DOG_SAMPLE).points, load(out).points
    assert np.abs(a.positions - b.positions).max() < 1e-4  # cm; the BVH text keeps ~7 digits


def test_reconstruct_on_a_morphology_with_a_plot(tmp_path):
    s4d = tmp_path / "dog.s4d"
    assert run("encode", DOG_SAMPLE, "-o", s4d).exit_code == 0
    toml = tmp_path / "horse.toml"
    toml.write_text(HORSE_TOML)
    out, png = tmp_path / "horse.bvh", tmp_path / "sticks.png"
    res = run("reconstruct", s4d, "--morphology", toml, "-o", out, "--plot", png, "--json")
    assert res.exit_code == 0, res.output
    report = json.loads(res.stdout)
    assert report["pattern"] == "unguligrade" and sum(report["clamped_frames"].values()) == 0
    assert png.stat().st_size > 10_000
    res = run("classify", out, "--json")
    assert res.exit_code == 0, res.output
    assert {"pace", "trot"} & {b["gait"] for b in json.loads(res.stdout)["bouts"]}


def test_cut_a_loop_to_s4d_and_bvh_and_classify_an_s4d(tmp_path):
    loop = tmp_path / "trot.s4d"
    res = run("cut", DOG_SAMPLE, "--bout", 1, "--loop", "-o", loop, "--json")
    assert res.exit_code == 0, res.output
    report = json.loads(res.stdout)
    assert report["gait"] == "trot" and report["loop"]["frames"] == report["end"] - report["start"]
    assert json.loads(run("info", loop, "--json").stdout)["loop"]["frames"] > 0
    res = run("cut", DOG_SAMPLE, "--bout", 0, "-o", tmp_path / "pace.bvh")
    assert res.exit_code == 0, res.output
    res = run("classify", tmp_path / "pace.bvh", "--json")
    assert json.loads(res.stdout)["bouts"][0]["gait"] == "pace"
    s4d = tmp_path / "dog.s4d"
    run("encode", DOG_SAMPLE, "-o", s4d)
    res = run("classify", s4d, "--json")
    assert res.exit_code == 0 and json.loads(res.stdout)["gait"] == "pace"


def test_bad_inputs_give_one_line_errors(tmp_path):
    bad = tmp_path / "bad.s4d"
    bad.write_bytes(b"\x89S4D\r\n\x1a\n\x07\x00\x00\x00\x10\x00\x00\x00{}")
    for cmd in (["reconstruct", bad, "-o", tmp_path / "x.bvh"], ["info", bad],
                ["classify", bad]):
        res = run(*cmd)
        assert res.exit_code == 1, res.output
        line = res.stderr.strip()
        assert "\n" not in line and line.startswith("mkmquad: error:") and "major version 7" in line
    assert not (tmp_path / "x.bvh").exists()
    res = run("cut", DOG_SAMPLE, "--bout", 9, "-o", tmp_path / "x.s4d")
    assert res.exit_code == 1 and "no bout 9" in res.stderr
    toml = tmp_path / "m.toml"
    toml.write_text("fore = [1, 2]\n")
    good = tmp_path / "dog.s4d"
    run("encode", DOG_SAMPLE, "-o", good)
    res = run("reconstruct", good, "--morphology", toml, "-o", tmp_path / "y.bvh")
    assert res.exit_code == 1 and "'fore' must list 4 lengths" in res.stderr
    human = DOG_SAMPLE.parents[1] / "tests" / "data" / "human_mixamo_freebvh.bvh"
    res = run("encode", human, "-o", tmp_path / "h.s4d")
    assert res.exit_code == 1 and res.stderr.startswith("mkmquad: error:")


def test_bad_option_values_are_usage_errors_not_internal_ones(tmp_path):
    s4d = tmp_path / "dog.s4d"
    run("encode", DOG_SAMPLE, "-o", s4d)
    for cmd in (["reconstruct", s4d, "-o", tmp_path / "x.bvh", "--pattern", "hoofed"],
                ["classify", DOG_SAMPLE, "--reference", "XX"],
                ["batch", DOG_SAMPLE, "--do", "bogus", "-o", tmp_path / "t.csv"],
                ["cut", DOG_SAMPLE, "-o", tmp_path / "x.txt"]):
        res = run(*cmd)
        assert res.exit_code == 2, (cmd, res.output)
        assert res.stderr.startswith("mkmquad: error: ") and "internal" not in res.stderr
