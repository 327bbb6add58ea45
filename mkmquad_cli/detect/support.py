"""Support (stance) phases per limb and the foot posture pattern: the MKM constraints.

A foot is in support when its lowest point is under a height threshold above the ground *and*
slower than a speed threshold (MKM's two parameters), made robust:

* the ground is fitted to the data (`ground.fit_ground_plane`), with each foot's contact level;
* thresholds are fractions of the leg length (heights) and leg lengths per second (speeds), so one
  default fits a dog in cm at 60 fps, a horse in m at 120 fps and a horse in pixels at 15 fps;
* hysteresis (enter below the low thresholds, stay below the high ones), minimum stance and swing
  durations, a light Savitzky-Golay smoothing before differentiating;
* each contact's start and end are then refined to where the foot reaches/leaves its contact
  level within the measured noise, which puts touchdown and lift-off on the right frame;
* missing or low-confidence samples are *unknown*, never swing;
* on a treadmill (or an in-place loop) foot speed is measured relative to the belt.

The posture pattern (plantigrade / digitigrade / unguligrade) is judged on the stance phases of
sustained locomotion only (a sitting dog's hock on the floor is not plantigrade)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from ..core import intervals as iv
from ..core.limbs import LIMBS, LimbMap
from ..core.points import Points
from .contacts import _runs, bridge_unknown, fill_non_steps, speed_thresholds, stance_mask
from .events import subframe_events
from .foot_points import along, choose, norm
from .foot_points import gather as gather_feet
from .foot_points import lowest as lowest_row
from .ground import MAX_SAMPLES_PER_FOOT, PlaneGround, fit_ground_plane, horizontal_axes
from .locomotion import belt_velocity, body_speed, mark_locomotion
from .params import DetectionError, SupportParams
from .posture import foot_roles, judge_posture
from .velocity import despike_tracks, picked_velocity


@dataclass
class LimbSupport:
    point: str  # the point most often lowest during stance
    stance: list[tuple[int, int]]
    unknown: list[tuple[int, int]]
    height: np.ndarray  # (frames,) lowest foot point above its contact level, source units
    speed: np.ndarray  # (frames,) its speed (relative to the belt), source units per second
    leg_length: float
    contact_fraction: dict[str, float] = field(default_factory=dict)  # joint -> fraction down
    locomotion_stance: list[tuple[int, int]] = field(default_factory=list)
    #: Continuous touchdown / lift-off of each stance, in frames (`events.subframe_events`);
    #: NaN where the stance runs into a clip edge (no event there).
    touchdown_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lift_off_t: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def duty_factor(self) -> float | None:
        """Stance frames over known frames between the first and last touchdown."""
        if len(self.stance) < 2:
            return None
        a, b = self.stance[0][0], self.stance[-1][0]
        mask = np.zeros(len(self.height), bool)
        for s, e in self.stance:
            mask[s:e] = True
        return float(mask[a:b].mean()) if b > a else None

    @property
    def locomotion_duty_factor(self) -> float | None:
        """Duty factor over locomotion only: each locomotion contact's duration over the time
        to the limb's next touchdown, summed over the contacts followed by one (standing and
        sitting, whose contacts are not locomotion, count for nothing)."""
        loco = set(map(tuple, self.locomotion_stance))
        num = den = 0
        for (a, b), (a2, _) in zip(self.stance[:-1], self.stance[1:], strict=True):
            if (a, b) in loco:
                num, den = num + (b - a), den + (a2 - a)
        return float(num / den) if den else None


def still_spans(limbs: dict, frames: int, fps: float) -> dict:
    """When the animal stands or sits: frames of no locomotion contact in which at least three
    feet are down (runs of at least a quarter of a second)."""
    down = np.zeros(frames, np.int64)
    loco = np.zeros(frames, bool)
    for ls in limbs.values():
        for a, b in ls.stance:
            down[a:b] += 1
        for a, b in ls.locomotion_stance:
            loco[a:b] = True
    runs = [(a, b) for a, b in iv.run_list((down >= 3) & ~loco) if b - a >= 0.25 * fps]
    return {"spans": [[int(a), int(b)] for a, b in runs],
            "seconds": round(sum(b - a for a, b in runs) / fps, 3)}


@dataclass
class Support:
    source: str
    fps: float
    frames: int
    limbs: dict[str, LimbSupport]
    pattern: str
    pattern_basis: str
    pattern_fore: str
    pattern_hind: str
    params: SupportParams
    ground: PlaneGround
    treadmill: dict
    warnings: list[str]
    #: The kind of point every limb reports (wrist, phalanx or extremity) and why.
    point_kind: str = "extremity"
    point_basis: str = ""
    pattern_reason: str = ""

    def events(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per limb, each stance's continuous touchdown and lift-off (frames; NaN at a clip
        edge): the event columns of the support table (`io.support_table`)."""
        return {k: (v.touchdown_t, v.lift_off_t) for k, v in self.limbs.items()}

    def to_dict(self) -> dict:
        """The JSON of ``mkmquad detect --json``."""
        p = self.params
        return {
            "source": self.source,
            "fps": self.fps,
            "frames": self.frames,
            "pattern": self.pattern,
            "pattern_basis": self.pattern_basis,
            "pattern_fore": self.pattern_fore,
            "pattern_hind": self.pattern_hind,
            "pattern_reason": self.pattern_reason,
            "point_kind": self.point_kind,
            "point_basis": self.point_basis,
            "thresholds": {
                "height_enter_leglen": p.height_enter_leglen,
                "height_exit_leglen": p.height_exit_leglen,
                "speed_enter_leglen_s": p.speed_enter_leglen_s,
                "speed_exit_leglen_s": p.speed_exit_leglen_s,
                "speed_enter_body": p.speed_enter_body,
                "speed_exit_body": p.speed_exit_body,
                "min_stance_s": p.min_stance_s,
                "min_swing_s": p.min_swing_s,
                "smooth_s": p.smooth_s,
                "refine": p.refine,
            },
            "ground": self.ground.to_dict(),
            "treadmill": self.treadmill,
            "limbs": {
                k: {
                    "point": v.point,
                    "stance": [list(iv) for iv in v.stance],
                    "unknown": [list(iv) for iv in v.unknown],
                    "supports": len(v.stance),
                    "mean_stance_s": mean_duration_s(v.stance, self.fps),
                    "duty_factor": v.duty_factor,
                    "locomotion_duty_factor": v.locomotion_duty_factor,
                    "leg_length": v.leg_length,
                    "contact_fraction": v.contact_fraction,
                    "locomotion_stance": [list(iv) for iv in v.locomotion_stance],
                    "touchdown_s": _seconds(v.touchdown_t, self.fps),
                    "lift_off_s": _seconds(v.lift_off_t, self.fps),
                }
                for k, v in self.limbs.items()
            },
            "standing": still_spans(self.limbs, self.frames, self.fps),
            "warnings": self.warnings,
        }


def _seconds(t: np.ndarray, fps: float) -> list[float | None]:
    return [None if not np.isfinite(x) else round(float(x) / fps, 6) for x in t]


def mean_duration_s(intervals, fps) -> float | None:
    return float(np.mean([e - s for s, e in intervals]) / fps) if intervals else None


def detect_support(points: Points, limb_map: LimbMap,
                   params: SupportParams = SupportParams()) -> Support:
    """Support phases of every limb, the posture pattern and the evidence for both.

    Longer than the house rule (~80 lines) on purpose: the detector's one pass, in the order its
    steps need each other (foot points, lowest point and its velocity, belt, ground, coarse
    supports, ground again, contacts, events, posture); each step is a function of its own
    (`contacts`, `velocity`, `locomotion`, `posture`, `ground`), and what is left here is the
    per-limb arrays they share, built once."""
    if points.n_frames < 3:
        raise DetectionError("too few frames to detect supports (need at least 3)", points.source)
    fps = points.fps
    up = points.up_vector()
    roles = {k: foot_roles(limb_map.limbs[k].chain, k[1] == "F") for k in LIMBS}
    foot_idx = {}
    for k in LIMBS:
        chain = limb_map.limbs[k].chain
        r = roles[k]
        members = [i for i in (r.wrist, r.phalanx, r.extremity) if i is not None]
        foot_idx[k] = [points.index[chain[i]] for i in members]
    leg = {k: float(limb_map.limbs[k].length) for k in LIMBS}
    if not all(np.isfinite(v) and v > 0 for v in leg.values()):
        raise DetectionError("a limb has no positive length; check the limb mapping",
                             points.source)
    mean_leg = float(np.mean(list(leg.values())))

    pos = points.positions
    if points.confidence is not None and params.despike:
        pos = despike_tracks(pos, points.confidence)
    dims = pos.shape[2]
    # Every foot point of every limb (limb after limb) and the four leg roots, copied once,
    # coordinate-major: (points, dims, F).
    fp = gather_feet(pos, [i for k in LIMBS for i in foot_idx[k]],
                     [points.index[limb_map.limbs[k].chain[0]] for k in LIMBS])
    start = np.cumsum([0] + [len(foot_idx[k]) for k in LIMBS])
    per_limb = [slice(start[j], start[j + 1]) for j in range(len(LIMBS))]
    axes = horizontal_axes(up)
    feet_h = fp.along(up)  # (M, F)

    # Lowest foot point per frame (NaN-aware): the contact point.
    lowest = {k: lowest_row(feet_h[sl]) for k, sl in zip(LIMBS, per_limb, strict=True)}
    picked = np.empty((len(LIMBS), dims, len(pos)))  # each limb's lowest point, (dims, F)
    picked_h = np.empty((len(LIMBS), len(pos)))  # and its height
    for j, (k, sl) in enumerate(zip(LIMBS, per_limb, strict=True)):
        choose(fp.feet[sl], lowest[k], out=picked[j])
        choose(feet_h[sl], lowest[k], out=picked_h[j])
    complete = fp.complete
    columns = np.stack([start[j] + lowest[k] for j, k in enumerate(LIMBS)])  # (4, F)
    vel = picked_velocity(fp.feet, columns, picked, fps, params.smooth_s, complete)
    low_vel = {k: vel[j].T for j, k in enumerate(LIMBS)}  # (F, dims) views of the (dims, F) rows
    low_raw = dict(zip(LIMBS, picked_h, strict=True))
    low_across = {k: np.matmul(axes, picked[j]).T for j, k in enumerate(LIMBS)}  # (F, dims - 1)
    low_speed = dict(zip(LIMBS, norm(vel), strict=True))
    centre = fp.centre().T
    # The belt first (it needs the up axis only): on a treadmill or in place a foot is slow,
    # for the ground fit, where it stands on the belt, not where it turns back in the air.
    level = PlaneGround(up, axes, np.zeros(len(axes)), dict.fromkeys(LIMBS, 0.0), 0.0)
    belt, treadmill = belt_velocity(points, limb_map, level, low_raw, low_vel, leg, params,
                                     centre)
    on_belt = low_speed if not np.any(belt) else dict(zip(LIMBS, norm(vel - belt[:, None]),
                                                          strict=True))
    ground = fit_ground_plane({k: (low_raw[k], low_across[k], on_belt[k]) for k in LIMBS}, up,
                              mean_leg, in_place=treadmill["mode"] != "ground")
    body = body_speed(points, centre, ground, belt, params) / mean_leg  # leg lengths/s
    # Speed of the lowest point relative to the belt; a side view measures motion along the
    # ground line only (depth is invisible).
    speed = on_belt if dims == 3 else {
        k: np.abs(along(vel[j] - belt[:, None], axes[0])) for j, k in enumerate(LIMBS)}
    tip = {k: fp.feet[sl.stop - 1].T for k, sl in zip(LIMBS, per_limb, strict=True)}  # (F, dims)
    thresholds = speed_thresholds(body, params)  # the same for every limb and both passes
    speed_leg = {k: speed[k] / leg[k] for k in LIMBS}  # leg lengths/s

    def heights(ground, k):
        return ground.height_of(low_raw[k], low_across[k], k)

    # First, coarse supports (no refinement) only to refit the ground to the feet found down:
    # the first fit could only guess which samples were.
    coarse = replace(params, refine=False)
    stance_samples = {}
    for k in LIMBS:
        h = heights(ground, k)
        known = np.isfinite(h) & np.isfinite(speed[k])
        m = np.flatnonzero(stance_mask(h / leg[k], speed_leg[k], thresholds, known, fps, coarse))
        m = m[::max(1, len(m) // (5 * MAX_SAMPLES_PER_FOOT))]  # the fit thins them out anyway
        stance_samples[k] = (low_raw[k][m], low_across[k][m], np.zeros(len(m)))
    if all(len(v[0]) >= 3 for v in stance_samples.values()):
        ground = fit_ground_plane(stance_samples, up, mean_leg, select=False)

    # Where no digits' joint is tracked (a toe-less skeleton, one marker per hoof) the lowest
    # part of the foot is not seen, and the tip may rise while it is down (`contacts.roll`).
    glide = _glide(vel, belt, ground, leg) if dims == 3 else speed_leg  # along the ground
    limbs: dict[str, LimbSupport] = {}
    runs: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for k in LIMBS:
        h = heights(ground, k)
        s = speed[k]
        known = np.isfinite(h) & np.isfinite(s)
        measured = None if complete else np.isfinite(tip[k]).all(axis=1)
        bridge = partial(bridge_unknown, known=known, tip=tip[k], leg=leg[k], p=params, fps=fps)
        stance = bridge(stance_mask(h / leg[k], speed_leg[k], thresholds, known, fps, params,
                                measured, bridge,
                                glide[k] if roles[k].phalanx is None else None))
        stance = fill_non_steps(stance, known, tip[k], leg[k], belt, params, fps)
        names = [points.names[i] for i in foot_idx[k]]
        point = names[int(np.argmax(np.bincount(lowest[k][stance], minlength=len(names))))] \
            if stance.any() else names[-1]
        runs[k] = iv.runs(stance)
        td_t, lo_t = subframe_events(h, *runs[k], floor=params.refine_floor_leglen * leg[k],
                                     fps=fps)
        limbs[k] = LimbSupport(point=point, stance=iv.as_list(*runs[k]), unknown=_runs(~known),
                               height=h, speed=s, leg_length=leg[k], touchdown_t=td_t,
                               lift_off_t=lo_t)
    warnings: list[str] = [f"{k}: no support detected" for k in LIMBS if not limbs[k].stance]

    locomotion = mark_locomotion(limbs, runs, points, foot_idx, belt, params)
    point_kind, point_basis = _same_kind_of_point(limbs, lowest, foot_idx, roles, points,
                                                  locomotion)
    pattern, basis, fore, hind, w = judge_posture(limbs, locomotion, roles, fp,
                                             dict(zip(LIMBS, per_limb, strict=True)), ground,
                                             params, limb_map)
    warnings += w
    reason = pattern_reason(pattern, basis, limbs)
    if pattern == "unknown":
        warnings.append(f"posture unknown: {reason}")
    return Support(
        source=points.source, fps=fps, frames=points.n_frames, limbs=limbs, pattern=pattern,
        pattern_basis=basis, pattern_fore=fore, pattern_hind=hind, params=params, ground=ground,
        treadmill=treadmill, warnings=warnings, point_kind=point_kind, point_basis=point_basis,
        pattern_reason=reason,
    )


def _glide(vel: np.ndarray, belt: np.ndarray, ground: PlaneGround, leg: dict) -> dict:
    """Each limb's lowest point's speed along the ground (relative to the belt; leg lengths/s):
    its velocity less the part along the ground's normal."""
    normal = ground.normal / np.linalg.norm(ground.normal)
    v = vel - belt[:, None]  # (4, dims, F)
    flat = v - normal[None, :, None] * np.einsum("d,ldf->lf", normal, v)[:, None, :]
    return {k: norm(flat[j]) / leg[k] for j, k in enumerate(LIMBS)}


def pattern_reason(pattern: str, basis: str, limbs) -> str:
    """The posture's reason in words (JSON ``pattern_reason``), above all where it is unknown."""
    if basis == "user":
        return "set by the user (--pattern)"
    points = ", ".join(ls.point for ls in limbs.values())
    if "no_joint_above_extremity" in basis:
        return (f"one point per foot ({points}): a single marker cannot show which foot segments "
                "bear weight, so the posture is not judged; footfall timing, duty factors and "
                "gaits do not depend on it. Pass --pattern to set it (a horse: unguligrade)")
    if "no sustained locomotion" in basis:
        return ("no sustained locomotion to judge it on (standing, sitting or lying would mislead: "
                "a sitting dog's hock is on the floor); pass --pattern to set it")
    if pattern == "unknown":
        return f"the foot joints could not be judged ({basis}); pass --pattern to set it"
    return f"judged on the locomotion stance frames ({basis.replace('_', ' ')})"


KINDS = ("wrist", "phalanx", "extremity")  # carpus/tarsus, the digits' joint, the tip


def _same_kind_of_point(limbs, lowest, foot_idx, roles, points, locomotion):
    """The point each limb reports: the same kind on every limb (the kind most often lowest in
    the stance frames of locomotion, over all four limbs; all stance frames when there is no
    locomotion). A dog that sits has its hock on the floor: counted per limb over every
    stance, the hind limbs would report the hock while the fore report the paw tips."""
    total = dict.fromkeys(KINDS, 0)
    member_kind = {}
    for k, ls in limbs.items():
        r = roles[k]
        kinds = [kind for kind, i in zip(KINDS, (r.wrist, r.phalanx, r.extremity), strict=True)
                 if i is not None]
        member_kind[k] = kinds
        a, b = locomotion.get(k, (np.zeros(0, np.int64),) * 2)
        if not len(a):
            arr = np.asarray(ls.stance, np.int64).reshape(-1, 2)
            a, b = arr[:, 0], arr[:, 1]
        idx = iv.frames(np.asarray(a, np.int64), np.asarray(b, np.int64))
        counts = np.bincount(lowest[k][idx], minlength=len(kinds)) if len(idx) else \
            np.zeros(len(kinds), np.int64)
        for kind, c in zip(kinds, counts, strict=True):
            total[kind] += int(c)
    frames = sum(total.values())
    kind = max(KINDS, key=lambda x: (total[x], x == "extremity")) if frames else "extremity"
    share = total[kind] / frames if frames else None
    for k, ls in limbs.items():
        use = kind if kind in member_kind[k] else member_kind[k][-1]
        ls.point = points.names[foot_idx[k][member_kind[k].index(use)]]
    where = "locomotion stance" if any(len(v[0]) for v in locomotion.values()) else "stance"
    basis = (f"the {kind} is the lowest foot point in {100 * share:.0f}% of the {where} frames "
             "of the four limbs; every limb reports its own " + kind
             + " (detection itself follows the lowest foot point of each frame)"
             if share is not None else "no stance: the extremity by default")
    return kind, basis
