"""The speed control's two twins on the same inputs, for tests/unit/engine/test_kernel_drive.py.

`Twin` runs `Drive.before` and `Drive.after` twice at every step of a driven crowd: by the
numpy reference (`engine.drive_step`) and by the compiled stage (kernel_c/drive.c), from the same
state (saved before the first, restored before the second), and compares what both leave:
every state array of the drive and of the crowd it writes, the posture's outputs `after`
changes, and the gait changes they asked for (decisions exactly, values within TOL). It counts
what the numpy side did, so that a test can check that every branch ran.

`driven_crowd` is benchmarks/bench_drive.py's DrivenRun scene (tests/engine_twins.py's bodies
and loops, each character at a speed in its loop's role band) with a schedule of commands:
speeds into the neighbouring bands, turns both ways, stops and starts, named gaits, motions
played at their own timing, and loops that give way to another of their role outside the
speeds they cover.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
from engine_twins import FILES, NAMES

from mkmquad_cli.engine.bank import _LEG_CHANNELS
from mkmquad_cli.engine.drive import HELD, LANDING, LOCKED, Drive
from mkmquad_cli.gait.locomotion import body_class, speed_at

#: Values may differ by this much, relative (or absolutely near 0): both twins do the same
#: + − × ÷ √ in the same order and call sin and cos, which numpy may run as code of its own on
#: some CPUs (on the CPUs measured, AVX2 and AVX-512, it does not and they are the same bits).
TOL = 1e-12
CROWD = ("heading", "position", "motion", "next_motion", "phase", "next_phase", "rate",
         "next_rate", "lead", "next_lead", "blend_from", "blend_to")
DRIVE = ("_fc", "_model", "_flags", "_ic", "_fl", "mode", "_layers", "_was_down")
LEGS = _LEG_CHANNELS + ("to_touchdown",)


def assert_close(got: np.ndarray, want: np.ndarray, what: str) -> None:
    assert got.dtype == want.dtype and got.shape == want.shape, what
    if want.dtype.kind == "f":
        np.testing.assert_allclose(got, want, rtol=TOL, atol=TOL, err_msg=what)
    else:
        np.testing.assert_array_equal(got, want, err_msg=what)


def assert_same_transitions(got: list, want: list, what: str) -> None:
    assert len(got) == len(want), what
    for a, b in zip(got, want, strict=True):
        assert a.keys() == b.keys(), what
        for k, v in b.items():
            if isinstance(v, float):
                assert abs(a[k] - v) <= TOL * max(1.0, abs(v)), (what, k)
            else:
                assert a[k] == v, (what, k)


class Twin:
    """`Drive.before` and `Drive.after` patched (with pytest's ``monkeypatch``) to run both
    twins and compare them; ``events`` counts what the numpy side did."""

    def __init__(self, monkeypatch):
        self.events: Counter = Counter()
        self.calls = 0
        before, after = Drive.before, Drive.after

        def twin_before(drive, t, dt):
            self._twice(drive, "before", lambda: before(drive, t, dt), ())

        def twin_after(drive, t, dt, velocity, legs, stance):
            self._twice(drive, "after", lambda: after(drive, t, dt, velocity, legs, stance),
                        (velocity, *(legs[k] for k in LEGS), stance))

        monkeypatch.setattr(Drive, "before", twin_before)
        monkeypatch.setattr(Drive, "after", twin_after)
        # the compiled `after` as a pass of its own (fused into the posture's, as it runs in a
        # crowd's step, it gives the same bits: test_kernel_drive.py's fused test)
        monkeypatch.setattr(Drive, "FUSED", False)

    def _twice(self, drive: Drive, stage: str, run, outputs: tuple) -> None:
        crowd = drive.crowd
        names = [f"drive.{k}" for k in DRIVE] + [f"crowd.{k}" for k in CROWD]
        names += [f"posture output {i}" for i in range(len(outputs))]
        arrays = [getattr(drive, k) for k in DRIVE] + [getattr(crowd, k) for k in CROWD]
        arrays += list(outputs)
        saved, n = [a.copy() for a in arrays], len(drive.transitions)
        kernel = crowd.kernel
        assert kernel is not None, "the compiled stages are not built"
        crowd.kernel = None
        try:
            run()
        finally:
            crowd.kernel = kernel
        numpy = [a.copy() for a in arrays]
        for k in ("lead", "next_lead", "rate", "next_rate", "phase", "position"):
            assert np.isfinite(getattr(crowd, k)).all(), f"{stage}: {k} is not finite"
        for i, a in enumerate(outputs[:-1]):
            assert np.isfinite(a).all(), f"{stage}: posture output {i} is not finite"
        asked = drive.transitions[n:]
        self._count(stage, drive, dict(zip(names, saved, strict=True)),
                    dict(zip(names, numpy, strict=True)), asked)
        for a, s in zip(arrays, saved, strict=True):
            np.copyto(a, s)
        del drive.transitions[n:]
        run()
        self.calls += 1
        for name, a, want in zip(names, arrays, numpy, strict=True):
            assert_close(a, want, f"{stage} #{self.calls}: {name} differs")
        assert_same_transitions(drive.transitions[n:], asked, f"{stage} #{self.calls}")

    def _count(self, stage: str, drive: Drive, was: dict, now: dict, asked: list) -> None:
        """What the numpy side did in this call (by the state it changed)."""
        e = self.events

        def row(block, name, state):
            from mkmquad_cli.engine.drive_step import STATE
            return state[f"drive.{block}"][STATE[block[1:]].index(name)]

        if stage == "before":
            e["turning"] += int(np.count_nonzero(row("_fc", "_omega", now)))
            e["gait change asked"] += len(asked)
            e["within a role"] += sum(tr["from_gait"] == tr["to_gait"] for tr in asked)
            role_was, role_now = row("_ic", "next_role", was), row("_ic", "next_role", now)
            changed = role_was != role_now
            e["role up"] += int(np.count_nonzero(changed & (role_now > role_was)))
            e["role down"] += int(np.count_nonzero(changed & (role_now < role_was)))
            asked_by = {int(tr["character"]) for tr in asked if tr["character"].isdigit()}
            e["same loop, new role"] += sum(1 for i in np.flatnonzero(changed)
                                            if int(i) not in asked_by)
            for flag, kind in (("settling", "settles"), ("standing", "stands")):
                e[kind] += int(np.count_nonzero(row("_flags", flag, now)
                                                & ~row("_flags", flag, was)))
            stopping = row("_flags", "stopping", now) & ~row("_flags", "settling", now)
            e["waits at the slowest walk"] += int(np.count_nonzero(
                stopping & (now["crowd.next_motion"] >= 0)))
            e["incoming layer"] += int(np.count_nonzero(now["crowd.next_motion"] >= 0))
            mode_was, mode_now = was["drive.mode"], now["drive.mode"]
            e["landing"] += int(np.count_nonzero(mode_now == LANDING))
            e["lands"] += int(np.count_nonzero((mode_was == LANDING) & (mode_now == HELD)))
            e["lets go"] += int(np.count_nonzero((mode_was != LOCKED) & (mode_now == LOCKED)))
            e["held gait"] += int(np.count_nonzero(row("_flags", "held_gait", now)
                                                   & row("_flags", "driven", now)))
        else:
            e["hand-over"] += int(np.count_nonzero(now["crowd.motion"]
                                                   != row("_ic", "_motion_before", now)))
            e["blending"] += int(np.count_nonzero(row("_fc", "_w", now) > 0))
            still = row("_flags", "settling", now) | row("_flags", "standing", now)
            e["still"] += int(np.count_nonzero(still & row("_flags", "driven", now)))
            layers = ("drive._layers",)
            last = now[layers[0]][5:6] != was[layers[0]][5:6]  # _shift_up_last
            e["tips turned"] += int(np.count_nonzero(last))
            up = now[layers[0]][4:5] != was[layers[0]][4:5]  # _shift_up
            e["lift takes its shift"] += int(np.count_nonzero(up))
            e["planes turned"] += int(np.count_nonzero(
                now["posture output 3"] != was["posture output 3"]))  # plane_leg


def loops():
    from testdata import SAMPLES

    from mkmquad_cli.engine.runtime import MotionBank
    from mkmquad_cli.io.s4d import read_s4d

    scenes = SAMPLES / "scenarios"
    motions = {n: read_s4d(scenes / f) for n, f in zip(NAMES, FILES, strict=True)}
    motions["trot2"] = motions["trot"]  # a second trot: the role's loop beyond the first's
    return MotionBank.of(motions)


def driven_crowd(count: int, terrain="heightmap", seed: int = 0, bank=None):
    """benchmarks/bench_drive.py's driven crowd (dog, horse and bear bodies, digitigrade,
    unguligrade and plantigrade feet, walk, trot and gallop loops, a quarter with a concurrent
    action) and a schedule of commands over 3 s: ``(crowd, drive, commands)``, commands a list
    of (time, function of the step's time) to call between steps. ``bank``: the loops (default
    `loops()`)."""
    from engine_twins import terrains
    from testdata import SAMPLES

    from mkmquad_cli.encode.morphology import read_morphology
    from mkmquad_cli.engine.runtime import Crowd
    from mkmquad_cli.pipelines.animate import motion_gait
    from mkmquad_cli.pipelines.repertoire import standing_hip_height

    rng = np.random.default_rng(seed)
    bank = loops() if bank is None else bank
    bodies = SAMPLES / "bodies"
    targets = [read_morphology(bodies / f"{b}.toml").target for b in ("dog", "horse", "bear")]
    patterns = ("digitigrade", "unguligrade", "plantigrade")
    ground = terrains()[terrain] if isinstance(terrain, str) else terrain
    crowd = Crowd.of(bank, [targets[i % 3] for i in range(count)], ground,
                     position=np.stack([rng.uniform(0, 20, count), np.zeros(count),
                                        rng.uniform(0, 20, count)]),
                     heading_deg=rng.uniform(-40, 40, count))
    crowd.pattern[:] = [(2, 3, 1)[i % 3] for i in range(count)]
    first = rng.integers(0, 3, count)
    crowd.motion[:], crowd.phase[:] = first, rng.uniform(0, 60, count)
    for i in range(0, count, 4):
        crowd.add_action(i, int((first[i] + 1) % 3), 0.0)
    pattern = [patterns[i % 3] for i in range(count)]
    kinds = ["ungulate" if p == "unguligrade" else "mammal" for p in pattern]
    kinds = [("graviportal" if i % 7 == 5 else k) for i, k in enumerate(kinds)]
    classes = [body_class(k) for k in kinds]
    hip = np.array([standing_hip_height(targets[i % 3], pattern[i]) for i in range(count)])
    choices = np.full((3, 2, count), -1)
    choices[:, 0] = np.array([[0], [1], [2]])
    choices[1, 1, 1::3] = 3  # their trot gives way to the second outside a narrow band
    if count > 4:
        choices[2, 0, 4] = -1  # no loop for a gallop
        choices[1, 0, 3] = 0  # the walk's loop serves the trot too
    scene_first = np.zeros((3, count), bool)
    scene_first[1, 1::3] = True
    gaits = [motion_gait(bank, i) for i in range(len(bank.length))]
    drive = Drive(crowd, hip, np.ones(count), classes, choices, gaits, scene_first)
    drive.cover[:, 1, 0, 1::3] = np.array([[0.9], [1.3]])
    drive.cover[:, 1, 1, 1::3] = np.array([[0.5], [3.0]])
    crowd.drive = drive
    return crowd, drive, _schedule(drive, first, hip, rng)


def _schedule(drive: Drive, first: np.ndarray, hip: np.ndarray, rng) -> list:
    """Per character: moving in its loop's band from the start (or standing, every fifth), a
    speed in a neighbouring band between 0.1 and 0.6 s, and then one of: a turn, a stop and a
    start, a named gait, a motion played and taken back, a speed down."""
    count = len(first)
    bands = np.array([[0.15, 0.35], [0.8, 1.6], [3.0, 5.0]])
    moving = np.arange(count) % 5 != 4
    drive.cruise(np.flatnonzero(moving), speed_at(rng.uniform(bands[first, 0],
                                                              bands[first, 1]), hip)[moving])
    nxt = np.where(first == 1, rng.choice([0, 2], count), 1)
    then = speed_at(rng.uniform(bands[nxt, 0], bands[nxt, 1]), hip)
    commands = []
    for i in range(count):
        commands.append((rng.uniform(0.1, 0.6), lambda t, i=i: drive.set_speed(i, then[i])))
        at = rng.uniform(0.8, 1.6)
        kind = i % 5
        if kind == 0:
            heading = float(rng.choice([-1, 1]) * rng.uniform(30, 200))
            rate = float(rng.uniform(45, 180))
            commands.append((at, lambda t, i=i, h=heading, r=rate: drive.turn(i, h, r)))
        elif kind == 1:
            commands.append((at, lambda t, i=i: drive.stop(i)))
            commands.append((at + 1.0, lambda t, i=i: drive.set_speed(i, then[i])))
        elif kind == 2:
            commands.append((at, lambda t, i=i: drive.named_gait(i, int((first[i] + 1) % 3), t)))
            commands.append((at + 0.8, lambda t, i=i: drive.set_speed(i, then[i] * 0.6)))
        elif kind == 3:
            def play(t, i=i):
                drive.crowd.motion[i], drive.crowd.phase[i] = 1, 0.0
                drive.crowd.set_rate(i, 1.0)
                drive.play(i, 1)
            commands.append((at, play))
            commands.append((at + 0.5, lambda t, i=i: drive.set_speed(i, then[i])))
        else:
            commands.append((at, lambda t, i=i: drive.set_speed(i, then[i] * 0.3)))
            commands.append((at + 0.2, lambda t, i=i: drive.turn(i, 360.0, 120.0)))
    return sorted(commands, key=lambda c: c[0])


def run(crowd, commands: list, seconds: float, fps: float = 60.0) -> None:
    """Step ``crowd`` for ``seconds``, applying the commands due before each step."""
    k = 0
    for f in range(int(seconds * fps) + 1):
        t = f / fps
        while k < len(commands) and commands[k][0] <= t:
            commands[k][1](t)
            k += 1
        crowd.step(t)
