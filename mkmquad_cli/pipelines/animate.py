"""`mkmquad animate`: a scenario played through the runtime, offline (docs/engine.md).

The scenario clock steps the crowd frame by frame; commands apply at their time: ``start`` puts
a character in motion (or, when it already moves, plays a second motion alongside, blended by
priorities), ``gait`` changes its gait through the planned transition (`sync`), ``priority``
changes an action's priorities (per part), ``speed`` sets a target speed the character
accelerates to, its gait, stride and footfall timing then from the locomotion model
(`engine.drive`), ``turn`` a heading to turn to, ``stop`` slows it down to a stand on four
planted feet (or ends a concurrent action). The
recorded postures become one BVH per character (rebuilt exactly on its own skeleton through the
S4D machinery) and metrics (step timing, real-time factor, foot slide, clamped legs,
transitions; `pipelines.animate_output`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..core.limbs import LIMBS
from ..engine.changes import gait_change
from ..engine.drive import Drive
from ..engine.runtime import Crowd, MotionBank
from ..engine.scenario import Scenario, ScenarioError
from ..engine.terrain import terrain_from
from ..gait.locomotion import speed_at
from ..io.s4d import read_s4d
from .classify import classify_table

#: A start with no speed sets off at this Froude number (a walk).
START_FROUDE = 0.1


@dataclass
class Animation:
    scenario: Scenario
    names: tuple[str, ...]
    targets: list
    frames: int
    root: np.ndarray  # (F, 3, C)
    body: np.ndarray  # (F, 3, 3, C)
    joints: dict[str, np.ndarray]  # role -> (F, 3, 4, C)
    stance: np.ndarray  # (F, 4, C)
    clamped: np.ndarray  # (F, 4, C)
    step_ms: np.ndarray  # (F,)
    transitions: list[dict] = field(default_factory=list)
    motion_gaits: dict[str, str | None] = field(default_factory=dict)
    written: list = field(default_factory=list)  # the BVH motions write_outputs wrote
    #: what the locomotion model read of each driven character (`repertoire.Bodies.describe`)
    bodies: list = field(default_factory=list)
    #: (F, 4, SLOTS, C) the step's local joint rotations (engine.pose), unit quaternions
    rotations: np.ndarray | None = None
    #: (F, C) whether each character is commanded to move (started, its rate above zero)
    moving: np.ndarray | None = None
    units: tuple[str, ...] = ()  # each character's body's units ("m", "cm", "unknown")
    gltf_units: dict = field(default_factory=dict)  # what a glTF output took them as
    warnings: list[str] = field(default_factory=list)  # terrain beyond a body (engine.ground)


def motion_gait(bank: MotionBank, m: int) -> str | None:
    """The gait of a bank motion (its support repeated three times, classified)."""
    sup = bank.support[:, bank.start[m]:bank.start[m] + bank.length[m]]
    rep = np.tile(sup, (1, 3))
    from ..core.intervals import run_list

    intervals = {k: [tuple(iv) for iv in run_list(rep[j])] for j, k in enumerate(LIMBS)}
    ga = classify_table(intervals, float(bank.fps[m]))
    gaits = [s.gait for s in ga.strides if s.gait]
    # the commonest; a tie to the first read (a set's order changed with PYTHONHASHSEED: a
    # sauropod's walk loop read as an amble in one process in three)
    return max(gaits, key=gaits.count) if gaits else None


def load_targets(sc: Scenario):
    """Each character's body; characters of the same file share one (read once: a crowd of
    200 read its three morphology files 200 times, 70 ms each)."""
    from ..encode.morphology import read_morphology
    from .bodies import body_from_bvh

    out, read = [], {}
    for c in sc.characters:
        key = ("skeleton", c.skeleton) if c.skeleton is not None else ("morphology",
                                                                        c.morphology)
        if key not in read:
            read[key] = body_from_bvh(c.skeleton) if c.skeleton is not None else \
                read_morphology(c.morphology)
        out.append(read[key])
    return out


def driven(sc: Scenario) -> bool:
    """Whether any character of ``sc`` is driven by speed: a speed, turn or stop command, a
    start without a motion, or a scene with no motions of its own."""
    return not sc.motions or any(
        c.action in ("speed", "turn", "stop") or (c.action == "start" and c.motion is None)
        for c in sc.commands)


def animate(sc: Scenario, progress=None) -> Animation:
    """Play ``sc``; ``progress(frame)`` is called after every step."""
    from .repertoire import loop_roles, model_cycles, repertoire, scene_bodies

    motions = {n: read_s4d(p) for n, p in sc.motions.items()}
    bodies = load_targets(sc)
    model = scene_bodies(bodies, sc.characters)
    uses_drive = driven(sc)
    if uses_drive:  # the model's own cycles (a scene loop's role at the speeds it covers)
        motions.update(model_cycles(tuple(motions), model))
    names = tuple(motions)
    bank = MotionBank.of(motions)
    gait_list = [motion_gait(bank, i) for i in range(len(names))]
    gaits = dict(zip(names, gait_list, strict=True))
    targets = [b.target for b in bodies]
    chars = [c.name for c in sc.characters]
    terrain = terrain_from(sc.terrain)
    warnings = _terrain_reach(terrain, chars, targets)
    crowd = Crowd.of(bank, targets, terrain,
                     position=np.array([c.position for c in sc.characters]).T,
                     heading_deg=np.array([c.heading_deg for c in sc.characters]))
    crowd.set_rate(slice(None), 0.0)  # everyone stands until started
    # the contacts' times are the body's own (a mouse's are shorter than a cat's)
    crowd.contacts.set_leg_metres((crowd.upper + crowd.distal) * model.metres[None, :])
    codes = {None: 0, "plantigrade": 1, "digitigrade": 2, "unguligrade": 3}
    crowd.pattern[:] = [codes[c.pattern or b.pattern] for c, b in zip(sc.characters, bodies,
                                                                        strict=True)]
    drive = None
    if uses_drive:
        choices = repertoire(gait_list, loop_roles(bank, gait_list), model, names)
        scene_first = (choices[:, 0] >= 0) & ~np.isin(
            choices[:, 0], [i for i, n in enumerate(names) if n.startswith("model:")])
        drive = crowd.drive = Drive(crowd, model.hip_height, model.metres, model.classes,
                                    choices, gait_list, scene_first)
        # a driven start sets off walking, in the walk that covers its slowest speeds
        walk = drive.best_loops(0, 0.05)
        np.copyto(crowd.motion, walk, where=walk >= 0)
        drive.stand_all()
        drive.names = chars
        warnings += _beyond_top(sc, chars, drive)
    started = np.zeros(len(chars), bool)
    n = sc.n_frames
    c = len(chars)
    rec = {"root": np.empty((n, 3, c)), "body": np.empty((n, 3, 3, c)),
           "stance": np.empty((n, 4, c), bool), "clamped": np.empty((n, 4, c), bool),
           "rotations": np.empty((n,) + crowd.joint_rotations.rotations.shape),
           "moving": np.empty((n, c), bool)}
    roles = ("shoulder", "elbow", "wrist", "phalanx", "extremity")
    joints = {r: np.empty((n, 3, 4, c)) for r in roles}
    step_ms = np.empty(n)
    pending = list(sc.commands)
    transitions = []
    for f in range(n):
        t = f / sc.fps
        while pending and pending[0].at_s <= t + 1e-9:
            cmd = pending.pop(0)
            i = chars.index(cmd.character)
            _apply(cmd, i, t, crowd, bank, names, gaits, started, transitions, drive)
        t0 = time.perf_counter()
        pose = crowd.step(t)
        step_ms[f] = (time.perf_counter() - t0) * 1e3
        rec["root"][f], rec["body"][f] = pose.root, pose.body
        # a standing character's feet are planted too (it stood before it was started)
        shown = started | (drive.standing if drive is not None else False)
        rec["stance"][f], rec["clamped"][f] = pose.stance & shown[None], pose.clamped
        rec["rotations"][f] = pose.rotations
        rec["moving"][f] = started & (crowd.rate > 0.0)
        for r in roles:
            joints[r][f] = getattr(pose, r)
        if progress is not None:
            progress(f)
    if drive is not None:
        transitions = sorted(transitions + drive.transitions, key=lambda tr: tr["at_s"])
    an = Animation(sc, tuple(chars), targets, n, rec["root"], rec["body"], joints,
                   rec["stance"], rec["clamped"], step_ms, transitions, gaits,
                   rotations=rec["rotations"], moving=rec["moving"],
                   units=tuple(b.units for b in bodies), warnings=warnings)
    an.bodies = model.describe(chars) if uses_drive else []
    return an


def _terrain_reach(terrain, chars, targets) -> list[str]:
    """The terrain each body cannot walk (`engine.ground.beyond_reach`): a ScenarioError for
    a slope beyond it, warnings (for --metrics) for steps beyond its legs."""
    from ..engine.ground import beyond_reach

    warnings, rises = [], {}  # the map's rise per window, found once (a crowd shares a few)
    for name, target in zip(chars, targets, strict=True):
        leg = float(np.mean([target.generic.legs[k].full for k in LIMBS]))
        errors, more = beyond_reach(terrain, name, leg, rises)
        if errors:
            raise ScenarioError(errors[0])
        warnings += more
    return warnings


def _beyond_top(sc: Scenario, chars: list[str], drive: Drive) -> list[str]:
    """A warning per speed asked beyond its body's top speed (played at the top)."""
    out = []
    for cmd in sc.commands:
        if cmd.speed is None or cmd.action not in ("speed", "start"):
            continue
        i = chars.index(cmd.character)
        top = drive.top_speed(i)
        if cmd.speed > top * (1 + 1e-9):
            out.append(f"{cmd.character} at {cmd.at_s:g} s: speed {cmd.speed:g} is beyond its "
                       f"top speed {top:.3g} (Fr {float(drive.max_froude[i]):g}, its class's "
                       f"fastest): played at {top:.3g}")
    return out


def _apply(cmd, i, t, crowd: Crowd, bank: MotionBank, names, gaits, started, transitions,
           drive: Drive | None = None):
    motion = names.index(cmd.motion) if cmd.motion is not None else None
    if cmd.action == "stop":
        if motion is not None and crowd.remove_action(i, motion):
            return
        if drive is not None:  # slows down to a stand on four planted feet
            drive.stop(i)
        else:
            crowd.set_rate(i, 0.0)
        return
    if cmd.action == "priority":
        crowd.set_priority(i, cmd.priority, None if motion == crowd.motion[i] else motion)
        return
    if cmd.action == "turn":
        drive.turn(i, cmd.heading_deg, cmd.turn_rate_deg_s)
        return
    if cmd.action == "start" and started[i] and crowd.rate[i] > 0.0 and motion is not None:
        # Already moving: the new motion plays alongside, blended by priorities.
        try:
            crowd.add_action(i, motion, cmd.priority)
        except ValueError as e:
            raise ScenarioError(f"{cmd.character} at {cmd.at_s:g} s: {e}") from None
        return
    if cmd.action == "speed" or (cmd.action == "start" and motion is None):
        speed = cmd.speed
        if speed is None:  # a start with no speed: the model's slow walk
            speed = float(speed_at(START_FROUDE, drive.hip[i] * drive.metres[i])
                          / drive.metres[i])
        drive.set_speed(i, speed, cmd.accel)
        started[i] = True
        return
    m_new = motion
    if cmd.action == "start":  # (re)start the locomotion on the motion named
        crowd.motion[i], crowd.phase[i] = m_new, 0.0
        crowd.set_rate(i, 1.0)
        crowd.set_priority(i, cmd.priority)
        if drive is not None:
            drive.play(i, m_new)
        started[i] = True
        return
    gait_names = [gaits[n] for n in names]
    if drive is not None and drive.driven[i]:  # a named gait at the driven speed
        tr = drive.named_gait(i, m_new, t)
    else:
        tr = gait_change(crowd, i, m_new, t, gait_names)
    tr["character"] = cmd.character
    transitions.append(tr)
