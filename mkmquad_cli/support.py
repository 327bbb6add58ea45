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
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np
from scipy.signal import savgol_coeffs, savgol_filter

from . import intervals as iv
from .errors import MkmquadError
from .foot_points import BLOCK_FRAMES, along, choose, norm
from .foot_points import gather as gather_feet
from .foot_points import lowest as lowest_row
from .ground import MAX_SAMPLES_PER_FOOT, PlaneGround, dot, fit_ground_plane, horizontal_axes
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
    #: Touchdown moves to the impact (where the fall stops) when that kink in the height
    #: exceeds this (leg lengths per frame²).
    impact_min_leglen: float = 0.004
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
                    "mean_stance_s": mean_duration_s(v.stance, self.fps),
                    "duty_factor": v.duty_factor,
                    "leg_length": v.leg_length,
                    "contact_fraction": v.contact_fraction,
                    "locomotion_stance": [list(iv) for iv in v.locomotion_stance],
                }
                for k, v in self.limbs.items()
            },
            "warnings": self.warnings,
        }


def mean_duration_s(intervals, fps) -> float | None:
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
        pos = _despike(pos, points.confidence)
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
    vel = _picked_velocity(fp.feet, columns, picked, fps, params.smooth_s, complete)
    low_vel = {k: vel[j].T for j, k in enumerate(LIMBS)}  # (F, dims) views of the (dims, F) rows
    low_raw = dict(zip(LIMBS, picked_h, strict=True))
    low_across = {k: np.matmul(axes, picked[j]).T for j, k in enumerate(LIMBS)}  # (F, dims - 1)
    low_speed = dict(zip(LIMBS, norm(vel), strict=True))
    centre = fp.centre().T
    # The belt first (it needs the up axis only): on a treadmill or in place a foot is slow,
    # for the ground fit, where it stands on the belt, not where it turns back in the air.
    level = PlaneGround(up, axes, np.zeros(len(axes)), dict.fromkeys(LIMBS, 0.0), 0.0)
    belt, treadmill = _belt_velocity(points, limb_map, level, low_raw, low_vel, leg, params,
                                     centre)
    on_belt = low_speed if not np.any(belt) else dict(zip(LIMBS, norm(vel - belt[:, None]),
                                                          strict=True))
    ground = fit_ground_plane({k: (low_raw[k], low_across[k], on_belt[k]) for k in LIMBS}, up,
                              mean_leg, in_place=treadmill["mode"] != "ground")
    body = _body_speed(points, centre, ground, belt, params) / mean_leg  # leg lengths/s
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
        m = np.flatnonzero(_stance(h / leg[k], speed_leg[k], thresholds, known, fps, coarse))
        m = m[::max(1, len(m) // (5 * MAX_SAMPLES_PER_FOOT))]  # the fit thins them out anyway
        stance_samples[k] = (low_raw[k][m], low_across[k][m], np.zeros(len(m)))
    if all(len(v[0]) >= 3 for v in stance_samples.values()):
        ground = fit_ground_plane(stance_samples, up, mean_leg, select=False)

    limbs: dict[str, LimbSupport] = {}
    runs: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for k in LIMBS:
        h = heights(ground, k)
        s = speed[k]
        known = np.isfinite(h) & np.isfinite(s)
        measured = None if complete else np.isfinite(tip[k]).all(axis=1)
        bridge = partial(_bridge_unknown, known=known, tip=tip[k], leg=leg[k], p=params, fps=fps)
        stance = bridge(_stance(h / leg[k], speed_leg[k], thresholds, known, fps, params,
                                measured, bridge))
        stance = _fill_non_steps(stance, known, tip[k], leg[k], belt, params, fps)
        names = [points.names[i] for i in foot_idx[k]]
        point = names[int(np.argmax(np.bincount(lowest[k][stance], minlength=len(names))))] \
            if stance.any() else names[-1]
        runs[k] = iv.runs(stance)
        limbs[k] = LimbSupport(point=point, stance=iv.as_list(*runs[k]), unknown=_runs(~known),
                               height=h, speed=s, leg_length=leg[k])
    warnings: list[str] = [f"{k}: no support detected" for k in LIMBS if not limbs[k].stance]

    locomotion = _mark_locomotion(limbs, runs, points, foot_idx, belt, params)
    pattern, basis, fore, hind, w = _posture(limbs, locomotion, roles, fp,
                                             dict(zip(LIMBS, per_limb, strict=True)), ground,
                                             params, limb_map)
    warnings += w
    return Support(
        source=points.source, fps=fps, frames=points.n_frames, limbs=limbs, pattern=pattern,
        pattern_basis=basis, pattern_fore=fore, pattern_hind=hind, params=params, ground=ground,
        treadmill=treadmill, warnings=warnings,
    )


def _despike(pos: np.ndarray, conf: np.ndarray) -> np.ndarray:
    """Three-sample running median per coordinate: pose estimators jump for a single frame
    (a hoof taken for its neighbour), which would read as a burst of speed. NaNs stay NaN,
    and a sample clearly surer than both its neighbours (a keyframe between filled samples)
    is theirs to follow, not to be replaced by them."""
    from scipy.ndimage import median_filter

    out = pos.copy()
    finite = np.isfinite(pos)
    filled = np.where(finite, pos, 0.0)
    med = median_filter(filled, size=(3, 1, 1), mode="nearest")
    # only where the three samples are all known
    ok = finite & np.roll(finite, 1, 0) & np.roll(finite, -1, 0)
    c = np.nan_to_num(conf)
    neighbours = np.maximum(np.roll(c, 1, 0), np.roll(c, -1, 0))
    ok &= ~(c >= neighbours + 0.05)[:, :, None]
    out[ok] = med[ok]
    return out


def _velocity(p: np.ndarray, fps: float, smooth_s: float) -> np.ndarray:
    """Savitzky-Golay derivative (units/s) of (F, columns) positions, column by column: gaps
    are bridged by interpolation for the filter, then restored as NaN."""
    return _velocity_rows(p.T, fps, smooth_s).T


def _velocity_rows(p: np.ndarray, fps: float, smooth_s: float) -> np.ndarray:
    """`_velocity` of (rows, F) series, row by row (contiguous rows: the fast layout)."""
    n = p.shape[-1]
    if n < 3:
        return np.full(p.shape, np.nan)
    gaps = ~np.isfinite(p.sum(axis=-1))  # a row with any gap (NaN-propagating sum)
    filled = np.array(p) if gaps.any() else np.ascontiguousarray(p)  # (gaps filled in a copy)
    if gaps.any():
        t = np.arange(n)
        for c in np.flatnonzero(gaps):
            ok = np.isfinite(p[c])
            if ok.sum() >= 2:
                filled[c] = np.interp(t, t[ok], p[c, ok])
    window = max(3, int(round(smooth_s * fps)) | 1)
    window = min(window, n if n % 2 else n - 1)
    if window == 3:  # Savitzky-Golay (3, 2) is the central difference: no filter call needed
        out = np.empty(p.shape)
        np.subtract(filled[:, 2:], filled[:, :-2], out=out[:, 1:-1])
        out[:, 1:-1] *= fps / 2
        out[:, 0] = (-3 * filled[:, 0] + 4 * filled[:, 1] - filled[:, 2]) * (fps / 2)
        out[:, -1] = (3 * filled[:, -1] - 4 * filled[:, -2] + filled[:, -3]) * (fps / 2)
    else:
        out = savgol_filter(filled, window, 2, deriv=1, delta=1.0 / fps, axis=-1)
    if gaps.any():
        out[gaps] = np.where(np.isfinite(p[gaps]), out[gaps], np.nan)
    return out


def _picked_velocity(coords: np.ndarray, columns: np.ndarray, picked: np.ndarray, fps: float,
                     smooth_s: float, complete: bool | None = None) -> np.ndarray:
    """``_velocity`` of every point of ``coords`` (M, dims, F), taken at ``columns`` (c, F):
    the velocity of the point chosen in each frame (each foot's lowest), (c, dims, F).
    ``picked`` (c, dims, F) holds the chosen points' coordinates; ``complete``: whether
    ``coords`` has no gap (checked here when not given).

    The Savitzky-Golay derivative is a fixed linear filter inside the signal, so on complete
    data it runs on the chosen series themselves, and only the few frames where the choice
    changes within the filter's window are redone from the points they need (an hour of
    capture would otherwise filter every foot point in full); the edges, where the filter fits
    its end windows, and data with gaps take the full path."""
    m, dims, n = coords.shape
    window = min(max(3, int(round(smooth_s * fps)) | 1), n if n % 2 else n - 1)
    half = window // 2
    if complete is None:
        complete = bool(np.isfinite(coords.sum()))

    def filtered(part):  # (M, dims, f) -> the full filter of every point, same shape
        return _velocity_rows(part.reshape(m * dims, -1), fps, smooth_s).reshape(part.shape)

    def chosen_of(full, cols):  # (M, dims, f), (c, f) -> (c, dims, f)
        return np.moveaxis(full[cols, :, np.arange(cols.shape[1])], 1, 2)

    if n < 2 * window or not complete:
        return np.ascontiguousarray(chosen_of(filtered(coords), columns))
    coeffs = savgol_coeffs(window, 2, deriv=1, delta=1.0 / fps, use="dot")
    # the centre tap of a derivative is zero (lstsq leaves ~1e-15 there: a whole pass for it)
    taps = [i for i in range(window) if abs(coeffs[i]) > 1e-9 * np.abs(coeffs).max()]
    inner = n - 2 * half
    out = np.empty(picked.shape)
    body = out[..., half:n - half]
    term = np.empty(picked.shape[:-1] + (min(inner, BLOCK_FRAMES),))
    for a in range(0, inner, BLOCK_FRAMES):  # block by block: the term stays in cache
        b = min(a + BLOCK_FRAMES, inner)
        part, t = body[..., a:b], term[..., :b - a]
        np.multiply(picked[..., taps[0] + a:taps[0] + b], coeffs[taps[0]], out=part)
        for i in taps[1:]:
            part += np.multiply(picked[..., i + a:i + b], coeffs[i], out=t)
    chosen = columns[:, half:n - half]  # (c, inner)
    mixed = np.zeros(chosen.shape, bool)
    for i in taps:
        mixed |= columns[:, i:i + inner] != chosen
    j, f = np.divmod(np.flatnonzero(mixed), inner)  # (flat: faster than nonzero's pairs)
    col = chosen[j, f]
    exact = np.zeros((len(f), dims))
    for i in taps:
        exact += coords[col, :, f + i] * coeffs[i]
    body[j, :, f] = exact
    for edge in (slice(0, window), slice(n - window, n)):  # the filter's own end fits
        ends = chosen_of(filtered(coords[..., edge]), columns[:, edge])  # (c, dims, window)
        keep = slice(0, half) if edge.start == 0 else slice(window - half, window)
        out[..., edge][..., keep] = ends[..., keep]
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    return iv.run_list(mask)


_hysteresis = iv.hysteresis


def speed_thresholds(body: np.ndarray, p: SupportParams) -> tuple[np.ndarray, np.ndarray]:
    """Enter and exit speed thresholds per frame (leg lengths/s) for a body speed (same unit)."""
    body = np.nan_to_num(body, nan=0.0)
    return (np.maximum(p.speed_enter_leglen_s, p.speed_enter_body * body),
            np.maximum(p.speed_exit_leglen_s, p.speed_exit_body * body))


def _stance(h: np.ndarray, s: np.ndarray, thresholds: tuple[np.ndarray, np.ndarray],
            known: np.ndarray, fps: float, p: SupportParams,
            measured: np.ndarray | None = None,
            bridge: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """Stance mask from normalized height (leg lengths) and speed (leg lengths/s), with the
    enter and exit speed thresholds of every frame (`speed_thresholds`); ``measured``: frames
    where the foot's extremity itself has a sample (None: all); ``bridge``: joins the parts of
    one support split by unknown samples (`_bridge_unknown`), so that it is refined as one."""
    s_enter, s_exit = thresholds
    # (an unknown sample, NaN, compares False: never enters nor keeps)
    enter = (h < p.height_enter_leglen) & (s < s_enter)
    keep = (h < p.height_exit_leglen) & (s < s_exit)
    stance = _hysteresis(enter, keep)
    min_swing = int(np.ceil(p.min_swing_s * fps))
    # Close short gaps first, so that a contact split by one noisy sample is refined as one.
    stance = iv.fill_gaps(stance, known, min_swing - 1)
    if p.refine and stance.any():
        stance = _refine(stance if bridge is None else bridge(stance), h, s, s_exit, known, p,
                         measured)
    stance = iv.fill_gaps(stance, known, min_swing - 1)
    stance = iv.drop_short(stance, int(np.ceil(p.min_stance_s * fps)))
    return stance & known


def _refine(stance: np.ndarray, h: np.ndarray, s: np.ndarray, s_exit: np.ndarray,
            known: np.ndarray, p: SupportParams, measured: np.ndarray | None = None
            ) -> np.ndarray:
    """Move each contact's ends to where the foot reaches or leaves its level, within noise.

    Threshold detection is late at touchdown and lift-off (the foot is down but not yet slow,
    or already lifting but still low). During one contact the foot's height scatters about its
    level (marker noise, a paw rolling over its tip), so each contact is trimmed where the foot
    is above ``level + band`` and grown into neighbouring samples below it that are not fast,
    with level and band measured on that contact alone (all contacts at once).
    """
    n = len(stance)
    a, b = iv.runs(stance)
    lo, hi = a.copy(), b.copy()
    top = np.full(len(a), np.inf)
    todo = np.arange(len(a))  # contacts whose samples changed: the others' statistics stand
    for _ in range(3):  # the first estimate is widened by the late, lifting samples
        level, sigma = iv.clipped_mean_std(h, lo[todo], hi[todo], iterations=3)
        new_top = level + np.maximum(p.refine_sigma * np.nan_to_num(sigma), p.refine_floor_leglen)
        better = np.isfinite(new_top) & (new_top < top[todo])
        if not better.any():
            break
        todo = todo[better]
        top[todo] = new_top[better]
        with np.errstate(invalid="ignore"):
            below = np.zeros(n, bool)
            idx, gid = iv.members(lo[todo], hi[todo])
            below[idx] = h[idx] <= top[todo][gid]
        new_lo, new_hi = iv.first_last(below, lo[todo], hi[todo])
        moved = (new_lo != lo[todo]) | (new_hi != hi[todo])
        lo[todo], hi[todo] = new_lo, new_hi
        # a contact whose samples stay the same would measure the same top again: it is done
        todo = todo[moved]
        if not len(todo):
            break
    settled = (hi > lo) & np.isfinite(top)  # a foot that never settles stays as detected
    lo, hi = np.where(settled, lo, a), np.where(settled, hi, b)
    prev_end = np.concatenate([[0], b[:-1]])
    next_start = np.concatenate([a[1:], [n]])
    with np.errstate(invalid="ignore"):
        fast_ok = known & (s < s_exit)

    def grows(f, r):
        with np.errstate(invalid="ignore"):
            return fast_ok[f] & (h[f] <= top[r])

    rid = np.arange(len(a))
    moving = settled & (lo > prev_end)
    while moving.any():  # backwards, all contacts one frame per step
        r = rid[moving]
        ok = grows(lo[r] - 1, r)
        lo[r[ok]] -= 1
        moving[r[~ok]] = False
        moving &= lo > prev_end
    moving = settled & (hi < next_start)
    while moving.any():
        r = rid[moving]
        ok = grows(hi[r], r)
        hi[r[ok]] += 1
        moving[r[~ok]] = False
        moving &= hi < next_start
    lo = _impact(h, lo, np.maximum(prev_end, lo - 3), np.minimum(hi - 1, lo + 3), p,
                 measured)
    return iv.cover(lo, hi, n)


def _impact(h: np.ndarray, lo: np.ndarray, first: np.ndarray, last: np.ndarray,
            p: SupportParams, measured: np.ndarray | None) -> np.ndarray:
    """Touchdown at the impact: the frame near each contact's start where the foot's descent
    stops most sharply (largest upward second difference of its height).

    A paw keeps settling for a few millimetres after it lands (pads compress), so "reached its
    final level" is late; the end of the fall is not. Candidates are the frames within three of
    the current start whose height is under the exit threshold and whose four heights c-1 … c+2
    all measure the foot's extremity (``measured``: where its sample is missing the lowest
    point is another joint, and the height "falls" onto the extremity when it comes back); a
    kink under ``impact_min_leglen`` (noise) changes nothing.
    """
    n = len(h)
    out = lo.copy()
    if not len(lo):
        return out
    offsets = np.arange(-3, 4)
    cand = lo[:, None] + offsets[None, :]  # (R, 7)
    valid = (cand >= np.maximum(first, 1)[:, None]) & (cand <= np.minimum(last, n - 3)[:, None])
    c = np.clip(cand, 1, n - 3)
    before, here, next1, next2 = h[c - 1], h[c], h[c + 1], h[c + 2]
    with np.errstate(invalid="ignore"):
        fall = before - here
        kink = next1 - 2 * here + before
        # a fall that ends at c: the foot came down into c and stays down after it
        after_hi = np.maximum(next1, next2)
        after_lo = np.minimum(next1, next2)
        fall_pos = np.maximum(fall, 0)
        stays = (after_hi <= here + 0.25 * fall_pos) & (here - after_lo <= 0.5 * fall_pos)
        low = (here <= p.height_exit_leglen) & (fall > 0) & stays
    if measured is not None:
        valid &= measured[c - 1] & measured[c] & measured[c + 1] & measured[c + 2]
    score = np.where(valid & low & np.isfinite(kink), kink, -np.inf)
    best = np.argmax(score, axis=1)
    gain = score[np.arange(len(lo)), best]
    # The kink must stand out of the noise of a resting foot's height (its second differences
    # over all contacts), as well as exceed the floor.
    idx = iv.frames(lo, np.maximum(lo, last))
    idx = idx[(idx >= 1) & (idx <= n - 2)]
    rest = h[idx + 1] - 2 * h[idx] + h[idx - 1]
    rest = rest[np.isfinite(rest)]
    noise = 1.4826 * np.median(np.abs(rest - np.median(rest))) if len(rest) else 0.0
    strong = np.isfinite(gain) & (gain > max(p.impact_min_leglen, 4 * noise))
    out[strong] = cand[np.arange(len(lo)), best][strong]
    return out


def _bridge_unknown(stance: np.ndarray, known: np.ndarray, tip: np.ndarray, leg: float,
                    p: SupportParams, fps: float) -> np.ndarray:
    """A short unknown gap inside one support (the foot's extremity in the same place on both
    sides) does not split it: the support runs through, and the gap is still listed as unknown."""
    max_gap = max(2, int(round(p.bridge_unknown_s * fps)))
    gs, ge = iv.runs(~known)
    n = len(stance)
    inner = (gs > 0) & (ge < n) & (ge - gs <= max_gap)
    gs, ge = gs[inner], ge[inner]
    both = stance[gs - 1] & stance[ge]
    gs, ge = gs[both], ge[both]
    moved = np.linalg.norm(tip[ge] - tip[gs - 1], axis=-1) / leg
    still = moved <= p.bridge_max_move_leglen
    return stance | iv.cover(gs[still], ge[still], n)


def _fill_non_steps(stance: np.ndarray, known: np.ndarray, tip: np.ndarray, leg: float,
                    belt: np.ndarray, p: SupportParams, fps: float) -> np.ndarray:
    """Merge supports separated by a brief 'swing' that did not carry the foot anywhere."""
    a, b = iv.runs(stance)
    if len(a) < 3:
        return stance
    gap_start, gap_end = b[:-1], a[1:]
    gaps = gap_end - gap_start
    short = gaps < 0.5 * np.median(gaps)
    # where the foot was at the end of one contact and at the start of the next
    moved = tip[gap_end] - tip[gap_start - 1] - belt * (gaps / fps)[:, None]
    dist = np.linalg.norm(moved, axis=-1) / leg
    # A step carries the foot about a stride; the longer steps of this limb say how far that is
    # (robust to the fragments being judged), and a quarter of it is no step.
    finite = dist[np.isfinite(dist)]
    typical = np.percentile(finite, 75) if len(finite) else 0.0
    limit = max(p.min_step_leglen, 0.25 * typical)
    fill = short & np.isfinite(dist) & (dist < limit)
    return stance | iv.cover(gap_start[fill], gap_end[fill], len(stance))


# --------------------------------------------------------------------------- treadmill


def _body_axis(points: Points, limb_map: LimbMap, ground: PlaneGround) -> np.ndarray:
    """Unit forward vector (hind girdle to fore girdle), in the ground's horizontal plane."""
    fore = [points.index[limb_map.limbs[k].chain[0]] for k in ("LF", "RF")]
    hind = [points.index[limb_map.limbs[k].chain[0]] for k in ("LH", "RH")]
    step = max(1, points.n_frames // 2000)  # a median direction needs no more frames
    sample = points.positions[::step]
    d = np.nanmean(sample[:, fore], axis=1) - np.nanmean(sample[:, hind], 1)
    d = d[np.isfinite(d).all(axis=1)]
    if not len(d):
        return np.zeros(points.dims)
    v = np.median(d, axis=0)
    v = v - (v @ ground.up) * ground.up
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def girdle_centre(points: Points, limb_map: LimbMap) -> np.ndarray:
    """Mean of the four leg roots per frame (NaN where none is known)."""
    pos = points.positions
    roots = [points.index[limb_map.limbs[k].chain[0]] for k in LIMBS]
    return gather_feet(pos, [], roots).centre().T


def _belt_velocity(points, limb_map, ground, low_raw, low_vel, leg, params, centre):
    """Velocity to subtract from foot velocities: the belt's, or zero over ground; ``low_raw``:
    each foot's lowest point along the up axis."""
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
    if np.isfinite(centre.sum()):
        known = np.array([0, len(centre) - 1])
    else:
        known = np.flatnonzero(np.isfinite(centre).all(axis=1))
    travel = 0.0
    if len(known) > 1:
        travel = float(np.linalg.norm(ground.along(centre[known[-1]] - centre[known[0]])))
    if travel > 0.5 * mean_leg or not np.any(forward):
        return np.zeros(dims), {"mode": "ground", "travel": travel}
    # Stance feet move backwards at the belt speed: the median forward velocity of low feet.
    samples = []
    for k in LIMBS:
        v = dot(low_vel[k], forward)
        h = low_raw[k]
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
    return v_belt * forward, {"mode": "detected", "belt_speed": abs(v_belt), "travel": travel}


def _body_speed(points, centre, ground, belt, params) -> np.ndarray:
    """Speed of the girdles' centre over the ground (relative to the belt), smoothed over about a
    stride, in the data's units per second; NaN where it cannot be measured."""
    v = _velocity_rows(centre.T, points.fps, params.smooth_s)  # (dims, F) rows
    v -= belt[:, None]
    along = ground.horizontal @ v  # (dims - 1, F)
    speed = np.abs(along[0]) if points.dims == 2 else norm(along)
    window = max(1, int(round(params.body_speed_window_s * points.fps)))
    if window > 1 and np.isfinite(speed).any():
        from scipy.ndimage import uniform_filter1d

        if not np.isfinite(speed.sum()):  # (a NaN-propagating sum)
            speed = np.where(np.isfinite(speed), speed, np.nanmedian(speed))
        speed = uniform_filter1d(speed, window, mode="nearest")
    return speed


# --------------------------------------------------------------------------- posture


def _mark_locomotion(limbs, runs, points, foot_idx, belt, params) -> dict:
    """Stance phases of sustained locomotion: runs of regular steps that really move the foot.

    A stance belongs to locomotion when the foot then steps (moves at least
    ``locomotion_min_step_leglen`` to its next footprint, relative to the belt), the contact is
    no longer than twice the median contact of its run and takes at most ``locomotion_max_duty``
    of its stride (standing, sitting and lying fail these), in a run of at least
    ``locomotion_min_steps`` such stances. Returns them per limb as arrays (starts, ends).
    """
    fps = points.fps
    none = (np.zeros(0, np.int64), np.zeros(0, np.int64))
    out = {}
    for k, ls in limbs.items():
        a, b = runs[k]
        n = len(a)
        out[k] = none
        if n < params.locomotion_min_steps:
            ls.locomotion_stance = []
            continue
        dur = (b - a).astype(float)
        prints = points.positions[(a + b) // 2, foot_idx[k][-1]]  # mid-contact footprints
        moved = prints[1:] - prints[:-1] - belt * ((a[1:] - a[:-1]) / fps)[:, None]
        stepped = np.linalg.norm(moved, axis=-1) >= params.locomotion_min_step_leglen * ls.leg_length
        duty_ok = dur[:-1] <= params.locomotion_max_duty * (a[1:] - a[:-1])
        # The last contact closes the run of the step before it.
        stepped = np.append(stepped, stepped[-1])
        duty_ok = np.append(duty_ok, dur[-1] <= 2 * np.median(dur))
        candidate = stepped & duty_ok
        s0, e0 = iv.runs(candidate)
        if not len(s0):
            ls.locomotion_stance = []
            continue
        run_median, _ = iv.median_mad(dur, s0, e0)
        which = np.searchsorted(s0, np.arange(n), side="right") - 1
        regular = candidate & (dur <= 2 * run_median[np.maximum(which, 0)])
        s1, e1 = iv.runs(regular)
        long = e1 - s1 >= params.locomotion_min_steps
        member = iv.cover(s1[long], e1[long], n)
        out[k] = a[member], b[member]
        ls.locomotion_stance = iv.as_list(*out[k])
    return out


def _posture(limbs, locomotion, roles, fp, feet, ground, params, limb_map):
    """The pattern from the foot joints' heights on locomotion stance frames; ``fp``: every
    limb's foot points (`FootPoints`), ``feet``: the rows of each limb in it."""
    feet_h = fp.along(ground.normal)  # (M, F) heights above the plane, before the levels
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
            frames = iv.frames(*locomotion[k])
            frames_total += len(frames)
            # heights of every foot point (wrist, phalanx, extremity) on locomotion frames
            hs_all = (np.take(feet_h[feet[k]], frames, axis=1) - ground.levels[k]) / ls.leg_length
            column = {i: c for c, i in enumerate(x for x in (r.wrist, r.phalanx, r.extremity)
                                                 if x is not None)}
            for role in ("wrist", "phalanx"):
                idx = getattr(r, role)
                if idx is None:
                    continue
                hs = hs_all[column[idx]]
                hs = hs[np.isfinite(hs)]
                if len(hs):
                    frac = float(np.mean(hs < h_thr))
                    ls.contact_fraction[chain[idx]] = frac
                    down[role].append(frac)
            he = hs_all[column[r.extremity]]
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
