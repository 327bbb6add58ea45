"""The compiled speed control (engine/kernel_c/drive.c) against its numpy reference
(engine/drive_step.py): at every step of driven crowds, both twins run `Drive.before` and
`Drive.after` from the same state and leave the same state, posture outputs and gait changes
(decisions exactly, values within 1e-12; tests/drive_twins.py), through gait changes the model
asks for, loops that give way to another of their role, turns, stops, starts, named gaits and
motions played at their own timing, on the benchmark's crowd and on tests/unit/engine/
test_drive.py's scenes; and on hand-made states that reach the rare branches."""

from __future__ import annotations

import math

import numpy as np
import pytest
from drive_twins import Twin, driven_crowd, run
from engine_twins import needs_kernel

from mkmquad_cli.engine import elementary, kernel

pytestmark = needs_kernel


@pytest.mark.parametrize("terrain, count", [("heightmap", 1), ("flat", 7), ("heightmap", 31),
                                            ("slope", 30)])
def test_the_compiled_drive_is_numpys(monkeypatch, terrain, count):
    twin = Twin(monkeypatch)
    crowd, drive, commands = driven_crowd(count, terrain, seed=count)
    run(crowd, commands, 3.0)
    assert twin.calls >= 2 * 180
    e = twin.events
    if count < 30:
        assert e["gait change asked"] and e["incoming layer"] and e["hand-over"], e
        return
    missed = [k for k in ("turning", "gait change asked", "within a role", "role up",
                          "role down", "same loop, new role", "settles", "stands",
                          "waits at the slowest walk", "incoming layer", "landing", "lands",
                          "lets go", "held gait", "hand-over", "blending", "still",
                          "tips turned", "lift takes its shift", "planes turned")
              if not e[k]]
    assert not missed, e


def _cmd(at, who, action, **kw) -> str:
    fields = "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in kw.items())
    return f"[[command]]\nat_s = {at}\ncharacter = \"{who}\"\naction = \"{action}\"\n{fields}"


def _scenes(tmp_path) -> list:
    """tests/unit/engine/test_drive.py's scenes (a dog sped up through its gaits and stopped,
    a turn, a start from a stand; the model's own cycles) and a herd on a height map with the
    sample loops (played, then driven; turns both ways and a whole circle, stops and starts,
    a named gait)."""
    from testdata import SAMPLES

    from mkmquad_cli.engine.scenario import read_scenario

    def char(name, body, x=0.0, heading=0.0):
        return (f"[[character]]\nname = \"{name}\"\nmorphology = "
                f"\"{SAMPLES / 'bodies' / (body + '.toml')}\"\nposition = [{x}, 0.0, {x}]\n"
                f"heading_deg = {heading}\n")

    loops = SAMPLES / "scenarios"
    herd = (f"[terrain]\nkind = \"heightmap\"\nheightmap = \"{loops / 'meadow.npy'}\"\n"
            f"cell = 0.5\n[motions]\nwalk = \"{loops / 'walk_loop.s4d'}\"\n"
            f"trot = \"{loops / 'trot_loop.s4d'}\"\n"
            f"gallop = \"{loops / 'rotary_gallop_loop.s4d'}\"\n"
            + char("dog", "dog") + char("horse", "horse", 4.0, 30.0) + char("bear", "bear", 9.0)
            + _cmd(0.0, "dog", "start", speed=1.0)
            + _cmd(1.0, "dog", "turn", heading_deg=90.0, turn_rate_deg_s=45.0)
            + _cmd(2.0, "dog", "speed", speed=3.0)
            + _cmd(3.0, "dog", "turn", heading_deg=-45.0, turn_rate_deg_s=120.0)
            + _cmd(4.5, "dog", "stop") + _cmd(6.0, "dog", "start", speed=1.5)
            + _cmd(7.0, "dog", "gait", motion="trot")
            + _cmd(0.0, "horse", "start", motion="walk") + _cmd(2.0, "horse", "speed", speed=4.0)
            + _cmd(4.0, "horse", "turn", heading_deg=200.0, turn_rate_deg_s=60.0)
            + _cmd(5.0, "horse", "stop") + _cmd(7.0, "horse", "start", speed=2.0)
            + _cmd(0.5, "bear", "start") + _cmd(1.0, "bear", "speed", speed=2.0)
            + _cmd(2.0, "bear", "turn", heading_deg=340.0, turn_rate_deg_s=90.0)
            + _cmd(4.0, "bear", "stop") + _cmd(6.0, "bear", "speed", speed=3.5))
    dog = char("a", "dog")
    texts = [("ramp", 10.0, dog + _cmd(0.2, "a", "speed", speed=2.2)
              + _cmd(4.0, "a", "speed", speed=4.2) + _cmd(7.0, "a", "stop")),
             ("turn", 6.0, dog + _cmd(0.0, "a", "start", speed=1.0)
              + _cmd(2.0, "a", "turn", heading_deg=90.0, turn_rate_deg_s=45.0)),
             ("start", 2.0, dog + _cmd(1.0, "a", "start")),
             ("herd", 8.0, herd)]
    out = []
    for name, seconds, body in texts:
        p = tmp_path / f"{name}.toml"
        p.write_text(f"[scene]\nduration_s = {seconds}\nfps = 60\n{body}")
        out.append(read_scenario(p))
    return out


@pytest.mark.slow
def test_the_driven_scenes_step_alike(monkeypatch, tmp_path):
    """Every step of test_drive.py's scenes and of a herd on a height map: the twins agree."""
    from mkmquad_cli.pipelines.animate import animate

    twin = Twin(monkeypatch)
    for sc in _scenes(tmp_path):
        an = animate(sc)
        assert np.isfinite(an.root).all()
    e = twin.events
    missed = [k for k in ("turning", "gait change asked", "within a role", "role up",
                          "role down", "settles", "stands", "incoming layer", "landing",
                          "lands", "lets go", "held gait", "hand-over", "blending", "still",
                          "tips turned", "lift takes its shift", "planes turned") if not e[k]]
    assert not missed, e


def test_hand_made_states_reach_the_rare_branches(monkeypatch):
    """A loop whose leg never lifts (and one never down), a turn of 5e-13 rad (none) and one
    shorter than a step, each way the model's role and loop choice can go (a role with no
    loop, a role the same loop plays, a fallback outside its first loop's speeds and back, the
    hysteresis down), a tip at the girdle and a tip the sweep leaves where it is: the twins
    agree."""
    from drive_twins import loops

    bank = loops()
    s0, n0 = int(bank.start[2]), int(bank.length[2])
    bank.support[0, s0:s0 + n0] = True  # the gallop's LF never lifts,
    bank.support[1, s0:s0 + n0] = False  # its RF is never down
    twin = Twin(monkeypatch)
    c = 12
    crowd, drive, _ = driven_crowd(c, "flat", seed=5, bank=bank)
    assert not drive.timing.warpable[:2, s0].any() and drive.timing.warpable[2:, s0].all()
    # the model's choices, one per character, from the role its motion plays and its Froude
    # number: 0 gallop -> trot, 1 gallop -> walk (two changes down at once), 2 walk -> trot,
    # 3 a gallop's speed and no gallop loop, 4 trot -> walk, 5 out of its trot loop's cover (a
    # graviportal's amble band), 6 gallop -> trot, 7 the walk's loop plays its trot, 8 stays,
    # 9 back into its first trot, 10 out of it, 11 stays
    crowd.motion[:] = [2, 2, 0, 1, 1, 1, 2, 0, 1, 3, 1, 0]
    fr = np.array([0.6, 0.25, 0.6, 2.9, 0.25, 0.9, 1.5, 0.6, 2.0, 1.3, 1.77, 0.45])
    drive.choices[...] = -1
    drive.choices[:, 0] = np.array([[0], [1], [2]])
    drive.choices[2, 0, 3] = -1
    drive.choices[1, 0, 7] = 0
    drive.choices[1, 1, [5, 9, 10]] = 3
    drive.scene_first[...] = False
    drive.scene_first[1, [5, 9, 10]] = True
    drive.cover[0], drive.cover[1] = 0.0, np.inf
    drive.cover[:, 1, 0, [5, 9, 10]] = np.array([[1.1], [1.6]])
    drive.cover[:, 1, 1, [5, 9, 10]] = np.array([[0.5], [3.0]])
    drive.cruise(slice(None), np.sqrt(fr * drive._froude_den) / drive.metres)
    drive.target_yaw[0] = drive.yaw[0] + 5e-13  # no turn
    drive.target_yaw[1] = drive.yaw[1] + 1e-3  # a turn shorter than a step
    drive.target_yaw[2] = drive.yaw[2] - 3.0
    crowd.t = -1 / 60  # (the first step's dt)
    after = type(drive).after

    def crafted(d, t, dt, velocity, legs, stance):  # the posture's legs made by hand
        s, direction = legs["leg_scalars"], legs["leg_direction"]
        s[2, 0, 4] = 0.0  # a tip at the girdle
        m = d.crowd.motion[6]
        centre, floor = d.timing.centre[2, m], d.timing.floor[2, m]
        direction[:, 2, 6] = (centre, floor, 0.0)
        direction[:, 2, 6] /= np.linalg.norm(direction[:, 2, 6])
        s[2, 2, 6] = math.hypot(centre, floor)  # at its stance's centre and floor
        after(d, t, dt, velocity, legs, stance)

    monkeypatch.setattr(type(drive), "after", crafted)
    crowd.step(0.0)
    assert list(drive.next_role) == [1, 0, 1, 1, 0, 1, 1, 1, 1, 1, 1, 0], drive.next_role
    assert drive.role[7] == 1  # (at once: no change of loop)
    asked = {int(tr["character"]): tr["to"] for tr in drive.transitions}
    names = bank.names
    assert asked == {0: names[1], 1: names[0], 2: names[1], 4: names[0], 5: names[3],
                     6: names[1], 9: names[1], 10: names[3]}, asked
    assert twin.events["turning"] == 2
    for f in range(1, 40):
        crowd.step(f / 60)
    assert twin.calls >= 2 * 40


def test_a_driven_step_allocates_no_arrays():
    """Either twin works in the crowd's reused arrays: a driven step (no gait change in it)
    allocates ~1-2 kB of Python's small objects whatever the crowd (one array of 5,000
    characters is 40 kB)."""
    import tracemalloc

    from drive_twins import driven_crowd

    for compiled in (True, False):
        peaks = []
        for n in (500, 5000):
            crowd, drive, _ = driven_crowd(n, "heightmap", seed=1)
            if not compiled:
                crowd.kernel = None
            for f in range(5):
                crowd.step(f / 60)
            tracemalloc.start()
            try:
                before, _ = tracemalloc.get_traced_memory()
                tracemalloc.reset_peak()
                for f in range(5, 8):
                    drive.before(f / 60, 1 / 60)
                    args = crowd._posture(f / 60, 1 / 60)
                    drive.after(f / 60, 1 / 60, args[0], args[3], args[4])
                _, peak = tracemalloc.get_traced_memory()
            finally:
                tracemalloc.stop()
            peaks.append(peak - before)
        assert peaks[1] < 8_000 and peaks[1] - peaks[0] < 1_000, (compiled, peaks)


@pytest.mark.parametrize("count", [31, 300])
def test_the_after_fused_into_the_posture_is_its_own_pass(count):
    """The compiled `Drive.after` run in the compiled posture's pass (`Drive.fused_after`:
    tile by tile, and the characters past the last tile) gives the bits of its own pass after
    the posture's, at every step of the driven crowd's 3 s of commands."""
    crowds = []
    for fused in (True, False):
        crowd, drive, commands = driven_crowd(count, "heightmap", seed=count)
        drive.FUSED = fused
        crowds.append((crowd, drive, commands, [0]))
    for f in range(181):
        t = f / 60
        poses = []
        for crowd, _, commands, k in crowds:
            while k[0] < len(commands) and commands[k[0]][0] <= t:
                commands[k[0]][1](t)
                k[0] += 1
            pose = crowd.step(t)
            poses.append([a.copy() for a in (pose.root, pose.wrist, pose.extremity,
                                             pose.elbow, crowd.phase, crowd.lead)])
        for a, b in zip(*poses, strict=True):
            assert np.array_equal(a, b), f
    (_, a, *_), (_, b, *_) = crowds
    for name in ("_fc", "_flags", "_ic", "_fl", "mode", "_layers", "_was_down"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_a_wrong_call_is_a_python_error():
    crowd, drive, _ = driven_crowd(3, "flat")
    crowd.step(0.0)
    k = kernel.load()
    glue = drive._compiled or drive._compile()
    arrays = glue.before_arrays(drive)
    binding = k.binding()
    assert k.drive_before(arrays, 0.0, 1 / 60, 0, binding) == 0
    c = 3
    for i, bad in ((3, np.zeros((17, c))), (5, np.zeros((8, c))), (6, np.zeros((12, c))),
                   (10, np.zeros((3, 3, c))[:, ::-1]), (1, np.zeros((2, 24))), (12, "x"),
                   (0, np.zeros(11)), (0, np.array([3.5, *glue.setup[1:]])),
                   (0, np.array([-1.0, *glue.setup[1:]])), (0, np.array([*glue.setup[:-1], 0.0])),
                   (22, np.zeros((len(glue.classes), 15)))):
        wrong = arrays[:i] + (bad,) + arrays[i + 1:]
        for b in (None, binding):  # (a bound array replaced by a wrong one too)
            with pytest.raises((ValueError, TypeError)):
                k.drive_before(wrong, 0.0, 1 / 60, 0, b)
    with pytest.raises(ValueError, match="arrays"):
        k.drive_before(arrays[:-1], 0.0, 1 / 60, 0)
    with pytest.raises(ValueError, match="part"):
        k.drive_before(arrays, 0.0, 1 / 60, 3)
    velocity, _, _, legs, stance = crowd._posture(0.0, 0.0)
    after = glue.after_arrays(drive, velocity, legs, stance)
    k.drive_after(after, 0.0, 1 / 60)
    with pytest.raises(ValueError, match="drive_after: array 25"):
        k.drive_after(after[:-1] + (np.zeros((4, c)),), 0.0, 1 / 60)
    with pytest.raises(ValueError, match="drive_after: array 19"):
        k.drive_after(after[:19] + (np.zeros((3, 4, c + 1)),) + after[20:], 0.0, 1 / 60)
    k.drive_before(arrays, 0.0, 1 / 60, 0, binding)  # (the binding still serves)
    pk = crowd._posture_kernel  # the posture with a drive whose arrays are not its crowd's
    posture = (pk.frames, pk.motions, crowd.motion, crowd.phase, crowd.rate,
               crowd.next_motion, crowd.next_phase, crowd.blend_from, crowd.blend_to,
               crowd.extra_motion, crowd.extra_phase, crowd.lengths, crowd.upper, crowd.distal,
               pk.weights, pk.out, pk.stance, crowd.next_rate, crowd.lead, crowd.next_lead,
               crowd.stance_table)
    for bad in (after[:-1], "x", after[:19] + (np.zeros((3, 4, c + 1)),) + after[20:]):
        with pytest.raises((ValueError, TypeError)):
            k.posture(posture, 0.0, 1 / 60, *pk.sizes, pk.binding, bad, None)


def test_the_logarithm_and_exponential():
    """engine.elementary's log and exp: the C twin's bits, and within 4 and 2 ulp of the C
    library's (4.4e-16 absolute near log 1 = 0) over what the drive reads (Froude numbers
    0.02-50, their 0.3 powers) and far beyond."""
    rng = np.random.default_rng(4)
    x = np.exp(rng.uniform(-40, 40, 20000))
    x = np.concatenate([x, np.exp(rng.uniform(math.log(0.02), math.log(50), 20000)),
                        [0.02, 0.5, 1.0, 2.0, np.nextafter(1.0, 0.0), np.nextafter(1.0, 2.0),
                         1e-300, 1e300]])
    y = np.concatenate([rng.uniform(-700, 700, 20000), 0.3 * np.log(x[20000:]), [0.0, -0.0]])
    k = kernel.load()
    for f, values, ulps, lib in ((elementary.log, x, 4, math.log), (elementary.exp, y, 2,
                                                                    math.exp)):
        got = f(values)
        c = np.empty_like(values)
        k.elementary((values, c), 0 if f is elementary.log else 1)
        assert np.array_equal(got, c)
        want = np.array([lib(v) for v in values])
        err = np.abs(got - want)
        assert np.all(err <= ulps * np.spacing(np.abs(want)) + 4.5e-16 * (f is elementary.log))
    assert elementary.log(np.array([1.0]))[0] == 0.0 and elementary.exp(np.array([0.0]))[0] == 1
