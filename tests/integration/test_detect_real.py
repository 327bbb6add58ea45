"""Support detection and posture on real clips whose answer is known independently."""

from __future__ import annotations

import json

import numpy as np
import pytest
from testdata import DATA, DOG_SAMPLE, shared_file
from typer.testing import CliRunner

from mkmquad_cli import TrackOptions, find_limb_map, load
from mkmquad_cli.cli.app import app
from mkmquad_cli.core.limbs import LIMBS
from mkmquad_cli.detect.support import detect_support
from mkmquad_cli.io.support_table import read_support_table

VHDC = TrackOptions(columns=("Head", "Withers", "Sacrum", "FL", "FR", "HL", "HR"), fps=60,
                    units="m", up_axis="z")
JONES = ("horse_dlc/20210201 JONES WALK_12_1612185743461DLC_resnet101_Main_Model_FullRes"
         "Nov1shuffle1_1030000.h5")


def detect_file(path, options=TrackOptions()):
    src = load(path, options)
    return detect_support(src.points, find_limb_map(src.points))


def regular(intervals, tolerance=0.5):
    """Durations within ±tolerance of their median."""
    d = np.array([b - a for a, b in intervals], float)
    return len(d) >= 3 and np.all(np.abs(d - np.median(d)) <= tolerance * np.median(d))


def alternate(a, b):
    """Between two touchdowns of one limb there is exactly one touchdown of the other."""
    ta = [s for s, _ in a]
    tb = np.array([s for s, _ in b])
    return all(((tb >= x) & (tb < y)).sum() == 1 for x, y in zip(ta, ta[1:], strict=False))


def test_d1_007_pace_counted_by_hand():
    """Counted on the detector view (mkmquad detect D1_007_KAN01_001.bvh --plot): LF shows 14
    swing peaks (one stand-up step, then 13 pace steps), so 15 supports — the first is the dog
    sitting then standing, the last a touchdown in the final frames; RF 15, LH 15, RH 14."""
    sup = detect_file(shared_file("dog_mann/D1_007_KAN01_001.bvh"))
    assert [len(sup.limbs[k].stance) for k in LIMBS] == [15, 15, 15, 14]
    for k in LIMBS:
        loco = [iv for iv in sup.limbs[k].locomotion_stance if iv[1] < sup.frames]
        assert len(loco) >= 12 and regular(loco), k
    assert alternate(sup.limbs["LF"].locomotion_stance, sup.limbs["RF"].locomotion_stance)
    assert alternate(sup.limbs["LH"].locomotion_stance, sup.limbs["RH"].locomotion_stance)
    # Digitigrade, by the fallback rule (the skeleton has no toe joint), not fooled by the sit.
    assert sup.pattern == "digitigrade" and sup.pattern_basis == "extremity_as_digits"


def test_d1_009_pace_then_trot_regular_and_digitigrade():
    sup = detect_file(DOG_SAMPLE)
    for k in LIMBS:
        assert len(sup.limbs[k].locomotion_stance) >= 10, k
    assert alternate(sup.limbs["LF"].locomotion_stance, sup.limbs["RF"].locomotion_stance)
    assert sup.pattern == "digitigrade"


def test_d1_010_sitting_hock_is_not_plantigrade():
    sup = detect_file(shared_file("dog_mann/D1_010_KAN01_001.bvh"))
    assert sup.pattern == "digitigrade"
    assert sup.pattern_fore == sup.pattern_hind == "digitigrade"
    for k in ("LH", "RH"):  # the hock lies on the floor while sitting, not during the gallop
        loco = sup.limbs[k].locomotion_stance
        assert loco and all(a > 300 for a, _ in loco)


def test_d1_001_idle_has_no_sustained_locomotion_and_no_posture_claim():
    sup = detect_file(shared_file("dog_mann/D1_001_KAN01_001.bvh"))
    assert all(not sup.limbs[k].locomotion_stance for k in LIMBS)
    assert sup.pattern == "unknown"


@pytest.mark.parametrize("name,df_range", [("walk1", (0.5, 0.75)), ("trot1", (0.3, 0.5))])
def test_vhdc_horse_four_regular_limbs(name, df_range):
    sup = detect_file(DATA / f"Horse1_M1_{name}_kinematics.txt", VHDC)
    for k in LIMBS:
        ls = sup.limbs[k]
        inner = [iv for iv in ls.stance if iv[0] > 0 and iv[1] < sup.frames]
        assert len(inner) >= 8 and regular(inner, 0.25), k
        assert df_range[0] <= ls.duty_factor <= df_range[1], (k, ls.duty_factor)
    assert alternate(sup.limbs["LF"].stance, sup.limbs["RF"].stance)
    assert sup.pattern == "unknown" and sup.pattern_basis == "no_joint_above_extremity"


def test_dlc_horse_walk_has_plausible_stances():
    """2-D side view, 15 fps, noisy hind tracks: each limb's supports last like a walk's."""
    sup = detect_file(shared_file(JONES), TrackOptions(fps=15))
    assert sup.ground.tilt_deg > 2  # the ground line drops across the image
    for k in LIMBS:
        ls = sup.limbs[k]
        d = np.array([b - a for a, b in ls.stance]) / sup.fps
        assert len(d) >= 5, k
        assert 0.3 <= np.median(d) <= 1.2, (k, np.median(d))
        assert 0.45 <= ls.duty_factor <= 0.8, (k, ls.duty_factor)


# --------------------------------------------------------------------------- the command

runner = CliRunner()


def test_cat_loop_on_the_spot():
    """The keyed cat walks on the spot (41 frames). Read off its positions by hand: the left
    fore paw rests at its lowest (y = 2.4) in frames 12-20 and swings forward in frames 36-40;
    the left hind paw rests in frames 0-10 and swings in frames 26-30. A ground fitted to the
    paws' slow samples alone put every paw in support for the whole loop (a keyed paw comes down
    vertically, more slowly than it slides back on the spot): on the spot the fit takes the
    lowest of them."""
    sup = detect_file(shared_file("cat_keyed/defaultAnim_Walk.bvh"))
    assert sup.treadmill["mode"] != "ground"
    for limb, down, swing in (("LF", range(12, 21), range(36, 41)),
                              ("LH", range(0, 11), range(26, 31))):
        mask = np.zeros(sup.frames, bool)
        for a, b in sup.limbs[limb].stance:
            mask[a:b] = True
        assert mask[list(down)].all() and not mask[list(swing)].any(), limb


def test_detect_json_shape_and_support_table(tmp_path):
    out = tmp_path / "support.csv"
    res = runner.invoke(app, ["detect", str(DOG_SAMPLE), "--json", "-o", str(out)])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert {"source", "fps", "frames", "pattern", "thresholds", "limbs"} <= set(d)
    assert d["pattern"] in ("plantigrade", "digitigrade", "unguligrade", "unknown")
    for k in LIMBS:
        limb = d["limbs"][k]
        assert isinstance(limb["point"], str)
        assert all(len(iv) == 2 and iv[0] < iv[1] for iv in limb["stance"])
        assert isinstance(limb["unknown"], list)
    table, fps = read_support_table(out)
    assert fps == pytest.approx(d["fps"], rel=1e-6)
    assert {k: [list(iv) for iv in v] for k, v in table.items()} == {
        k: d["limbs"][k]["stance"] for k in LIMBS}


@pytest.mark.slow  # detection three times over, and a figure
def test_detect_text_plot_and_auto(tmp_path):
    png = tmp_path / "view.png"
    res = runner.invoke(app, ["detect", str(DOG_SAMPLE), "--plot", str(png), "--auto"])
    assert res.exit_code == 0, res.output
    assert "pattern: digitigrade" in res.stdout and "auto: chose" in res.stdout
    assert png.stat().st_size > 20_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_detect_overrides(tmp_path):
    res = runner.invoke(app, ["detect", str(DOG_SAMPLE), "--json", "--height", "0.03",
                              "--speed", "0.5", "--pattern", "plantigrade"])
    d = json.loads(res.stdout)
    assert d["thresholds"]["height_enter_leglen"] == 0.03
    assert d["thresholds"]["speed_enter_leglen_s"] == 0.5
    assert d["pattern"] == "plantigrade" and d["pattern_basis"] == "user"


def test_detect_errors_are_clean():
    res = runner.invoke(app, ["detect", str(DOG_SAMPLE), "--limb", "LF=Nowhere"])
    assert res.exit_code == 1 and "'Nowhere', which is not a point" in res.stderr
    assert "Traceback" not in res.output


def test_a_value_outside_an_options_choices_is_a_usage_error_listing_them():
    res = runner.invoke(app, ["detect", str(DOG_SAMPLE), "--pattern", "tiptoe"])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert "'tiptoe' is not one of 'plantigrade', 'digitigrade', 'unguligrade'" in res.stderr


def test_detect_on_a_file_with_no_legs():
    res = runner.invoke(app, ["detect", str(DATA / "human_mixamo_freebvh.bvh")])
    assert res.exit_code == 1 and "a quadruped needs 4" in res.stderr


def test_synth_command(tmp_path):
    out = tmp_path / "g.bvh"
    res = runner.invoke(app, ["synth", "-o", str(out), "--gait", "bound", "--fps", "90",
                              "--units", "cm"])
    assert res.exit_code == 0, res.output
    truth = json.loads((tmp_path / "g.truth.json").read_text())
    assert truth["gait"] == "bound" and truth["fps"] == 90
    res = runner.invoke(app, ["synth", "-o", str(out), "--gait", "moonwalk"])
    assert res.exit_code != 0 and "unknown gait" in res.output
