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
sustained locomotion only (a sitting dog's hock on the floor is not plantigrade).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.signal import savgol_filter

from .errors import MkmquadError
from .ground import PlaneGround, fit_ground_plane
from .limbs import LIMBS, LimbMap
from .points import Points

PATTERNS = ("plantigrade", "digitigrade", "unguligrade", "unknown")


class DetectionError(MkmquadError):
    """Support detection cannot run on these data or with these settings."""


@dataclass(frozen=True)
class SupportParams:
    """Detection settings; every length is a fraction of the limb's length."""

    height_enter_leglen: float = 0.05
    height_exit_leglen: float = 0.08
    speed_enter_leglen_s: float = 0.6
    speed_exit_leglen_s: float = 1.0
    #: The speed thresholds also scale with the body's own speed (fractions of it, frame by
    #: frame, smoothed over ``body_speed_window_s``): a stance paw that rolls at a dog's trot
    #: moves faster than a swinging hoof at a horse's walk. 0 disables the adaptation.
    speed_enter_body: float = 0.3
    speed_exit_body: float = 0.5
    body_speed_window_s: float = 0.5
    min_stance_s: float = 0.025
    min_swing_s: float = 0.025
    smooth_s: float = 0.04
    refine: bool = True
    #: Boundary refinement: a sample is at the contact level when within this many robust
    #: standard deviations of the stance heights (and at least ``refine_floor_leglen``).
    refine_sigma: float = 3.0
    refine_floor_leglen: float = 0.005
    #: Belt speed in the data's units per second, or None to detect an in-place motion.
    treadmill_speed: float | None = None
    #: A joint counts as down when under the enter height for this fraction of stance frames.
    posture_down_fraction: float = 0.5
    #: Sustained locomotion: a run of at least this many stance phases per limb ...
    locomotion_min_steps: int = 3
    #: ... each swing moving the foot at least this far (leg lengths, relative to the belt).
    locomotion_min_step_leglen: float = 0.15
    #: ... and each contact taking at most this fraction of its stride (standing is ~1).
    locomotion_max_duty: float = 0.85
    #: Unknown gaps up to this long inside a support are bridged when the foot did not move
    #: more than ``bridge_max_move_leglen`` across them.
    bridge_unknown_s: float = 0.15
    bridge_max_move_leglen: float = 0.05
    #: A "swing" that carries the foot less than this (leg lengths, relative to the belt) and
    #: is shorter than half the limb's median swing is a tracking artefact, not a step.
    min_step_leglen: float = 0.1
    #: Pose-estimation tracks (with a confidence) get a 3-sample median before anything else.
    despike: bool = True
    pattern_override: str | None = None

    def __post_init__(self):
        for name in ("height_enter_leglen", "height_exit_leglen", "speed_enter_leglen_s",
                     "speed_exit_leglen_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0 < v <= 10):
                raise DetectionError(f"{name} = {v} is out of range (0, 10]")
        if self.height_exit_leglen < self.height_enter_leglen:
            raise DetectionError("the exit height threshold must not be below the enter one")
        if self.speed_exit_leglen_s < self.speed_enter_leglen_s:
            raise DetectionError("the exit speed threshold must not be below the enter one")
        if self.min_stance_s < 0 or self.min_swing_s < 0 or self.smooth_s < 0:
            raise DetectionError("durations must not be negative")
        if self.pattern_override is not None and self.pattern_override not in PATTERNS[:3]:
            raise DetectionError(f"pattern must be one of {PATTERNS[:3]}")

    def with_heights(self, enter: float, exit_: float | None = None) -> SupportParams:
        ratio = self.height_exit_leglen / self.height_enter_leglen
        return replace(self, height_enter_leglen=enter, height_exit_leglen=exit_ or enter * ratio)

    def with_speeds(self, enter: float, exit_: float | None = None) -> SupportParams:
        """Fixed speed thresholds (the body-speed adaptation is switched off)."""
        ratio = self.speed_exit_leglen_s / self.speed_enter_leglen_s
        return replace(self, speed_enter_leglen_s=enter, speed_exit_leglen_s=exit_ or enter * ratio,
                       speed_enter_body=0.0, speed_exit_body=0.0)


@dataclass(frozen=True)
class FootRoles:
    """Which chain points are the wrist/ankle, the phalanx joint and the extremity."""

    wrist: int | None
    phalanx: int | None
    extremity: int
    basis: str  # names | position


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
                    "mean_stance_s": _mean_duration(v.stance, self.fps),
                    "duty_factor": v.duty_factor,
                    "leg_length": v.leg_length,
                    "contact_fraction": v.contact_fraction,
                    "locomotion_stance": [list(iv) for iv in v.locomotion_stance],
                }
                for k, v in self.limbs.items()
            },
            "warnings": self.warnings,
        }


def _mean_duration(intervals, fps) -> float | None:
    return float(np.mean([e - s for s, e in intervals]) / fps) if intervals else None


# --------------------------------------------------------------------------- roles

_PHALANX = re.compile(r"phalan|toe|digit|fetlock|pastern|mcp|mtp|finger|claw", re.I)
_WRIST = re.compile(r"wrist|carp|hand|ankle|hock|tars|foot|heel", re.I)


def foot_roles(chain: tuple[str, ...], fore: bool) -> FootRoles:
    """Wrist/ankle and phalanx joints of a leg chain (indices into ``chain``).

    Names decide where they speak (``*Hand``/``*Foot`` are the carpus/tarsus in BVH naming; a
    horse's fore "knee" is its carpus; "fetlock"/"toe"/"phalanx" the digits' joint). Otherwise a
    five-point chain is read as shoulder, elbow, wrist, phalanx, extremity; shorter chains have
    no phalanx joint.
    """
    n = len(chain)
    ext = n - 1
    wrist = phalanx = None
    for i in range(n - 2, 0, -1) if n > 1 else []:
        name = chain[i]
        if phalanx is None and wrist is None and _PHALANX.search(name):
            phalanx = i
        elif wrist is None and (_WRIST.search(name) or (fore and "knee" in name.lower())):
            wrist = i
    if wrist is not None or phalanx is not None:
        return FootRoles(wrist, phalanx, ext, "names")
    if n >= 5:
        return FootRoles(n - 3, n - 2, ext, "position")
    if n == 4:
        return FootRoles(n - 2, None, ext, "position")
    return FootRoles(None, None, ext, "position")


# --------------------------------------------------------------------------- detection


def detect_support(points: Points, limb_map: LimbMap,
                   params: SupportParams = SupportParams()) -> Support:
    """Support phases of every limb, the posture pattern and the evidence for both."""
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
        pos = _despike(pos)
    vel = {}
    for k in LIMBS:
        vel[k] = np.stack([_velocity(pos[:, i], fps, params.smooth_s) for i in foot_idx[k]], 1)
    raw_h = {k: pos[:, foot_idx[k]] @ up for k in LIMBS}  # (F, m)

    # Lowest foot point per frame (NaN-aware), for the ground fit.
    lowest = {k: _lowest(raw_h[k]) for k in LIMBS}
    low_pos = {k: _pick(pos[:, foot_idx[k]], lowest[k]) for k in LIMBS}
    low_speed = {k: np.linalg.norm(_pick(vel[k], lowest[k]), axis=-1) for k in LIMBS}
    ground = fit_ground_plane({k: (low_pos[k], low_speed[k]) for k in LIMBS}, up, mean_leg)
    belt, treadmill = _belt_velocity(points, limb_map, ground, low_pos, low_speed, vel,
                                     lowest, leg, params)
    body = _body_speed(points, limb_map, ground, belt, params) / mean_leg  # leg lengths/s

    def one_pass(ground) -> dict[str, LimbSupport]:
        out = {}
        for k in LIMBS:
            heights = ground.height(pos[:, foot_idx[k]], k)  # (F, m) above the contact level
            rel_vel = vel[k] - belt
            if points.dims == 2:
                # A side view measures motion along the ground line only (depth is invisible).
                speeds = np.abs(ground.along(rel_vel)[..., 0])
            else:
                speeds = np.linalg.norm(rel_vel, axis=-1)
            h = _pick(heights, lowest[k])
            s = _pick(speeds, lowest[k])
            known = np.isfinite(h) & np.isfinite(s)
            stance = _stance(h / leg[k], s / leg[k], body, known, fps, params)
            tip = pos[:, foot_idx[k][-1]] / leg[k]
            stance = _bridge_unknown(stance, known, tip, params, fps)
            stance = _fill_non_steps(stance, known, tip, belt / leg[k], params, fps)
            names = [points.names[i] for i in foot_idx[k]]
            point = names[int(np.argmax(np.bincount(lowest[k][stance], minlength=len(names))))] \
                if stance.any() else names[-1]
            out[k] = LimbSupport(point=point, stance=_runs(stance), unknown=_runs(~known),
                                 height=h, speed=s, leg_length=leg[k])
        return out

    limbs = one_pass(ground)
    # Second pass: the ground refitted to the feet actually found in support (the first fit can
    # only guess which samples are down).
    masks = {k: _mask(limbs[k].stance, points.n_frames) for k in LIMBS}
    if all(m.sum() >= 3 for m in masks.values()):
        ground = fit_ground_plane({k: (low_pos[k][masks[k]], np.zeros(int(masks[k].sum())))
                                   for k in LIMBS}, up, mean_leg, select=False)
        limbs = one_pass(ground)
    warnings: list[str] = [f"{k}: no support detected" for k in LIMBS if not limbs[k].stance]

    _mark_locomotion(limbs, points, foot_idx, belt, params)
    pattern, basis, fore, hind, w = _posture(limbs, roles, foot_idx, pos, ground, params,
                                             limb_map, points.index)
    warnings += w
    return Support(
        source=points.source, fps=fps, frames=points.n_frames, limbs=limbs, pattern=pattern,
        pattern_basis=basis, pattern_fore=fore, pattern_hind=hind, params=params, ground=ground,
        treadmill=treadmill, warnings=warnings,
    )


def _despike(pos: np.ndarray) -> np.ndarray:
    """Three-sample running median per coordinate: pose estimators jump for a single frame
    (a hoof taken for its neighbour), which would read as a burst of speed. NaNs stay NaN."""
    from scipy.ndimage import median_filter

    out = pos.copy()
    finite = np.isfinite(pos)
    filled = np.where(finite, pos, 0.0)
    med = median_filter(filled, size=(3, 1, 1), mode="nearest")
    # only where the three samples are all known
    ok = finite & np.roll(finite, 1, 0) & np.roll(finite, -1, 0)
    out[ok] = med[ok]
    return out


def _velocity(p: np.ndarray, fps: float, smooth_s: float) -> np.ndarray:
    """Savitzky-Golay derivative (units/s) of (F, dims) positions, NaNs bridged then restored."""
    n = len(p)
    ok = np.isfinite(p).all(axis=1)
    out = np.full(p.shape, np.nan)
    if ok.sum() < 3:
        return out
    filled = p.copy()
    if not ok.all():
        t = np.arange(n)
        for d in range(p.shape[1]):
            filled[:, d] = np.interp(t, t[ok], p[ok, d])
    window = max(3, int(round(smooth_s * fps)) | 1)
    window = min(window, n if n % 2 else n - 1)
    if window < 3:
        out[1:] = np.diff(filled, axis=0) * fps
        out[0] = out[1]
    else:
        out = savgol_filter(filled, window, 2, deriv=1, delta=1.0 / fps, axis=0)
    out[~ok] = np.nan
    return out


def _lowest(h: np.ndarray) -> np.ndarray:
    """Index of the lowest finite column per row (0 where the whole row is missing)."""
    filled = np.where(np.isfinite(h), h, np.inf)
    return np.argmin(filled, axis=1)


def _pick(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``a[f, idx[f]]`` for (F, m, ...) arrays."""
    return np.take_along_axis(a, idx.reshape((-1, 1) + (1,) * (a.ndim - 2)), axis=1)[:, 0]


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    padded = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _hysteresis(enter: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """True from the first ``enter`` of each run of ``keep`` to the run's end (vectorized)."""
    keep = keep | enter
    n = len(keep)
    starts = np.flatnonzero(keep & ~np.concatenate([[False], keep[:-1]]))
    run_id = np.cumsum(keep & ~np.concatenate([[False], keep[:-1]])) - 1
    idx = np.arange(n)
    first_enter = np.full(len(starts), n)
    hits = np.flatnonzero(enter)
    if len(hits):
        np.minimum.at(first_enter, run_id[hits], hits)
    out = keep.copy()
    out[keep] = idx[keep] >= first_enter[run_id[keep]]
    return out


def speed_thresholds(body: np.ndarray, p: SupportParams) -> tuple[np.ndarray, np.ndarray]:
    """Enter and exit speed thresholds per frame (leg lengths/s) for a body speed (same unit)."""
    body = np.nan_to_num(body, nan=0.0)
    return (np.maximum(p.speed_enter_leglen_s, p.speed_enter_body * body),
            np.maximum(p.speed_exit_leglen_s, p.speed_exit_body * body))


def _stance(h: np.ndarray, s: np.ndarray, body: np.ndarray, known: np.ndarray, fps: float,
            p: SupportParams) -> np.ndarray:
    """Stance mask from normalized height (leg lengths) and speed (leg lengths/s)."""
    s_enter, s_exit = speed_thresholds(body, p)
    with np.errstate(invalid="ignore"):
        enter = known & (h < p.height_enter_leglen) & (s < s_enter)
        keep = known & (h < p.height_exit_leglen) & (s < s_exit)
    stance = _hysteresis(enter, keep)
    min_swing = int(np.ceil(p.min_swing_s * fps))
    # Close short gaps first, so that a contact split by one noisy sample is refined as one.
    stance = _fill_short(stance, ~stance & known, min_swing)
    if p.refine and stance.any():
        stance = _refine(stance, h, s, s_exit, known, p)
    stance = _fill_short(stance, ~stance & known, min_swing)
    stance = _drop_short(stance, int(np.ceil(p.min_stance_s * fps)))
    return stance & known


def _refine(stance: np.ndarray, h: np.ndarray, s: np.ndarray, s_exit: np.ndarray,
            known: np.ndarray, p: SupportParams) -> np.ndarray:
    """Move each contact's ends to where the foot reaches or leaves its level, within noise.

    Threshold detection is late at touchdown and lift-off (the foot is down but not yet slow,
    or already lifting but still low). During one contact the foot's height scatters about its
    level (marker noise, a paw rolling over its tip), so each contact is trimmed where the foot
    is above ``level + band`` and grown into neighbouring samples below it that are not fast,
    with level and band measured on that contact alone.
    """
    out = np.zeros_like(stance)
    runs = _runs(stance)
    n = len(stance)
    floor = p.refine_floor_leglen
    for r, (a, b) in enumerate(runs):
        lo, hi = a, b
        top = np.inf
        for _ in range(4):  # the first estimate is widened by the late, lifting samples
            hr = h[lo:hi]
            hr = hr[np.isfinite(hr)]
            if not len(hr):
                break
            level = np.median(hr)
            sigma = 1.4826 * np.median(np.abs(hr - level))
            new_top = level + max(p.refine_sigma * sigma, floor)
            if new_top >= top:
                break
            top = new_top
            while lo < hi and not h[lo] <= top:
                lo += 1
            while hi > lo and not h[hi - 1] <= top:
                hi -= 1
        if hi <= lo or not np.isfinite(top):  # the foot never settles: keep it as detected
            lo, hi = a, b
            continue_growing = False
        else:
            continue_growing = True
        prev_end = runs[r - 1][1] if r else 0
        next_start = runs[r + 1][0] if r + 1 < len(runs) else n
        while continue_growing and lo > prev_end and known[lo - 1] and h[lo - 1] <= top \
                and s[lo - 1] < s_exit[lo - 1]:
            lo -= 1
        while continue_growing and hi < next_start and known[hi] and h[hi] <= top \
                and s[hi] < s_exit[hi]:
            hi += 1
        out[lo:hi] = True
    return out


def _mask(intervals, n: int) -> np.ndarray:
    m = np.zeros(n, bool)
    for a, b in intervals:
        m[a:b] = True
    return m


def _bridge_unknown(stance: np.ndarray, known: np.ndarray, pos_leglen: np.ndarray,
                    p: SupportParams, fps: float) -> np.ndarray:
    """A short unknown gap inside one support (the foot's extremity in the same place on both
    sides) does not split it: the support runs through, and the gap is still listed as unknown."""
    max_gap = max(2, int(round(p.bridge_unknown_s * fps)))
    out = stance.copy()
    for a, b in _runs(~known):
        if 0 < a and b < len(stance) and b - a <= max_gap and stance[a - 1] and stance[b]:
            if np.linalg.norm(pos_leglen[b] - pos_leglen[a - 1]) <= p.bridge_max_move_leglen:
                out[a:b] = True
    return out


def _fill_non_steps(stance: np.ndarray, known: np.ndarray, tip_leglen: np.ndarray,
                    belt_leglen: np.ndarray, p: SupportParams, fps: float) -> np.ndarray:
    """Merge supports separated by a brief 'swing' that did not carry the foot anywhere."""
    runs = _runs(stance)
    if len(runs) < 3:
        return stance
    gaps = [(b, a2) for (_, b), (a2, _) in zip(runs, runs[1:], strict=False)]
    median_swing = np.median([b - a for a, b in gaps])
    out = stance.copy()
    for (a0, b0), (a1, b1) in zip(runs, runs[1:], strict=False):
        if a1 - b0 >= 0.5 * median_swing:
            continue
        with np.errstate(all="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                before = np.nanmedian(tip_leglen[max(a0, b0 - 3):b0], axis=0)
                after = np.nanmedian(tip_leglen[a1:min(b1, a1 + 3)], axis=0)
        moved = after - before - belt_leglen * ((a1 - b0) / fps)
        if np.all(np.isfinite(moved)) and np.linalg.norm(moved) < p.min_step_leglen:
            out[b0:a1] = True
    return out & (known | out)


def _fill_short(stance: np.ndarray, gaps_ok: np.ndarray, min_len: int) -> np.ndarray:
    """Close swings shorter than ``min_len`` frames between two stances."""
    if min_len <= 1:
        return stance
    out = stance.copy()
    for a, b in _runs(~stance):
        if 0 < a and b < len(stance) and b - a < min_len and gaps_ok[a:b].all():
            out[a:b] = True
    return out


def _drop_short(stance: np.ndarray, min_len: int) -> np.ndarray:
    if min_len <= 1:
        return stance
    out = stance.copy()
    for a, b in _runs(stance):
        if b - a < min_len:
            out[a:b] = False
    return out


# --------------------------------------------------------------------------- treadmill


def _body_axis(points: Points, limb_map: LimbMap, ground: PlaneGround) -> np.ndarray:
    """Unit forward vector (hind girdle to fore girdle), in the ground's horizontal plane."""
    fore = [points.index[limb_map.limbs[k].chain[0]] for k in ("LF", "RF")]
    hind = [points.index[limb_map.limbs[k].chain[0]] for k in ("LH", "RH")]
    d = np.nanmean(points.positions[:, fore], axis=1) - np.nanmean(points.positions[:, hind], 1)
    d = d[np.isfinite(d).all(axis=1)]
    if not len(d):
        return np.zeros(points.dims)
    v = np.median(d, axis=0)
    v = v - (v @ ground.up) * ground.up
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _belt_velocity(points, limb_map, ground, low_pos, low_speed, vel, lowest, leg, params):
    """Velocity to subtract from foot velocities: the belt's, or zero over ground."""
    dims = points.dims
    forward = _body_axis(points, limb_map, ground)
    mean_leg = float(np.mean(list(leg.values())))
    if params.treadmill_speed is not None:
        if not np.any(forward):
            raise DetectionError("cannot tell the direction of travel for --treadmill",
                                 points.source)
        belt = -abs(params.treadmill_speed) * forward
        return belt, {"mode": "given", "belt_speed": abs(params.treadmill_speed)}
    # In place: the girdles do not travel while the feet cycle.
    roots = [points.index[limb_map.limbs[k].chain[0]] for k in LIMBS]
    centre = np.nanmean(points.positions[:, roots], axis=1)
    ok = np.isfinite(centre).all(axis=1)
    travel = 0.0
    if ok.sum() > 1:
        c = centre[ok]
        travel = float(np.linalg.norm(ground.along(c[-1] - c[0])))
    duration = points.duration_s
    if travel > 0.5 * mean_leg or not np.any(forward):
        return np.zeros(dims), {"mode": "ground", "travel": travel}
    # Stance feet move backwards at the belt speed: the median forward velocity of low feet.
    samples = []
    for k in LIMBS:
        v = _pick(vel[k], lowest[k]) @ forward
        h = low_pos[k] @ ground.up
        finite = np.isfinite(v) & np.isfinite(h)
        if finite.sum() < 3:
            continue
        low = h[finite] <= np.quantile(h[finite], 0.5)
        samples.append(v[finite][low])
    if not samples:
        return np.zeros(dims), {"mode": "ground", "travel": travel}
    v_belt = float(np.median(np.concatenate(samples)))
    if abs(v_belt) < 0.3 * mean_leg:
        return np.zeros(dims), {"mode": "in_place_still", "travel": travel}
    return v_belt * forward, {"mode": "detected", "belt_speed": abs(v_belt), "travel": travel,
                              "duration_s": duration}


def _body_speed(points, limb_map, ground, belt, params) -> np.ndarray:
    """Speed of the girdles' centre over the ground (relative to the belt), smoothed over about a
    stride, in the data's units per second; NaN where it cannot be measured."""
    roots = [points.index[limb_map.limbs[k].chain[0]] for k in LIMBS]
    centre = np.nanmean(points.positions[:, roots], axis=1)
    v = _velocity(centre, points.fps, params.smooth_s) - belt
    if points.dims == 2:
        speed = np.abs(ground.along(v)[..., 0])
    else:
        speed = np.linalg.norm(ground.along(v), axis=-1)
    window = max(1, int(round(params.body_speed_window_s * points.fps)))
    if window > 1 and np.isfinite(speed).any():
        from scipy.ndimage import uniform_filter1d

        filled = np.where(np.isfinite(speed), speed, np.nanmedian(speed))
        speed = uniform_filter1d(filled, window, mode="nearest")
    return speed


# --------------------------------------------------------------------------- posture


def _mark_locomotion(limbs, points, foot_idx, belt, params) -> None:
    """Stance phases of sustained locomotion: runs of regular steps that really move the foot.

    A stance belongs to locomotion when the foot then steps (moves at least
    ``locomotion_min_step_leglen`` to its next footprint, relative to the belt), the contact is
    no longer than twice the median contact of its run and takes at most ``locomotion_max_duty``
    of its stride (standing, sitting and lying fail these), in a run of at least
    ``locomotion_min_steps`` such stances.
    """
    fps = points.fps
    for k, ls in limbs.items():
        ext = points.positions[:, foot_idx[k][-1]]
        iv = ls.stance
        n = len(iv)
        if n < params.locomotion_min_steps:
            ls.locomotion_stance = []
            continue
        dur = np.array([b - a for a, b in iv], float)
        stepped = np.zeros(n, bool)
        duty_ok = np.zeros(n, bool)
        with np.errstate(all="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                prints = np.array([np.nanmedian(ext[a:b], axis=0) for a, b in iv])
        for i in range(n - 1):
            moved = prints[i + 1] - prints[i] - belt * ((iv[i + 1][0] - iv[i][0]) / fps)
            stepped[i] = np.linalg.norm(moved) >= params.locomotion_min_step_leglen * ls.leg_length
            duty_ok[i] = dur[i] <= params.locomotion_max_duty * (iv[i + 1][0] - iv[i][0])
        # The last contact closes the run of the step before it.
        stepped[-1], duty_ok[-1] = stepped[-2], dur[-1] <= 2 * np.median(dur)
        candidate = stepped & duty_ok
        member = np.zeros(n, bool)
        for a, b in _runs(candidate):
            run_med = np.median(dur[a:b])
            regular = candidate.copy()
            regular[a:b] &= dur[a:b] <= 2 * run_med
            for c, d in _runs(regular[a:b]):
                if d - c >= params.locomotion_min_steps:
                    member[a + c:a + d] = True
        ls.locomotion_stance = [v for v, m in zip(iv, member, strict=True) if m]


def _posture(limbs, roles, foot_idx, pos, ground, params, limb_map, index):
    warnings = []
    h_thr = params.height_enter_leglen
    per_pair = {}
    basis_pair = {}
    for pair, ks in (("fore", ("LF", "RF")), ("hind", ("LH", "RH"))):
        down = {"wrist": [], "phalanx": []}
        basis = None
        frames_total = 0
        for k in ks:
            ls = limbs[k]
            r = roles[k]
            chain = limb_map.limbs[k].chain
            mask = np.zeros(len(ls.height), bool)
            for a, b in ls.locomotion_stance:
                mask[a:b] = True
            frames_total += int(mask.sum())
            for role in ("wrist", "phalanx"):
                idx = getattr(r, role)
                if idx is None:
                    continue
                h = ground.height(pos[:, index[chain[idx]]], k)
                hs = h[mask] / ls.leg_length
                hs = hs[np.isfinite(hs)]
                if len(hs):
                    frac = float(np.mean(hs < h_thr))
                    ls.contact_fraction[chain[idx]] = frac
                    down[role].append(frac)
            ext = foot_idx[k][-1]
            he = ground.height(pos[:, ext], k)[mask] / ls.leg_length
            he = he[np.isfinite(he)]
            if len(he):
                ls.contact_fraction[chain[-1]] = float(np.mean(he < h_thr))
        r0 = roles[ks[0]]
        if frames_total == 0:
            per_pair[pair], basis_pair[pair] = "unknown", "no sustained locomotion"
            continue
        wrist_down = _mean_or_none(down["wrist"])
        phal_down = _mean_or_none(down["phalanx"])
        f = params.posture_down_fraction
        if r0.phalanx is not None and phal_down is not None:
            basis = "wrist_and_phalanx"
            if wrist_down is not None and wrist_down >= f and phal_down >= f:
                per_pair[pair] = "plantigrade"
            elif phal_down >= f:
                per_pair[pair] = "digitigrade"
            else:
                per_pair[pair] = "unguligrade"
        elif r0.wrist is not None and wrist_down is not None:
            basis = "extremity_as_digits"
            per_pair[pair] = "plantigrade" if wrist_down >= f else "digitigrade"
        else:
            basis = "no_joint_above_extremity"
            per_pair[pair] = "unknown"
        basis_pair[pair] = basis
    fore, hind = per_pair["fore"], per_pair["hind"]
    if params.pattern_override:
        return params.pattern_override, "user", fore, hind, warnings
    known = [p for p in (fore, hind) if p != "unknown"]
    if not known:
        reason = basis_pair["fore"] if basis_pair["fore"] == basis_pair["hind"] else (
            f"{basis_pair['fore']} / {basis_pair['hind']}")
        return "unknown", reason, fore, hind, warnings
    if len(known) == 2 and fore != hind:
        warnings.append(f"fore legs look {fore}, hind legs {hind}: the pattern is taken from the "
                        "hind legs (pass --pattern to choose)")
        return hind, basis_pair["hind"], fore, hind, warnings
    pair = "fore" if fore != "unknown" else "hind"
    return known[0], basis_pair[pair], fore, hind, warnings


def _mean_or_none(v):
    return float(np.mean(v)) if v else None



# --------------------------------------------------------------------------- semi-automatic


def _otsu(values: np.ndarray, bins: int = 128) -> float:
    """Otsu's threshold: the split of a histogram that maximizes the between-class variance."""
    hist, edges = np.histogram(values, bins=bins)
    centres = (edges[:-1] + edges[1:]) / 2
    w0 = np.cumsum(hist)
    w1 = w0[-1] - w0
    m0 = np.cumsum(hist * centres)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu0 = m0 / w0
        mu1 = (m0[-1] - m0) / w1
        between = w0 * w1 * (mu0 - mu1) ** 2
    between[~np.isfinite(between)] = -1
    return float(centres[int(np.argmax(between))])


def propose_thresholds(support: Support) -> tuple[SupportParams, dict]:
    """MKM's semi-automatic step: thresholds read off the distributions of foot speed and height.

    Foot speed is bimodal (feet at rest, feet swinging): Otsu's split of log speed gives the
    speed threshold. Among the slow samples (mostly feet at rest), the heights scatter about the
    contact level: the height threshold sits four robust standard deviations above their median
    (at least 1% of the leg length). Exit thresholds keep the default hysteresis ratios.
    Returns the proposal and a report of what was chosen and why.
    """
    h, s = [], []
    for ls in support.limbs.values():
        ok = np.isfinite(ls.height) & np.isfinite(ls.speed)
        h.append(ls.height[ok] / ls.leg_length)
        s.append(ls.speed[ok] / ls.leg_length)
    h, s = np.concatenate(h), np.concatenate(s)
    base = support.params
    if len(s) < 10:
        return base, {"chosen": False, "reason": "too few samples"}
    log_s = np.log10(s + 0.05)
    split = 10 ** _otsu(log_s) - 0.05
    speed_enter = float(np.clip(split, 0.1, 5.0))
    slow = h[s < speed_enter]
    med = float(np.median(slow)) if len(slow) else 0.0
    mad = float(1.4826 * np.median(np.abs(slow - med))) if len(slow) else 0.0
    height_enter = float(np.clip(med + 4 * mad, 0.01, 0.25))
    params = base.with_speeds(speed_enter).with_heights(height_enter)
    report = {
        "chosen": True,
        "speed_enter_leglen_s": params.speed_enter_leglen_s,
        "speed_exit_leglen_s": params.speed_exit_leglen_s,
        "height_enter_leglen": params.height_enter_leglen,
        "height_exit_leglen": params.height_exit_leglen,
        "how": "speed: Otsu split of log foot speed; height: median + 4 robust SD of the heights "
               "of slow samples",
    }
    return params, report
