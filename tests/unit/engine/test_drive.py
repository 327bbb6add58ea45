"""Characters driven by speed and heading (engine/drive.py): the loops' stride timing read from
their supports, the stance warp, and a driven dog's speeds, gait changes, turns and stops
measured on the runtime's own pose (the written files are measured in
tests/integration/test_drive.py)."""

from __future__ import annotations

import numpy as np
import pytest
from testdata import SAMPLES

from mkmquad_cli.engine.contacts import FootContacts
from mkmquad_cli.engine.drive import HELD, LoopTiming, _past_stance, _strides
from mkmquad_cli.engine.scenario import read_scenario
from mkmquad_cli.gait.locomotion import froude
from mkmquad_cli.pipelines.animate import animate


def test_each_frame_knows_its_stride():
    # a leg down on frames 2-4 and 7-8 of a cycle of 10
    sup = np.zeros(10, bool)
    sup[[2, 3, 4, 7, 8]] = True
    td, lo = _strides(sup)
    assert list(td) == [-3, -3, 2, 2, 2, 2, 2, 7, 7, 7]
    assert list(lo) == [-1, -1, 5, 5, 5, 5, 5, 9, 9, 9]
    assert _strides(np.ones(4, bool)) == (None, None)


def test_the_sample_loops_timing():
    from mkmquad_cli.engine.runtime import MotionBank
    from mkmquad_cli.io.s4d import read_s4d

    scenes = SAMPLES / "scenarios"
    bank = MotionBank.of({g: read_s4d(scenes / f"{g}_loop.s4d")
                          for g in ("walk", "trot", "rotary_gallop")})
    t = LoopTiming.of(bank)
    frame = np.arange(bank.support.shape[1])
    local = frame - np.repeat(bank.start, bank.length)
    ok = t.warpable
    assert ok.all()
    assert np.all(t.td <= local) and np.all(local < t.ntd) and np.all(t.td <= t.lo)
    assert np.all(t.lo <= t.ntd)
    # synth's duty factors, as detected when the loops were encoded (a frame more per stance
    # at 60 fps: the gallop's 0.30 reads 0.34)
    np.testing.assert_allclose(t.duty.mean(axis=0), [0.70, 0.42, 0.30], atol=0.045)
    assert np.all(t.sweep > 0.2) and np.all(t.strides >= 1)


def _scene(tmp_path, commands: str, body="dog", seconds=8.0) -> object:
    p = tmp_path / "s.toml"
    p.write_text(f"""[scene]
duration_s = {seconds}
fps = 60
[[character]]
name = "a"
morphology = "{SAMPLES / 'bodies' / f'{body}.toml'}"
{commands}""")
    return read_scenario(p)


def _cmd(at, action, **kw) -> str:
    fields = "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in kw.items())
    return f"[[command]]\nat_s = {at}\ncharacter = \"a\"\naction = \"{action}\"\n{fields}"


def _speed(an) -> np.ndarray:
    root = an.root[:, :, 0]
    return np.linalg.norm(np.diff(root[:, [0, 2]], axis=0), axis=1) * an.scenario.fps


def test_a_driven_dog_reaches_its_speed_changes_gait_where_the_model_says_and_stops(tmp_path):
    sc = _scene(tmp_path, _cmd(0.2, "speed", speed=2.2) + _cmd(4.0, "speed", speed=4.2)
                + _cmd(7.0, "stop"), seconds=10.0)
    an = animate(sc)
    v = _speed(an)
    assert v[int(3.5 * 60)] == pytest.approx(2.2, rel=0.02)
    assert v[int(6.5 * 60)] == pytest.approx(4.2, rel=0.02)
    # bounded acceleration: 0.25 g speeding up, 0.5 g for a stop (plus the loops' surges)
    assert np.max(np.abs(np.diff(v))) * 60 < 0.5 * 9.81 * 1.5
    hip = an.bodies[0]["hip_height_m"]
    changes = [(tr["from_gait"], tr["to_gait"], float(froude(tr["speed"], hip)))
               for tr in an.transitions if tr["from_gait"] != tr["to_gait"]]  # (not a loop's)
    ups = [c for c in changes if c[:2] in (("walk", "trot"), ("trot", "rotary_gallop"))]
    assert [c[:2] for c in ups] == [("walk", "trot"), ("trot", "rotary_gallop")]
    assert ups[0][2] == pytest.approx(0.5, abs=0.03) and ups[1][2] == pytest.approx(2.5, abs=0.1)
    downs = [c for c in changes if c not in ups]
    # the stop slows through its trot and halts from it, as a horse halts from a trot (a walk
    # first kept it waiting at the slowest walk for the change: 1.4 s to stand from Fr 1)
    assert [c[:2] for c in downs] == [("rotary_gallop", "trot")]
    assert downs[0][2] < 1.85  # the way down comes lower
    # it stood on four planted feet before it was started and stands on them at the end,
    # within two seconds of the stop from 4.2 m/s
    assert an.stance[:12, :, 0].all()
    still = np.flatnonzero(an.stance[:, :, 0].all(axis=1) & (np.r_[v, 0] < 1e-6))
    assert still[-1] == an.frames - 1 and (still[still > 7 * 60][0] / 60 - 7.0) < 2.0
    tips = an.joints["extremity"][:, 1, :, 0]
    assert np.all(tips[-30:] < 1e-9)  # no paw in the air


def test_a_turn_follows_its_heading_at_its_rate(tmp_path):
    sc = _scene(tmp_path, _cmd(0.0, "start", speed=1.0)
                + _cmd(2.0, "turn", heading_deg=90.0, turn_rate_deg_s=45.0), seconds=6.0)
    an = animate(sc)
    root = an.root[:, :, 0]
    travel = np.diff(root[:, [0, 2]], axis=0)
    heading = np.degrees(np.arctan2(-travel[:, 1], travel[:, 0]))  # about up: +x -> -z is +90
    # over whole strides, the travel's direction follows the commanded heading
    mean = lambda a, b: np.degrees(np.arctan2(*np.mean([np.sin(np.radians(heading[a:b])),  # noqa
                                                        np.cos(np.radians(heading[a:b]))], 1)))
    assert mean(60, 110) == pytest.approx(0.0, abs=5)
    assert mean(5 * 60 - 50, 5 * 60) == pytest.approx(90.0, abs=5)
    body = an.body[:, :, 0, 0]  # the body frame's forward axis turns alike
    assert np.degrees(np.arctan2(-body[-1, 2], body[-1, 0])) == pytest.approx(90.0, abs=8)


def test_standing_legs_are_held_until_started(tmp_path):
    sc = _scene(tmp_path, _cmd(1.0, "start"), seconds=2.0)
    an = animate(sc)
    assert an.stance[:60, :, 0].all()
    tips = an.joints["extremity"][:60, :, :, 0]
    assert np.ptp(tips, axis=0).max() < 1e-9  # nothing moves before the start
    assert np.all(an.stance[60:, :, 0].sum(axis=1) >= 1)
    assert HELD == 1


def test_it_sets_off_on_two_feet_or_more(tmp_path):
    """Accelerating, a foot the motion puts down while the contacts' following swing still
    fades its lift-off gap lands there (issue 29's early touch and resumed landings): it was
    held 1.2 cm up for 5 frames, the dog on one foot for two frames as it set off."""
    an = animate(_scene(tmp_path, _cmd(1.0, "start"), seconds=2.0))
    assert np.all(an.stance[60:, :, 0].sum(axis=1) >= 2)


def test_the_same_point_of_the_stride():
    """A change to another loop of the same gait enters it at the same share of the stride
    (from the reference limb's touchdown to its next), in its first stride."""
    from mkmquad_cli.engine.changes import _same_phase
    from mkmquad_cli.engine.runtime import MotionBank
    from mkmquad_cli.io.s4d import read_s4d

    scenes = SAMPLES / "scenarios"
    bank = MotionBank.of({"a": read_s4d(scenes / "trot_loop.s4d"),
                          "b": read_s4d(scenes / "trot_loop.s4d")})
    sup = bank.support[2, :bank.length[0]]
    downs = list(np.flatnonzero(sup & ~np.roll(sup, 1))) + [int(bank.length[0])]

    def share(frame):
        k = max(i for i, d in enumerate(downs) if d <= frame)
        return (frame - downs[k]) / (downs[k + 1] - downs[k])

    for frame in range(0, int(bank.length[0]), 5):
        entry = _same_phase(bank, 0, 1, frame)
        assert entry < downs[1]  # its first stride
        assert share(entry) == pytest.approx(share(frame), abs=1.0 / downs[1])


def test_a_standing_character_keeps_its_heading_until_it_moves(tmp_path):
    """A turn to a character standing (never started, or stopped) takes effect as it sets off:
    turned where it stood, its planted legs crossed under it and two or three feet hung 0.07-0.27
    leg lengths up (a new user's scenes)."""
    sc = _scene(tmp_path, _cmd(0.5, "turn", heading_deg=90.0)
                + _cmd(3.0, "start", speed=1.0), seconds=6.0)
    an = animate(sc)
    body = an.body[:, :, 0, 0]  # the body frame's forward axis
    facing = np.degrees(np.arctan2(-body[:, 2], body[:, 0]))
    assert np.abs(facing[:int(3.0 * 60)]).max() < 1e-9  # standing: no turn
    assert facing[-1] == pytest.approx(90.0, abs=8)  # moving: turned
    tips = an.joints["extremity"][:int(3.0 * 60), 1, :, 0]
    assert np.all(tips < 1e-9)  # four feet down while it stands


def test_a_speed_beyond_the_bodys_top_is_played_at_the_top_with_a_warning(tmp_path):
    sc = _scene(tmp_path, _cmd(0.0, "speed", speed=20.0), body="cat", seconds=8.0)
    an = animate(sc)
    from mkmquad_cli.gait.locomotion import body_class, speed_at

    top = float(speed_at(body_class("mammal").max_froude, an.bodies[0]["hip_height_m"]))
    v = _speed(an)
    assert v[-60:].max() == pytest.approx(top, rel=0.03)  # (it ran at 12.8 m/s before)
    assert any("speed 20 is beyond its top speed" in w for w in an.warnings), an.warnings


@pytest.mark.parametrize("size", [0.03, 0.12])
def test_a_mouse_sized_body_stands_on_its_feet_as_long_as_a_cat_does(tmp_path, size):
    """The contacts' times are the body's own (√ of its leg below a cat's): with a cat's 0.15 s
    minimum swing, a 3 cm mouse (whose walk swings in 0.07 s) had its feet down 15% of the
    time instead of ~60%, its planted feet 2.4% of a leg up, its trot read a gallop."""
    from bvh_measure import feet

    from mkmquad_cli.gait.body import morph, write_body
    from mkmquad_cli.pipelines.animate_output import write_outputs

    body = tmp_path / "mouse.toml"
    write_body(morph(size), body)
    p = tmp_path / "s.toml"
    p.write_text(f"""[scene]
duration_s = 3.0
fps = 120
[[character]]
name = "a"
morphology = "{body}"
{_cmd(0.0, "start")}""")
    bvh = tmp_path / "a.bvh"
    write_outputs(animate(read_scenario(p)), bvh)
    tips, legs, _ = feet(bvh)
    down = tips[..., 1] <= 0.001 * legs  # (F, 4): on the ground
    assert np.all(down.mean(axis=0) >= 0.5), down.mean(axis=0)  # a walk's duty factor


def test_a_leg_held_at_its_lift_off_is_held_on_its_stances_last_frame():
    # the nearest frame's support: 48.54 samples frame 49, the swing's first (lift-off 49)
    at, lo = np.array([48.54, 48.2, 47.0, 60.0]), np.array([49.0, 49.0, 49.0, 49.0])
    held = np.array([True, True, True, False])
    np.testing.assert_allclose(_past_stance(at, lo, held), [0.54, 0.2, 0.0, 0.0])


def test_a_settle_puts_back_down_a_foot_only_just_lifted():
    feet = FootContacts(2, np.ones((4, 2)))
    feet.planted[:] = True
    feet.planted[1, 1] = feet.planted[2, 1] = feet.planted[3, 1] = False
    feet.prev[:, :, 1] = [[0.3, 0.4, 0.5, 0.6], [0.0, 0.025, 0.2, 0.01], [1.0, 1.0, 1.0, 1.0]]
    feet.prev_h[:, 1] = [0.0, 0.005, 0.2, 0.01]  # over a terrain 0.02 below the second
    feet.put_down(np.array([True, True, True, False]), 1)
    # the foot 5 mm up is planted where it is, on the terrain; 0.2 up (in a swing) is not,
    # nor one whose leg the settle does not hold; the other character is untouched
    assert feet.planted[:, 1].tolist() == [True, True, False, False]
    np.testing.assert_allclose(feet.footprint[:, 1, 1], [0.4, 0.02, 1.0])
    assert feet.planted[:, 0].all() and feet.down_s[1, 1] == feet.min_stance[1, 1]


def test_a_settle_retimes_the_swings_of_its_landing_legs():
    feet = FootContacts(1, np.ones((4, 1)))
    feet.planted[:] = [[True], [False], [False], [False]]
    feet.landing[3, 0] = True  # (a planned landing keeps its own time)
    feet.progress[:, 0] = [1.0, 0.5, 0.2, 0.3]
    feet.rate[:, 0] = 0.7
    feet.retime(np.array([True, True, True, True]), 0, np.array([0.3, 0.2, 0.01, 0.5]))
    # half a swing left in 0.2 s: 2.5 a second; 0.8 in 0.01 s is held to LAND_MIN_S (0.1 s)
    np.testing.assert_allclose(feet.rate[:, 0], [0.7, 2.5, 8.0, 0.7])
