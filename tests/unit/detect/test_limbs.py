"""Limb mapping from topology and geometry; names only as hints."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from testdata import DATA, DOG_SAMPLE, shared_file

from mkmquad_cli import LimbMapError, TrackOptions, find_limb_map, load
from mkmquad_cli.io.limb_file import parse_limb_options, read_limb_file

DOG_CHAINS = {
    "LF": ("LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftHand_end"),
    "RF": ("RightShoulder", "RightArm", "RightForeArm", "RightHand", "RightHand_end"),
    "LH": ("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftFoot_end"),
    "RH": ("RightUpLeg", "RightLeg", "RightFoot", "RightFoot_end"),
}
VHDC = ("Head", "Withers", "Sacrum", "FL", "FR", "HL", "HR")


def chains(lm):
    return {k: v.chain for k, v in lm.limbs.items()}


def test_mann_dog_maps_and_lengths_are_rest_lengths():
    lm = find_limb_map(load(DOG_SAMPLE).points)
    assert chains(lm) == DOG_CHAINS
    # Rest-pose segment sums from the file: fore 8 + 15.2 + 17.8 + 7.2, hind 16 + 18 + 10.8.
    assert lm.limbs["LF"].length == pytest.approx(48.2, abs=1e-6)
    assert lm.limbs["RF"].length == pytest.approx(np.sqrt(8**2 + 0.151654**2) + 40.2, abs=1e-6)
    assert lm.limbs["LH"].length == pytest.approx(44.8, abs=1e-6)
    assert lm.spine[0] == "Tail1_end" and lm.spine[-1] == "Head_end"
    assert lm.method == "auto" and not lm.notes


@pytest.mark.parametrize("clip", ["D1_001_KAN01_001", "D1_007_KAN01_001", "D1_010_KAN01_001"])
def test_mann_dog_other_clips(clip):
    assert chains(find_limb_map(load(shared_file(f"dog_mann/{clip}.bvh")).points)) == DOG_CHAINS


def rotate_about_up(pts, degrees):
    r = Rotation.from_euler("y", degrees, degrees=True).as_matrix()
    return replace(pts, positions=pts.positions @ r.T)


@pytest.mark.parametrize("heading", [37.0, 90.0, 180.0, 271.0])
def test_mapping_does_not_depend_on_heading(heading):
    pts = rotate_about_up(load(DOG_SAMPLE).points, heading)
    assert chains(find_limb_map(pts)) == DOG_CHAINS


def test_geometry_not_names_decides_left_and_right():
    """Mirror the dog (z -> -z): geometry must now call the 'Left*' legs right, and say so."""
    pts = load(DOG_SAMPLE).points
    mirrored = replace(pts, positions=pts.positions * np.array([1, 1, -1]))
    lm = find_limb_map(mirrored)
    assert lm.limbs["RF"].chain == DOG_CHAINS["LF"]
    assert lm.limbs["LH"].chain == DOG_CHAINS["RH"]
    assert any("names say side" in n for n in lm.notes)


def test_dlc_horse_maps_by_keypoint_names():
    lm = find_limb_map(load(shared_file(
        "horse_dlc/20210201 JONES WALK_12_1612185743461DLC_resnet101_Main_Model_FullResNov1"
        "shuffle1_1030000.h5")).points)
    assert chains(lm) == {
        "LF": ("LeftKnee", "LeftFrontFetlock", "LeftFrontHoof"),
        "RF": ("RightKnee", "RightFrontFetlock", "RightFrontHoof"),
        "LH": ("LeftHock", "LeftHindFetlock", "LeftHindHoof"),
        "RH": ("RightHock", "RightHindFetlock", "RightHindHoof"),
    }
    assert lm.limbs["LF"].length_basis == "withers_height"
    assert lm.limbs["LH"].length_basis == "sacrum_height"
    assert 200 < lm.limbs["LF"].length < 600  # pixels: the horse's withers height in the image


def vhdc(names=VHDC):
    return load(DATA / "Horse1_M1_walk1_kinematics.txt",
                TrackOptions(columns=names, fps=60, units="m", up_axis="z")).points


def test_vhdc_horse_by_geometry_with_names_hidden():
    """No usable names: feet by height, fore/hind by travel (+X), left = up × forward."""
    anon = tuple(f"m{k}" for k in range(7))
    lm = find_limb_map(vhdc(anon))
    truth = {"LF": "m3", "RF": "m4", "LH": "m5", "RH": "m6"}
    assert {k: v.extremity for k, v in lm.limbs.items()} == truth
    assert any("direction of travel" in n for n in lm.notes)


def test_vhdc_horse_with_names():
    lm = find_limb_map(vhdc())
    assert {k: v.chain for k, v in lm.limbs.items()} == {"LF": ("FL",), "RF": ("FR",),
                                                         "LH": ("HL",), "RH": ("HR",)}
    assert lm.limbs["LF"].length_basis == "withers_height"
    assert 1.0 < lm.limbs["LF"].length < 1.8  # withers height of a horse, metres
    assert lm.spine == ("Sacrum", "Withers", "Head")


def test_human_is_not_a_quadruped():
    with pytest.raises(LimbMapError, match="found 2 leaf chain"):
        find_limb_map(load(DATA / "human_mixamo_freebvh.bvh").points)


def test_explicit_limbs_for_a_human_crawl():
    pts = load(DATA / "human_mixamo_freebvh.bvh").points
    explicit = parse_limb_options(["LF=mixamorig:LeftHand", "RF=mixamorig:RightHand",
                                   "LH=mixamorig:LeftToeBase_end", "RH=mixamorig:RightToeBase_end"])
    lm = find_limb_map(pts, explicit)
    assert lm.limbs["LF"].extremity == "mixamorig:LeftHand"
    assert lm.limbs["LF"].chain[0] == "mixamorig:LeftShoulder"


def test_explicit_limb_naming_a_missing_point():
    with pytest.raises(LimbMapError, match="'NoSuchJoint', which is not a point"):
        find_limb_map(load(DOG_SAMPLE).points, {"LF": "NoSuchJoint"})


def test_limb_file(tmp_path):
    p = tmp_path / "limbs.toml"
    p.write_text('[limbs]\nLF = ["LeftArm", "LeftForeArm", "LeftHand", "LeftHand_end"]\n'
                 'RF = ["RightArm", "RightForeArm", "RightHand", "RightHand_end"]\n'
                 'LH = ["LeftLeg", "LeftFoot", "LeftFoot_end"]\n'
                 'RH = ["RightLeg", "RightFoot", "RightFoot_end"]\n')
    lm = find_limb_map(load(DOG_SAMPLE).points, read_limb_file(p), method="file")
    assert lm.limbs["LF"].chain == ("LeftArm", "LeftForeArm", "LeftHand", "LeftHand_end")
    assert lm.limbs["LF"].length == pytest.approx(40.2)
    assert lm.method == "file"
    bad = tmp_path / "bad.toml"
    bad.write_text("[limbs\nLF=")
    with pytest.raises(LimbMapError, match="not valid TOML"):
        read_limb_file(bad)


def test_cat_prefers_the_leg_chain_over_ik_controls():
    lm = find_limb_map(load(shared_file("cat_keyed/defaultAnim_Walk.bvh")).points)
    assert lm.limbs["LF"].chain[0] == "FrontLeg1.L" and lm.limbs["LF"].extremity == "FrontLeg4.L_end"
    assert lm.limbs["RH"].chain[0] == "BackLeg1.R"
