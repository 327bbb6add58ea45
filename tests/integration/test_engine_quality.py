"""Every sample scenario, judged from the written BVH as an animator would (issue 19): a reader
and forward kinematics of the tests' own (`own_fk`, `bvh_measure`), the terrain, and a foot "down" when
within the contact height of the ground. No foot slides more than 1% of its leg while down, in
or out of transitions; no pop (no foot's velocity changes between two frames by more than twice
the most any of the scene's motions changes it when played alone); no foot under the terrain;
and `--metrics` reports the same figures. Every point of the trunk (root, spine, head, tail and
the girdles) changes its velocity between two frames by no more than twice the most any
joint of the scene's motions does when each is played alone by the dog, and every joint, the
legs' included, by no more than twice the most any joint shows when the scene's motions are
each played alone, on flat ground, by that same body; no rotation flips, reversed joints or
frozen frames, and `--metrics`' pose figures are the BVH's (docs/engine.md)."""

from __future__ import annotations

import json
import re
import tomllib

import numpy as np
import pytest
from bvh_measure import feet, measure, moving_frames, pose_measure
from own_fk import forward, read
from testdata import SAMPLES
from typer.testing import CliRunner

from mkmquad_cli.cli.app import app
from mkmquad_cli.engine.scenario import read_scenario
from mkmquad_cli.engine.terrain import terrain_from

SCENES = SAMPLES / "scenarios"
BODIES = SAMPLES / "bodies"
runner = CliRunner()
SCENARIOS = sorted(p.name for p in SCENES.glob("*.toml"))


def _run(scene, out):
    res = runner.invoke(app, ["animate", str(scene), "-o", str(out), "--metrics",
                              str(out.with_suffix(".json"))])
    assert res.exit_code == 0, res.output
    return json.loads(out.with_suffix(".json").read_text())


def _outputs(report):
    from pathlib import Path

    return [Path(p) for p in report["outputs"]]


@pytest.fixture(scope="module")
def steady_pop(tmp_path_factory):
    """Per motion file and body (a scenario's character; the dog by default), the largest foot
    velocity change and the largest change of any joint's velocity of the motion played alone
    on flat ground by that body for 3 s (measured from its BVH as below)."""
    cache = {}

    def of(motion_file, char=None):
        body = _body(char)
        if (motion_file, body) not in cache:
            d = tmp_path_factory.mktemp("steady")
            scene = d / "s.toml"
            scene.write_text(f"""[scene]
duration_s = 3.0
[motions]
m = "{motion_file}"
[[character]]
name = "alone"
{body}
[[command]]
at_s = 0.0
character = "alone"
action = "start"
motion = "m"
""")
            rep = _run(scene, d / "s.bvh")
            tips, legs, dt = feet(_outputs(rep)[0])
            pop = measure(tips, legs, dt, lambda x, z: np.zeros_like(x))["pop"]
            _, acc = _joint_jumps(_outputs(rep)[0], legs)
            cache[motion_file, body] = pop, float(acc.max())
        return cache[motion_file, body]

    return of


def _body(char) -> str:
    """A scene's lines for the body of ``char`` (a scenario's character; None: the dog)."""
    if char is None:
        return f'morphology = "{(BODIES / "dog.toml").resolve()}"'
    body = (f'skeleton = "{char.skeleton.resolve()}"' if char.skeleton is not None
            else f'morphology = "{char.morphology.resolve()}"')
    return body + (f'\npattern = "{char.pattern}"' if char.pattern else "")


def _joint_jumps(path, legs):
    """The joint names and every joint's velocity change between frames (F − 2, J), in leg
    lengths per second, by the test's own FK."""
    nm, par, off, ch, vals, dt, _ = read(path)
    pos = forward(nm, par, off, ch, vals)
    return nm, np.linalg.norm(pos[2:] - 2 * pos[1:-1] + pos[:-2], axis=-1) / dt / legs.mean()


#: The trunk's points: all but the leg joints below the shoulders and hips.
TRUNK = re.compile(r"(?!(Left|Right)(?!Shoulder|Hip))")


#: Scenarios known to miss a bound, and why (strict: the test fails when they pass, so the
#: mark goes as soon as the cause does).
KNOWN = {"dog_ramp.toml": "driven by speed, the dog plays the synthetic sample walk at up to "
         "1.8 m/s: the loop's stance sweeps 0.46 leg lengths where the locomotion model asks "
         "0.85, the drive stretches its legs straight and their wrists swing at the walk -> "
         "trot change (11.6 leg lengths/s against 9.4 at 5.5 s; its elbows 14.0 before "
         "issue 29's contacts); the sample loops come from synth, "
         "which is being taught the model's strides (issue 27.3)"}


@pytest.mark.slow
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(
    strict=True, reason=KNOWN[n])) if n in KNOWN else n for n in SCENARIOS])
def test_no_skating_no_pop_measured_from_the_bvh(name, tmp_path, steady_pop):
    scene = SCENES / name
    sc = read_scenario(scene)
    ground = terrain_from(sc.terrain)
    report = _run(scene, tmp_path / "out.bvh")
    q = report["quality"]
    alone = [steady_pop(str(p)) for p in sc.motions.values()]
    limit = 2.0 * max(a[0] for a in alone)
    trunk_limit = 2.0 * max(a[1] for a in alone)
    for path, char in zip(_outputs(report), sc.characters, strict=True):
        tips, legs, dt = feet(path)
        t = np.arange(len(tips)) * dt
        whole = measure(tips, legs, dt, ground)
        mine = q["characters"][char.name]
        # --metrics reports what the BVH shows
        assert mine["slide_leglen"] == pytest.approx(whole["slide"], abs=1e-4)
        assert mine["pop_leglen_s"] == pytest.approx(whole["pop"], rel=1e-3, abs=1e-3)
        assert mine["penetration_leglen"] == pytest.approx(whole["penetration"], abs=1e-4)
        assert abs(mine["skating_frames"] - whole["skating_frames"]) <= 2
        # every joint's largest velocity change is reported as the BVH shows it; the trunk's
        # is bounded by what the motions played alone contain
        nm, acc = _joint_jumps(path, legs)
        assert report["joint_jump_max"][char.name]["leglen_s"] == pytest.approx(
            float(acc.max()), rel=1e-3, abs=1e-3)
        trunk = [j for j, n in enumerate(nm) if TRUNK.match(n)]
        assert {"Pelvis", "Head", "Tail", "LeftShoulder", "RightHip"} <= {nm[j] for j in trunk}
        assert not {"LeftElbow", "RightKnee"} & {nm[j] for j in trunk}
        assert acc[:, trunk].max() <= trunk_limit, (char.name, acc[:, trunk].max(), trunk_limit)
        # every joint's, legs included, by what the same body shows playing the motions alone
        # (a bear's own loops move its knees more than a dog's: the bound is per body)
        own = 2.0 * max(steady_pop(str(p), char)[1] for p in sc.motions.values())
        worst = np.unravel_index(acc.argmax(), acc.shape)
        assert acc.max() <= own, (char.name, nm[worst[1]], (worst[0] + 1) * dt, acc.max(), own)
        _pose_is_clean(report["pose"][char.name], path, scene, char.name, ground, dt)
        assert whole["slide"] <= 0.01, (char.name, whole)
        assert whole["pop"] <= limit, (char.name, whole, limit)
        assert whole["penetration"] <= 0.005, (char.name, whole)
        for tr in q["transitions"]:
            if tr["character"] != char.name:
                continue
            window = (t >= tr["from_s"] - 1e-9) & (t <= tr["to_s"] + 1e-9)
            w = measure(tips, legs, dt, ground, window)
            assert tr["slide_leglen"] == pytest.approx(w["slide"], abs=1e-4)
            assert tr["pop_leglen_s"] == pytest.approx(w["pop"], rel=1e-3, abs=1e-3)
            assert w["slide"] <= 0.01 and w["pop"] <= limit, (char.name, tr, w)


def _pose_is_clean(mine: dict, path, scene, name: str, ground, dt: float) -> None:
    """--metrics' pose figures are the BVH's (the tests' own reader): no rotation flip, no
    Euler jump, no reversed or through-the-body elbow or knee, no frozen frame; feet held
    above the ground only while the character waits for its first start (a standing body
    on the bumpy meadow: herd's bear and dog, 0.064 leg lengths up, not yet fixed)."""
    moving = moving_frames(scene, name, int(round(len(read(path)[4]))), 1.0 / dt)
    theirs = pose_measure(path, ground, moving)
    assert {k: mine[k] for k in theirs} == theirs, name
    assert not any(theirs[k] for k in ("rotation_flips", "euler_jumps", "reversed_frames",
                                       "through_body_frames", "frozen_frames")), (name, theirs)
    waiting = int(np.argmax(moving)) if moving.any() else len(moving)
    assert theirs["floating_frames"] <= 4 * waiting, (name, theirs, waiting)


def test_every_scenario_says_what_it_shows():
    for name in SCENARIOS:
        text = (SCENES / name).read_text()
        assert text.startswith("# "), name
        tomllib.loads(text)


def test_animate_list_names_every_scenario_and_what_it_shows():
    res = runner.invoke(app, ["animate", "--list", "--json"])
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)["scenarios"]
    assert sorted(r["scenario"].rsplit("/", 1)[-1] for r in rows) == SCENARIOS
    assert all(len(r["shows"]) > 20 for r in rows)
    assert "dog_ramp.toml" in SCENARIOS and "horse_slowdown.toml" in SCENARIOS
