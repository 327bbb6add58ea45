"""Issue 27's yardsticks for characters driven by speed, measured on the written BVH: `classify`
on the file (the toolkit's own reading of its footfalls), the feet by the tests' own reader and
forward kinematics (`bvh_measure`), the Froude number from the body's hip height as the engine
was given it (never from classify's estimate). Used by tests/integration/test_drive.py and by
benchmarks/drive_yardsticks.py (which prints the whole table).

The yardsticks (issue 27): a speed ramp from Fr 0.1 to 4 and back reads walk -> trot -> gallop ->
trot -> walk in that order; the walk -> trot change at Fr 0.3-0.6 and trot -> gallop at 1.5-3.0
at every size; lambda/h within +-25% of 2.3 Fr^0.3 on every steady stride; the duty factor not
increasing with speed within each gait (on the way up); lags inside each gait's band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from bvh_measure import feet, measure

from mkmquad_cli.gait.locomotion import body_class, froude, relative_stride_length, speed_at

G = 9.81
#: The gallops count as one gait in the ramp's sequence (a dog's rotary, a horse's transverse).
GALLOPS = {"rotary_gallop", "transverse_gallop", "canter"}
#: Phase-lag bands of the symmetrical gaits (GAITS.md: limb phase D in % of the stride): a trot
#: 40-60, a pace within 10 of 0; the four-beat gaits (walk, amble) anywhere else.
LAG_BANDS = {"walk": ((10.0, 40.0), (60.0, 90.0)), "amble": ((10.0, 40.0), (60.0, 90.0)),
             "trot": ((40.0, 60.0),), "pace": ((0.0, 10.0), (90.0, 100.0))}


def ramp_scene(body: Path, hip_m: float, cls: str = "mammal", fr_lo: float = 0.1,
               fr_hi: float = 4.0, accel_g: float = 0.04, hold_s: float = 4.0,
               pattern: str | None = None) -> tuple[str, float]:
    """A scene (TOML text) of one character ramping its speed from Fr ``fr_lo`` to ``fr_hi``
    (capped at the class's top) and back at ``accel_g``, holding each end ``hold_s``; and its
    duration."""
    top = min(fr_hi, body_class(cls).max_froude * 0.98)
    lo, hi = float(speed_at(fr_lo, hip_m)), float(speed_at(top, hip_m))
    accel = accel_g * G
    ramp = (hi - lo) / accel
    up_at, down_at = hold_s, hold_s + ramp + hold_s
    duration = down_at + ramp + hold_s
    pat = f'pattern = "{pattern}"\n' if pattern else ""
    text = f"""[scene]
duration_s = {duration:.3f}
fps = 60
[[character]]
name = "a"
morphology = "{body}"
class = "{cls}"
{pat}
[[command]]
at_s = 0.0
character = "a"
action = "start"
speed = {lo:.6f}
accel = {accel * 5:.6f}
[[command]]
at_s = {up_at:.3f}
character = "a"
action = "speed"
speed = {hi:.6f}
accel = {accel:.6f}
[[command]]
at_s = {down_at:.3f}
character = "a"
action = "speed"
speed = {lo:.6f}
accel = {accel:.6f}
"""
    return text, duration


def classify_file(path: Path):
    """`mkmquad classify`'s reading of a BVH (its gait analysis)."""
    from mkmquad_cli import classify_detection, find_limb_map, open_input, run_detect
    from mkmquad_cli.pipelines.load import InputOptions

    src = open_input(str(path), InputOptions(up_axis="y"))
    return classify_detection(run_detect(src, find_limb_map(src.points)))


@dataclass
class RampReport:
    """What a ramp's BVH shows."""

    bouts: list[str]  # the bouts' gaits, gallops as "gallop"
    changes: list[tuple[str, str, float]] = field(default_factory=list)  # (from, to, Froude)
    stride_ratio: list[float] = field(default_factory=list)  # lambda/h over 2.3 Fr^0.3, steady
    duty_rises: list[tuple[str, float]] = field(default_factory=list)  # gait, rise of beta
    lags_out: list[tuple[str, float]] = field(default_factory=list)  # gait, D outside its band
    slide: float = 0.0  # planted paw slide, leg lengths (whole run)

    def sequence_ok(self, expected) -> bool:
        seq = [b for i, b in enumerate(self.bouts) if i == 0 or b != self.bouts[i - 1]]
        return seq == list(expected)


def ramp_report(path: Path, hip: float, metres: float = 1.0) -> RampReport:
    """The ramp's figures from its BVH ``path``; ``hip`` the body's standing hip height in the
    file's units, ``metres`` per unit."""
    ga = classify_file(path)

    def name(g):
        return "gallop" if g in GALLOPS else g

    rep = RampReport([name(b.gait) for b in ga.bouts])
    strides = [s for s in ga.strides if s.steady and s.gait and s.speed]
    root, fps = root_path(path)
    for a, b in zip(ga.bouts, ga.bouts[1:], strict=False):
        if name(a.gait) == name(b.gait):
            continue
        # the change: between the last stride read as the old gait before the new bout and
        # the first read as the new gait after it; its Froude number from the root's speed
        # (over half a second) at the middle of that gap
        old = [s for s in ga.strides if s.start < b.start and name(s.gait or "") == name(a.gait)]
        new = [s for s in ga.strides if old and s.start >= old[-1].end
               and name(s.gait or "") == name(b.gait)]
        if not (old and new):
            continue
        mid = (old[-1].end + new[0].start) // 2
        rep.changes.append((name(a.gait), name(b.gait),
                            float(froude(speed_at_frame(root, fps, mid) * metres,
                                         hip * metres))))
    for s in strides:
        fr = float(froude(s.speed * metres, hip * metres))
        rep.stride_ratio.append(s.stride_length / hip / float(relative_stride_length(fr)))
    speeds = np.array([s.speed for s in strides])
    peak = int(np.argmax(speeds)) if len(speeds) else 0
    up = strides[:peak + 1]  # the way up: speed rising, the duty factor must not
    for a, b in zip(up, up[1:], strict=False):
        ba, bb = a.duty_hind, b.duty_hind
        # (by more than a frame's worth of the stride: a duty factor is counted in frames,
        # a 21-frame gallop stride's in steps of 4.8 points)
        if a.gait == b.gait and ba is not None and bb is not None and b.speed > a.speed \
                and bb > ba + 100.0 / max(b.end - b.start, 1):
            rep.duty_rises.append((a.gait, bb - ba))
    for s in strides:
        bands = LAG_BANDS.get(s.gait)
        if bands and s.limb_phase is not None and not any(
                lo <= s.limb_phase <= hi for lo, hi in bands):
            rep.lags_out.append((s.gait, s.limb_phase))
    tips, legs, dt = feet(path)
    rep.slide = measure(tips, legs, dt, lambda x, z: np.zeros_like(x))["slide"]
    return rep


def root_path(path: Path) -> tuple[np.ndarray, float]:
    """The BVH's root position per frame (F, 3), by the tests' own reader, and its fps."""
    from own_fk import read

    names, parents, offsets, channels, values, dt, end = read(path)
    return values[:, :3], 1.0 / dt


def speed_at_frame(root: np.ndarray, fps: float, f: int, window_s: float = 0.5) -> float:
    """The root's ground speed around frame ``f`` (over ``window_s``)."""
    h = max(int(window_s * fps / 2), 1)
    a, b = max(f - h, 0), min(f + h, len(root) - 1)
    return float(np.hypot(*(root[b, [0, 2]] - root[a, [0, 2]])) * fps / max(b - a, 1))


def facing_deg(path: Path) -> np.ndarray:
    """The trunk's facing per frame (degrees about +y, +x at 0, as `heading_deg`): from the
    middle of the hips to the middle of the shoulders, by the tests' own reader and FK."""
    from own_fk import forward, read

    names, parents, offsets, channels, values, dt, end = read(path)
    pos = forward(names, parents, offsets, channels, values)

    def middle(a, b):
        return 0.5 * (pos[:, names.index(a)] + pos[:, names.index(b)])

    d = middle("LeftShoulder", "RightShoulder") - middle("LeftHip", "RightHip")
    return np.degrees(np.unwrap(np.arctan2(-d[:, 2], d[:, 0])))


def heading_error_deg(facing: np.ndarray, commanded_deg: np.ndarray) -> float:
    """The largest gap between the trunk's facing and the heading commanded (degrees)."""
    gap = (facing - commanded_deg + 180.0) % 360.0 - 180.0
    return float(np.max(np.abs(gap)))


def circle_speed(radius: float, omega_deg_s: float) -> float:
    return radius * math.radians(omega_deg_s)


#: The stop's scene: started at the speed, stopped at STOP_AT_S, played to 8 s at 60 fps; a
#: stop's figures are taken over STOP_PHASES stop times STOP_STEP_S apart (from STOP_AT_S:
#: 0.49 s, across a trot's stride at every size but the sauropod's), as the worst of them.
STOP_AT_S = 5.0
STOP_PHASES, STOP_STEP_S = 8, 0.07


def _set_off(body: Path, duration_s: float, v: float) -> str:
    """A scene's head (TOML text): one character "a" of ``body`` set off at ``v`` at 0 s, 60 fps."""
    return f"""[scene]
duration_s = {duration_s:.3f}
fps = 60
[[character]]
name = "a"
morphology = "{body}"
[[command]]
at_s = 0.0
character = "a"
action = "start"
speed = {v}
"""


def stop_times() -> list[float]:
    return [STOP_AT_S + k * STOP_STEP_S for k in range(STOP_PHASES)]


def stop_scene(body: Path, v: float, at_s: float = STOP_AT_S) -> str:
    """A scene (TOML text) of one character set off at ``v`` and stopped at ``at_s``."""
    return _set_off(body, 8.0, v) + f"""[[command]]
at_s = {at_s:.3f}
character = "a"
action = "stop"
"""


def steady_run_g(path: Path, frames: slice, cm: bool = True) -> float:
    """A steady run's accelerations, in g: the 99th percentile of the root's per-frame
    horizontal velocity steps of the BVH ``path`` over ``frames`` (dynamic similarity keeps
    accelerations in g across sizes)."""
    root, fps = root_path(path)
    v = np.diff(root[:, [0, 2]], axis=0) * fps / (100.0 if cm else 1.0)
    a = np.linalg.norm(np.diff(v, axis=0), axis=1) * fps / G
    return float(np.percentile(a[frames], 99))


@dataclass
class StopReport:
    """What a stop's BVH (`stop_scene`) shows."""

    stand_s: float  # from the stop to four paws within 2% of a leg of the ground for good
    brake_g: float  # the root's largest per-frame velocity step from the stop on, in g
    steady_g: float  # and over the steady run before it (2 s after the start to the stop)


def stop_report(path: Path, at_s: float = STOP_AT_S) -> StopReport:
    tips, legs, dt = feet(path)
    down = tips[..., 1] <= 0.02 * legs  # (F, 4)
    fps = 1.0 / dt
    stop = int(round(at_s * fps))
    stand = next((f for f in range(stop, len(down)) if down[f:].all()), len(down))
    root, _ = root_path(path)
    v = np.diff(root[:, [0, 2]], axis=0) * fps
    step_g = np.linalg.norm(np.diff(v, axis=0), axis=1) * fps / G
    return StopReport((stand - stop) / fps, float(step_g[stop - 2:].max()),
                      float(step_g[int(2.0 * fps):stop - 2].max()))


#: A curve's turn starts at this time (s), after a straight run up.
TURN_AT_S = 3.0


def curve_scene(body: Path, v: float, radius: float, eight: bool) -> tuple[str, list, float]:
    """A scene (TOML text) of one character at ``v`` turning a whole circle of ``radius`` from
    TURN_AT_S (and back the other way, a figure-eight, with ``eight``); its turns (at_s,
    heading_deg) and turn rate (degrees per second)."""
    omega = math.degrees(v / radius)
    lap = 360.0 / omega
    turns = [(TURN_AT_S, 360.0)] + ([(TURN_AT_S + lap, 0.0)] if eight else [])
    duration = TURN_AT_S + lap * len(turns) + 1.5
    text = _set_off(body, duration, v) + "".join(f"""[[command]]
at_s = {at:.3f}
character = "a"
action = "turn"
heading_deg = {h}
turn_rate_deg_s = {omega:.6f}
""" for at, h in turns)
    return text, turns, omega


def curve_report(path: Path, turns: list, omega: float) -> tuple[float, dict]:
    """A curve's BVH: the largest gap between the trunk's facing and the heading commanded as
    the drive turns (degrees, from 2 s on), and the planted paws' figures from the turn on
    (`bvh_measure.measure` on flat ground: slide in leg lengths, skating frames, pop)."""
    facing = facing_deg(path)
    fps = 60.0
    t = np.arange(len(facing)) / fps
    want = np.zeros(len(facing))
    for at, h in turns:
        start = want[int(at * fps)]
        want = np.where(t >= at, start + np.sign(h - start) * np.minimum(
            np.abs(h - start), omega * (t - at)), want)
    err = heading_error_deg(facing[int(2 * fps):], want[int(2 * fps):])
    tips, legs, dt = feet(path)
    m = measure(tips, legs, dt, lambda x, z: np.zeros_like(x),
                frames=np.arange(len(tips)) >= int(TURN_AT_S * fps))
    return err, m
