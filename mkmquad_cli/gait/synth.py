"""Synthetic quadruped motions with known footfalls, for every gait and foot posture.

The animal is a rigid trunk moving at constant speed (heading, slope and floor height are
options) with four legs of five points each: shoulder/hip, elbow/knee, wrist/ankle, phalanx
joint and the tip of the digits. Each foot follows its gait's footfall timing (``gaits.toml``):

* in stance its tip is fixed on the ground and the distal segments keep the posture's stance
  angles (plantigrade: metapodial and phalanges flat; digitigrade: phalanges flat, metapodial
  raised; unguligrade: on the tip, both raised), so no point of a stance foot slides;
* in swing the tip travels to the next footprint on a minimum-jerk path with an arc of clearance,
  while wrist and digits flex;
* the elbow/knee is placed analytically (two spheres in the sagittal plane), the elbow bending
  backwards and the knee forwards.

The truth written beside the BVH (support intervals per limb, gait, posture) is computed from the
same continuous phases, so a detector can be scored against it frame by frame.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..core.intervals import run_list
from ..core.limbs import LIMBS
from ..core.motion import Motion
from ..core.skeleton import Skeleton
from ..core.vocabulary import gaits
from ..io.atomic import atomic_write
from ..io.bvh import write_bvh

POSTURES = ("plantigrade", "digitigrade", "unguligrade")
UNIT_SCALE = {"m": 1.0, "cm": 100.0, "mm": 1000.0}

#: Per posture: fore and hind segment fractions of the leg length (upper, lower, metapodial,
#: phalanges) and the stance pitch (degrees below horizontal) of metapodial and phalanges.
MORPHOLOGY = {
    "plantigrade": {"fore": (0.36, 0.34, 0.18, 0.12), "hind": (0.38, 0.34, 0.18, 0.10),
                    "stance_pitch": (0.0, 0.0), "swing_flex": (50.0, 30.0)},
    "digitigrade": {"fore": (0.33, 0.33, 0.20, 0.14), "hind": (0.35, 0.35, 0.20, 0.10),
                    "stance_pitch": (65.0, 0.0), "swing_flex": (30.0, 40.0)},
    "unguligrade": {"fore": (0.30, 0.32, 0.26, 0.12), "hind": (0.33, 0.33, 0.24, 0.10),
                    "stance_pitch": (82.0, 50.0), "swing_flex": (25.0, 35.0)},
}
#: Shoulder/hip to wrist/ankle distance at mid-stance, as a fraction of its maximum.
MIDSTANCE_EXTENSION = 0.92
#: Fraction of the shoulder-wrist length that a stance spans (keeps every pose reachable).
SWING_CLEARANCE_LEGLEN = 0.12
TRUNK_LEGLEN = 1.1
#: Correlation time of the angle noise (seconds).
NOISE_CORRELATION_S = 0.015
SHOULDER_WIDTH_LEGLEN = 0.30
HIP_WIDTH_LEGLEN = 0.28


@dataclass(frozen=True)
class SynthSpec:
    """What to generate. Lengths are in ``units``; ``leg_length_m`` sets the animal's size."""

    gait: str = "walk"
    posture: str = "digitigrade"
    fps: float = 120.0
    units: str = "m"
    leg_length_m: float = 0.5
    speed: float | None = None  # body speed in units/s; None = the gait's own (stride/period)
    strides: int = 6
    noise_deg: float = 0.0  # std of the (band-limited) noise added to every joint angle
    heading_deg: float = 0.0  # direction of travel, about the up axis
    slope_deg: float = 0.0  # ground tilt along the direction of travel
    floor: float = 0.0  # ground height at the origin, in units
    seed: int = 0
    #: Stride period in seconds (None: the gait's own for this size, or from ``speed``): short
    #: strides at a low frame rate are where a lag of one frame is a large part of a stride.
    period_s: float | None = None
    #: Time of frame 0 within the footfall timeline, in frames: real capture starts anywhere,
    #: so footfalls fall between samples. "random": drawn from ``seed`` in [0, 1).
    subframe_offset: float | str = 0.0

    def __post_init__(self):
        if self.gait not in gaits():
            raise ValueError(f"unknown gait {self.gait!r}; one of {', '.join(gaits())}")
        if self.posture not in POSTURES:
            raise ValueError(f"posture must be one of {POSTURES}")
        if self.units not in UNIT_SCALE:
            raise ValueError(f"units must be one of {tuple(UNIT_SCALE)}")
        if not (self.fps > 0 and self.leg_length_m > 0 and self.strides >= 1):
            raise ValueError("fps, leg length and strides must be positive")
        if self.speed is not None and not self.speed > 0:
            raise ValueError("speed must be positive")
        if self.period_s is not None and not self.period_s > 0:
            raise ValueError("period must be positive")
        if self.subframe_offset != "random" and not (
                isinstance(self.subframe_offset, int | float) and 0 <= self.subframe_offset < 1):
            raise ValueError("subframe offset must be 'random' or in [0, 1) frame")


@dataclass(frozen=True)
class SynthTruth:
    gait: str
    posture: str
    fps: float
    frames: int
    units: str
    leg_length: float  # fore leg, in units
    period_s: float
    speed: float  # units/s
    duty: float
    touchdown_phase: dict[str, float]
    #: limb -> {"point": extremity, "stance": [[start, end), ...], "touchdown_frames": [...],
    #: "lift_off_frames": [...]}: the continuous event times (frames) inside the clip.
    limbs: dict[str, dict]
    subframe_offset: float = 0.0  # frames

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2)


def leg_names(limb: str) -> tuple[str, ...]:
    side = "Left" if limb[0] == "L" else "Right"
    if limb[1] == "F":
        return (f"{side}Shoulder", f"{side}Elbow", f"{side}Wrist", f"{side}ForePhalanx",
                f"{side}ForePhalanx_end")
    return (f"{side}Hip", f"{side}Knee", f"{side}Ankle", f"{side}HindPhalanx",
            f"{side}HindPhalanx_end")


def synthesize(spec: SynthSpec) -> tuple[Motion, SynthTruth]:
    """The motion and its ground truth.

    Longer than the house rule (~80 lines) on purpose: the recipe in the order a reader checks
    it (the girdle heights, the body frame, each foot's footfall timing, footprints, stance and
    swing, the legs by two-bone solving, the ground truth), every step a few vectorized lines
    over all frames."""
    g = gaits()[spec.gait].example
    rng = np.random.default_rng(spec.seed)
    scale = UNIT_SCALE[spec.units]
    leg = spec.leg_length_m * scale
    morph = MORPHOLOGY[spec.posture]
    seg = {"F": np.array(morph["fore"]) * leg, "H": np.array(morph["hind"]) * leg}
    pitch_stance = np.radians(morph["stance_pitch"])
    pitch_flex = np.radians(morph["swing_flex"])

    upper = {k: seg[k][0] + seg[k][1] for k in "FH"}
    stride = g.stride_leglen * min(upper.values())
    period = g.period_s_per_sqrt_m * np.sqrt(spec.leg_length_m)
    if spec.period_s is not None:
        period = spec.period_s
        speed = stride / period
    else:
        speed = spec.speed if spec.speed is not None else stride / period
        period = stride / speed
    duty = g.duty
    frames = int(round(spec.strides * period * spec.fps)) + 1
    offset = float(rng.uniform(0.0, 1.0)) if spec.subframe_offset == "random" \
        else float(spec.subframe_offset)
    t = (np.arange(frames) + offset) / spec.fps

    # Girdle heights: the wrist/ankle height in stance plus a nearly straight upper leg.
    def wrist_height(k):
        return seg[k][2] * np.sin(pitch_stance[0]) + seg[k][3] * np.sin(pitch_stance[1])

    def distal_reach(k):
        return seg[k][2] * np.cos(pitch_stance[0]) + seg[k][3] * np.cos(pitch_stance[1])

    height = {k: wrist_height(k) + MIDSTANCE_EXTENSION * upper[k] for k in "FH"}
    trunk = TRUNK_LEGLEN * leg
    girdle_x = {"F": trunk, "H": 0.0}
    width = {"F": SHOULDER_WIDTH_LEGLEN * leg, "H": HIP_WIDTH_LEGLEN * leg}

    # Body frame: x forward, y up, z to the right (x × y); the trunk moves along +x.
    body_x = speed * t
    world: dict[str, np.ndarray] = {}
    stance_truth: dict[str, np.ndarray] = {}
    for limb in LIMBS:
        k = limb[1]
        side = -1.0 if limb[0] == "L" else 1.0
        phase = np.mod(t / period - g.touchdown[limb], 1.0)
        in_stance = phase < duty
        stance_truth[limb] = in_stance
        cycle = np.floor(t / period - g.touchdown[limb])  # stride index of the last touchdown
        # Footprint of the stance that starts at cycle c: the tip is at the girdle's x plus the
        # distal reach at mid-stance.
        def footprint(c, k=k, limb=limb):
            t_mid = (c + g.touchdown[limb] + duty / 2) * period
            return girdle_x[k] + speed * t_mid + distal_reach(k)

        s = np.clip((phase - duty) / (1 - duty), 0.0, 1.0)
        mj = s**3 * (10 - 15 * s + 6 * s * s)  # minimum jerk, zero velocity at both ends
        tip_x = np.where(in_stance, footprint(cycle), footprint(cycle) + mj * (
            footprint(cycle + 1) - footprint(cycle)))
        arc = np.where(in_stance, 0.0, np.sin(np.pi * s))
        tip_y = SWING_CLEARANCE_LEGLEN * leg * arc
        pm = pitch_stance[0] + pitch_flex[0] * arc
        pp = pitch_stance[1] + pitch_flex[1] * arc
        phal_x = tip_x - seg[k][3] * np.cos(pp)
        phal_y = tip_y + seg[k][3] * np.sin(pp)
        wrist_x = phal_x - seg[k][2] * np.cos(pm)
        wrist_y = phal_y + seg[k][2] * np.sin(pm)
        top_x = girdle_x[k] + body_x
        top_y = np.full(frames, height[k])
        elbow = _two_bone(np.stack([top_x, top_y], -1), np.stack([wrist_x, wrist_y], -1),
                          seg[k][0], seg[k][1], bend_forward=(k == "H"))
        z = np.full(frames, side * width[k] / 2)
        pts2 = [np.stack([top_x, top_y], -1), elbow, np.stack([wrist_x, wrist_y], -1),
                np.stack([phal_x, phal_y], -1), np.stack([tip_x, tip_y], -1)]
        for name, p in zip(leg_names(limb), pts2, strict=True):
            world[name] = np.concatenate([p, z[:, None]], axis=1)

    motion = _to_bvh(spec, world, seg, height, girdle_x, width, leg, frames, rng)
    truth = SynthTruth(
        gait=spec.gait, posture=spec.posture, fps=spec.fps, frames=frames, units=spec.units,
        leg_length=float(seg["F"].sum()), period_s=float(period), speed=float(speed),
        duty=duty, touchdown_phase=dict(g.touchdown),
        limbs={limb: {"point": leg_names(limb)[-1], "stance": _runs(stance_truth[limb]),
                      **_events(g.touchdown[limb], duty, period, spec.fps, offset, frames)}
               for limb in LIMBS},
        subframe_offset=offset,
    )
    return motion, truth


def _events(phase, duty, period, fps, offset, frames) -> dict:
    """Continuous touchdown and lift-off times (frames, 0 = the first sample) in the clip."""
    c = np.arange(-1, int(frames / (period * fps)) + 2)
    td = (c + phase) * period * fps - offset
    lo = td + duty * period * fps
    inside = lambda x: [round(float(v), 6) for v in x if 0 < v < frames - 1]  # noqa: E731
    return {"touchdown_frames": inside(td), "lift_off_frames": inside(lo)}


def _two_bone(top: np.ndarray, end: np.ndarray, l1: float, l2: float, bend_forward: bool):
    """Middle joint of a two-segment chain in the sagittal (x, y) plane, analytically."""
    d_vec = end - top
    d = np.linalg.norm(d_vec, axis=1)
    d = np.clip(d, abs(l1 - l2) + 1e-9, (l1 + l2) * (1 - 1e-9))
    e = d_vec / d[:, None]
    a = (l1**2 - l2**2 + d**2) / (2 * d)
    h = np.sqrt(np.maximum(l1**2 - a**2, 0.0))
    perp = np.stack([-e[:, 1], e[:, 0]], axis=1)  # e turned +90°: forward when e points down
    sign = 1.0 if bend_forward else -1.0
    return top + a[:, None] * e + sign * h[:, None] * perp


def _runs(mask: np.ndarray) -> list[list[int]]:
    """Half-open [start, end) runs of True, as JSON-ready lists."""
    return [list(iv) for iv in run_list(mask)]


def quadruped_skeleton(seg, height, girdle_x, width, leg) -> Skeleton:
    """The synth body: pelvis, spine, chest, neck, head, tail and four five-point legs hanging
    straight down in the rest pose. ``seg`` per "F"/"H": the four leg segment lengths."""
    names, parents, offsets = [], [], []

    def add(name, parent, offset):
        names.append(name)
        parents.append(-1 if parent is None else names.index(parent))
        offsets.append(offset)

    rise = height["F"] - height["H"]
    add("Pelvis", None, (0.0, 0.0, 0.0))
    add("Spine", "Pelvis", (girdle_x["F"] / 2, rise / 2, 0.0))
    add("Chest", "Spine", (girdle_x["F"] / 2, rise / 2, 0.0))
    add("Neck", "Chest", (0.15 * leg, 0.15 * leg, 0.0))
    add("Head", "Neck", (0.25 * leg, 0.10 * leg, 0.0))
    add("Head_end", "Head", (0.20 * leg, -0.05 * leg, 0.0))
    for limb in LIMBS:
        k = limb[1]
        side = -1.0 if limb[0] == "L" else 1.0
        names_leg = leg_names(limb)
        add(names_leg[0], "Chest" if k == "F" else "Pelvis", (0.0, 0.0, side * width[k] / 2))
        for i in range(1, 5):
            add(names_leg[i], names_leg[i - 1], (0.0, -seg[k][i - 1], 0.0))
    add("Tail", "Pelvis", (-0.1 * leg, 0.0, 0.0))
    add("Tail_end", "Tail", (-0.45 * leg, -0.25 * leg, 0.0))
    end = np.array([n.endswith("_end") for n in names])
    rot = ("Zrotation", "Xrotation", "Yrotation")
    channels = tuple(
        () if e else (("Xposition", "Yposition", "Zposition") + rot if p < 0 else rot)
        for e, p in zip(end, parents, strict=True)
    )
    return Skeleton(tuple(names), np.array(parents), np.array(offsets, float), channels, end)


def _to_bvh(spec, world, seg, height, girdle_x, width, leg, frames, rng) -> Motion:
    sk = quadruped_skeleton(seg, height, girdle_x, width, leg)
    # The whole scene is placed by one rigid transform: heading about y, slope about the lateral
    # axis, then the floor height. The body itself keeps the rest orientation.
    place = (Rotation.from_euler("y", spec.heading_deg, degrees=True)
             * Rotation.from_euler("z", spec.slope_deg, degrees=True))
    place_m = place.as_matrix()
    n_idx = sk.index
    values = np.zeros((frames, sk.n_channels))
    pelvis = np.stack([world["LeftHip"][:, 0], np.full(frames, height["H"]),
                       np.zeros(frames)], axis=1)
    values[:, 0:3] = pelvis @ place_m.T + np.array([0.0, spec.floor, 0.0])
    values[:, 3:6] = place.as_euler("ZXY", degrees=True)
    lateral = np.array([0.0, 0.0, 1.0])
    for limb in LIMBS:
        names_leg = leg_names(limb)
        parent_rot = np.broadcast_to(np.eye(3), (frames, 3, 3))
        for a, b in zip(names_leg[:-1], names_leg[1:], strict=True):
            d = world[b] - world[a]
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            # Bone frame: local -y along the bone, local z the body's lateral axis.
            e2 = -d
            e3 = np.broadcast_to(lateral, d.shape)
            e1 = np.cross(e2, e3)
            r_world = np.stack([e1, e2, e3], axis=2)  # columns
            local = np.einsum("fji,fjk->fik", parent_rot, r_world)
            start = sk.channel_start[n_idx[a]]
            values[:, start:start + 3] = Rotation.from_matrix(local).as_euler("ZXY", degrees=True)
            parent_rot = r_world
    if spec.noise_deg > 0:
        rot_cols = [sk.channel_start[i] + k for i in range(len(sk))
                    for k, c in enumerate(sk.channels[i]) if c.endswith("rotation") and i > 0]
        values[:, rot_cols] += _jitter(rng, frames, len(rot_cols), spec.fps) * spec.noise_deg
    return Motion(sk, values, 1.0 / spec.fps, source="synth")


def _jitter(rng, frames: int, columns: int, fps: float) -> np.ndarray:
    """Unit-variance noise with a correlation time of NOISE_CORRELATION_S, whatever the frame
    rate: capture jitter and soft-tissue wobble are not white, and a white noise would make the
    same motion noisier per frame the faster it is sampled."""
    from scipy.ndimage import gaussian_filter1d

    white = rng.normal(0.0, 1.0, (frames, columns))
    sigma = NOISE_CORRELATION_S * fps
    if sigma < 0.5:
        return white
    smooth = gaussian_filter1d(white, sigma, axis=0, mode="nearest")
    return smooth / smooth.std(axis=0, keepdims=True)


def write_synth(spec: SynthSpec, path: str | Path) -> SynthTruth:
    """Write ``path`` (BVH) and ``path`` with ``.truth.json`` beside it; return the truth."""
    path = Path(path)
    motion, truth = synthesize(spec)
    write_bvh(motion, path)
    with atomic_write(truth_path(path)) as f:
        f.write(truth.to_json() + "\n")
    return truth


def truth_path(bvh_path: str | Path) -> Path:
    p = Path(bvh_path)
    return p.with_name(p.stem + ".truth.json")
