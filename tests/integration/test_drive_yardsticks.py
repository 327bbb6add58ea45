"""Issue 27's yardsticks for the engine driven by speed and heading, measured on the written BVH
(tests/drive_measure.py: `classify` on the file, the feet by the tests' own reader and forward
kinematics, the Froude number from the body's hip height as the engine was given it).

- A speed ramp from Fr 0.1 to 4 and back reads the model's sequence for the body's class
  (walk -> trot -> gallop -> trot -> walk; a graviportal giant walk -> amble -> walk), changing
  gait where the model says, every steady stride within +-25% of Alexander's stride, lags in
  their gait's band.
- A stop stands on four planted paws within a second, none in the air, with no velocity step
  bigger than a steady run's, wherever in the stride the stop comes (eight stop times across
  it). The engine's root glides at the commanded speed (its steady
  per-frame steps under 4e-4 g), so the steady run is the real dog's of sample_data: its
  root's per-frame velocity steps over its steady pace, as accelerations (in g, which dynamic
  similarity keeps across sizes): 99% of them under 0.65 g (the largest 0.82 g). A stop
  brakes at 0.50 g.
- A curve and a figure-eight follow the commanded heading within 5 degrees.
"""

from __future__ import annotations

import numpy as np
import pytest
from drive_measure import (
    curve_report,
    curve_scene,
    ramp_report,
    ramp_scene,
    steady_run_g,
    stop_report,
    stop_scene,
    stop_times,
)
from testdata import DOG_SAMPLE

from mkmquad_cli.engine.scenario import read_scenario
from mkmquad_cli.gait.body import preset, write_body
from mkmquad_cli.gait.locomotion import speed_at
from mkmquad_cli.pipelines.animate import animate
from mkmquad_cli.pipelines.animate_output import write_outputs

SEQUENCE = {"mammal": ["walk", "trot", "gallop", "trot", "walk"],
            "ungulate": ["walk", "trot", "gallop", "trot", "walk"],
            "graviportal": ["walk", "amble", "walk"]}


def _body(tmp_path, name):
    spec = preset(name)
    path = tmp_path / f"{name}.toml"
    write_body(spec, path)
    return spec, path


def _run(tmp_path, text: str, name: str = "scene"):
    scene = tmp_path / f"{name}_scene.toml"
    scene.write_text(text)
    an = animate(read_scenario(scene))
    bvh = tmp_path / f"{name}.bvh"
    write_outputs(an, bvh)
    return an, bvh


#: Where a ramp's first change up is read (Fr): the issue's walk -> trot band; a graviportal's
#: walk -> amble about the model's 0.25 (docs/locomotion.md).
UP_BAND = {("walk", "trot"): (0.3, 0.6), ("walk", "amble"): (0.15, 0.35)}

#: The ramp begun later (its first hold 4.0 + 0.13 k s, k = 1...5), so that its changes come at
#: other points of the strides; those that do not hold yet, with what was measured.
BEAR_DUTY = ("the bear's gallop strides' hind duty factors vary from one stride to the next by "
             "up to 6 points at speed rising (one frame of its 27-29 is 3.4-3.7: 19.8, 24.1, "
             "22.3, 22.8, 17.7 ... begun at 4.13 s), and three of those steps are rises of "
             "4.3-6.0 points; its hind stances last 5 to 8 frames (the cause is not traced yet)")
BEAR_TROT = ("the bear's first trot stride has a hind duty factor 8.6 points under the next "
             "one's (one frame of its 33 is 3.0): the change's blended flags come on while the "
             "hind tips still fly (the left hind's 8 cm up at 4.5 m/s), and a landing begun "
             "there puts the left hind down six frames later, 11 cm short of its motion's "
             "footfall; followed to that footfall instead (a following swing's landing only "
             "where its tip is still), it lands four frames late, and the sweep's slides "
             "reach 1.23% on two cells")
BEAR_BOTH = ("the bear's first trot stride's hind duty factor is 2.7 points under the next "
             "one's (one frame of its 37 is 2.7), and its gallop strides' vary as begun at "
             "4.13 s: short hind stances in the transition strides, as begun at 4.39 s")
CAT_RAMP = ("the cat's walk -> trot reads at Fr 0.602, the issue's band ending at 0.6: the "
            "engine changes at the model's 0.50, the plan then waits for its break state and "
            "plays its transitional states while the speed goes on rising, and the change is "
            "read in the middle of the strides between the last walk and the first trot")
BEAR_LATE = ("the bear's walk -> trot reads at Fr 0.604, the band ending at 0.6, as the cat's "
             "does when begun at 4.26 s: the engine changes at the model's 0.50 and the change "
             "is read in the middle of the strides between the last walk and the first trot. "
             "Since a touching tip plants a foot only when still or stopping (contacts.py "
             "_tips), the stride before the change (at 5.57 s) reads a walk: its left hind "
             "lands a frame later, 4 mm behind its motion's stopping tip instead of 30 mm "
             "behind it moving at 3.1 m/s, and its hind pair phase comes into the symmetric "
             "band; before, it read no gait and the change read at Fr 0.52")
LATER = [("cat", 4.13),
         pytest.param("cat", 4.26, marks=pytest.mark.xfail(strict=True, reason=CAT_RAMP)),
         ("cat", 4.39), ("cat", 4.52), ("cat", 4.65),
         ("dog", 4.13), ("dog", 4.26), ("dog", 4.39), ("dog", 4.52), ("dog", 4.65),
         ("horse", 4.13), ("horse", 4.26), ("horse", 4.39), ("horse", 4.52), ("horse", 4.65),
         pytest.param("bear", 4.13, marks=pytest.mark.xfail(strict=True, reason=BEAR_DUTY)),
         ("bear", 4.26),
         pytest.param("bear", 4.39, marks=pytest.mark.xfail(strict=True, reason=BEAR_TROT)),
         pytest.param("bear", 4.52, marks=pytest.mark.xfail(strict=True, reason=BEAR_BOTH)),
         pytest.param("bear", 4.65, marks=pytest.mark.xfail(strict=True, reason=BEAR_DUTY))]


@pytest.mark.slow
@pytest.mark.parametrize("name, hold_s", [
    ("cat", 4.0), ("dog", 4.0), ("horse", 4.0),
    pytest.param("bear", 4.0, marks=pytest.mark.xfail(strict=True, reason=BEAR_LATE)),
    ("elephant", 4.0),
    ("sauropod", 4.0)] + LATER)
def test_a_speed_ramp_reads_the_models_gaits_in_order(tmp_path, name, hold_s):
    spec, path = _body(tmp_path, name)
    cls, hip = spec.locomotion_class, spec.hip_height
    text, _ = ramp_scene(path, hip, cls, hold_s=hold_s)
    _, bvh = _run(tmp_path, text, name)
    r = ramp_report(bvh, hip)
    assert r.sequence_ok(SEQUENCE[cls]), r.bouts
    ups = [(a, b, fr) for a, b, fr in r.changes if (a, b) in UP_BAND]
    assert ups and all(UP_BAND[a, b][0] <= fr <= UP_BAND[a, b][1] for a, b, fr in ups), ups
    assert not r.duty_rises, r.duty_rises  # the duty factor does not rise with speed in a gait
    gallops = [fr for a, b, fr in r.changes if (a, b) == ("trot", "gallop")]
    assert all(1.5 <= fr <= 3.2 for fr in gallops), r.changes
    ratio = np.array(r.stride_ratio)
    assert len(ratio) >= 10 and np.all(np.abs(ratio - 1) <= 0.25), ratio.round(2)
    assert not r.lags_out, r.lags_out


def _steady_run_g() -> float:
    """The real dog's steady accelerations, in g (`steady_run_g`: the 99th percentile of its
    root's per-frame velocity steps over its steady pace, frames 50-370 of the sample)."""
    return steady_run_g(DOG_SAMPLE, slice(50, 370))


def test_the_real_dogs_steady_run_sets_the_stops_bound():
    assert 0.6 <= _steady_run_g() <= 0.7  # 0.645 g: the bound the stops are held to



@pytest.mark.slow
@pytest.mark.parametrize("name, froude", [
    ("dog", 0.15), ("dog", 1.0), ("cat", 1.0), ("horse", 1.0)])
def test_a_stop_stands_on_four_planted_paws_within_a_second(tmp_path, name, froude):
    """At every stop time of `stop_times` (across a stride: where each leg is in its stride
    when the stop comes decides how long it takes)."""
    spec, path = _body(tmp_path, name)
    v = float(speed_at(froude, spec.hip_height))
    for at in stop_times():
        _, bvh = _run(tmp_path, stop_scene(path, v, at))
        r = stop_report(bvh, at)
        # the root's velocity changes by no more in one frame than a steady run's (in g)
        assert r.brake_g <= _steady_run_g(), (at, r)
        assert r.steady_g < 1e-3, (at, r)  # the engine's steady run glides
        assert r.stand_s <= 1.0, (at, r)


@pytest.mark.slow
@pytest.mark.parametrize("name, froude, eight", [("dog", 1.0, False), ("dog", 0.15, True),
                                                 ("horse", 1.0, False), ("horse", 0.15, True),
                                                 ("cat", 1.0, False)])
def test_a_curve_follows_its_heading(tmp_path, name, froude, eight):
    spec, path = _body(tmp_path, name)
    v = float(speed_at(froude, spec.hip_height))
    text, turns, omega = curve_scene(path, v, 3 * spec.trunk_length, eight)
    _, bvh = _run(tmp_path, text)
    err, m = curve_report(bvh, turns, omega)
    assert err <= 5.0, err
    assert m["slide"] <= 0.01, m  # the 1% (at most 0.02% today: docs/engine.md)
