"""Gaits of real clips whose gait is known independently (SOURCES.md, third-party labels)."""

from __future__ import annotations

import json

import pandas as pd
from testdata import DATA, DOG_SAMPLE, shared_file
from typer.testing import CliRunner

from mkmquad_cli import TrackOptions, find_limb_map, load
from mkmquad_cli.cli.app import app
from mkmquad_cli.pipelines.classify import classify_detection
from mkmquad_cli.pipelines.detect import run_detect

VHDC = TrackOptions(columns=("Head", "Withers", "Sacrum", "FL", "FR", "HL", "HR"), fps=60,
                    units="m", up_axis="z")


def gaits_of(path, options=TrackOptions()):
    src = load(path, options)
    return classify_detection(run_detect(src, find_limb_map(src.points)))


def test_d1_007_paces():
    ga = gaits_of(shared_file("dog_mann/D1_007_KAN01_001.bvh"))
    assert ga.bouts and all(b.gait == "pace" for b in ga.bouts)
    assert ga.gait == "pace"


def test_d1_009_pace_then_trot_with_the_transition_in_375_405():
    ga = gaits_of(DOG_SAMPLE)
    assert [b.gait for b in ga.bouts] == ["pace", "trot"]
    (t,) = ga.transitions
    assert (t["from"], t["to"]) == ("pace", "trot")
    assert 375 <= t["start"] <= t["end"] <= 405


def test_d1_010_is_an_asymmetric_gait_a_rotary_gallop():
    """Evidence: pair phases far from 50% (asymmetric), hind lead L and fore lead R (opposite
    sides: rotary), four beats with a suspension — what an independent check read too."""
    ga = gaits_of(shared_file("dog_mann/D1_010_KAN01_001.bvh"))
    assert [b.gait for b in ga.bouts] == ["rotary_gallop"]
    steady = [s for s in ga.strides if s.steady]
    assert all(abs(s.fore_phase - 50) > 10 for s in steady)
    assert all((s.fore_lead, s.hind_lead) == ("R", "L") for s in steady)
    assert all(s.suspensions >= 1 for s in steady)


def test_d1_001_idle_has_no_bouts():
    ga = gaits_of(shared_file("dog_mann/D1_001_KAN01_001.bvh"))
    assert ga.bouts == [] and ga.transitions == []


def test_vhdc_horse_walk_is_a_lateral_sequence_walk_and_trot_a_trot():
    walk = gaits_of(DATA / "Horse1_M1_walk1_kinematics.txt", VHDC)
    assert [b.gait for b in walk.bouts] == ["walk"]
    assert all(s.subtype in ("LSLC", "lateral_singlefoot", "LSDC")
               for s in walk.strides if s.steady)
    assert 15 <= walk.bouts[0].mean_limb_phase <= 35 and walk.bouts[0].mean_beta > 50
    trot = gaits_of(DATA / "Horse1_M1_trot1_kinematics.txt", VHDC)
    assert [b.gait for b in trot.bouts] == ["trot"]
    # speeds in m/s from the markers (the treadmill belt re-added by the data's processing)
    assert 1.0 < walk.bouts[0].mean_speed < 2.0 and 2.0 < trot.bouts[0].mean_speed < 4.0
    assert all(s.froude is not None and s.froude > 0 for s in trot.strides if s.steady)



JONES = ("horse_dlc/20210201 JONES WALK_12_1612185743461DLC_resnet101_Main_Model_FullResNov1"
         "shuffle1_1030000.h5")


def test_dlc_horse_walk_is_a_walk_once_its_label_swaps_are_undone():
    """The DeepLabCut side view (15 fps) gives the hooves each other's labels where the legs
    cross (34 swaps, 12 doubled labels over 128 frames); as tracked, the hind supports break
    up and only one stride is steady. With the swaps undone (the default for pose tracks): a
    lateral-sequence walk bout of three strides, β ≈ 73, D ≈ 24."""
    src = load(shared_file(JONES), TrackOptions(fps=15))
    lm = find_limb_map(src.points)
    raw = classify_detection(run_detect(src, lm, repair=False))
    assert raw.bouts == []
    det = run_detect(src, lm)
    assert sum(r.action == "swap" for r in det.repairs) >= 10
    ga = classify_detection(det)
    assert ga.gait == "walk" and [b.gait for b in ga.bouts] == ["walk"]
    (bout,) = ga.bouts
    assert bout.strides >= 3 and 15 <= bout.mean_limb_phase <= 35 and bout.mean_beta > 50


runner = CliRunner()


def test_classify_json_shape(tmp_path):
    out = tmp_path / "strides.csv"
    res = runner.invoke(app, ["classify", str(DOG_SAMPLE), "--json", "-o", str(out)])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert {"source", "fps", "gait", "strides", "bouts", "transitions"} <= set(d)
    s = d["strides"][0]
    assert {"start", "end", "gait", "steady", "duty_factor", "limb_phase"} <= set(s)
    assert set(s["duty_factor"]) == {"LF", "RF", "LH", "RH"}
    assert {"start", "end", "gait", "strides"} <= set(d["bouts"][0])
    assert {"from", "to", "start", "end"} <= set(d["transitions"][0])
    table = pd.read_csv(out)
    assert len(table) == len(d["strides"]) and "duty_LF" in table.columns


def test_classify_reads_a_support_table(tmp_path):
    sup = tmp_path / "sup.csv"
    assert runner.invoke(app, ["detect", str(DOG_SAMPLE), "-o", str(sup)]).exit_code == 0
    res = runner.invoke(app, ["classify", str(sup), "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert [b["gait"] for b in d["bouts"]] == ["pace", "trot"]


def test_classify_too_few_strides_says_so():
    res = runner.invoke(app, ["classify", str(shared_file(
        "horse_dlc/20210201 Bob walk_28_1612213393134DLC_resnet101_Main_Model_FullResNov1"
        "shuffle1_1030000.h5"))])
    assert res.exit_code == 0 and "too few strides" in res.stdout


def test_classify_bad_table(tmp_path):
    bad = tmp_path / "t.csv"
    bad.write_text("limb,start_frame,end_frame\nXX,1,5\n")
    res = runner.invoke(app, ["classify", str(bad), "--fps", "60"])
    assert res.exit_code == 1 and "limb 'XX'" in res.stderr
