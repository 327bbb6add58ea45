"""The body's motion as detection needs it: the girdle centre, the body axis and speed, the
treadmill belt (or an in-place loop), and the stretches of sustained locomotion."""

from __future__ import annotations

import numpy as np

from ..core import intervals as iv
from ..core.limbs import LIMBS, LimbMap
from ..core.points import Points
from .foot_points import gather as gather_feet
from .foot_points import norm
from .ground import PlaneGround, dot
from .params import DetectionError
from .velocity import velocity_rows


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


def belt_velocity(points, limb_map, ground, low_raw, low_vel, leg, params, centre):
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
    # In place: the girdles do not travel while the feet cycle -- judged on the whole path
    # (how far they ever got from where they started), not on its two ends: a dog that runs a
    # loop and comes back is not on a treadmill.
    path = _path(centre, ground)
    travel = path["net"]
    if path["extent"] > 0.5 * mean_leg or not np.any(forward):
        return np.zeros(dims), {"mode": "ground", "travel": travel, **path,
                                "explanation": _words("ground", path, mean_leg)}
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
        return np.zeros(dims), {"mode": "ground", "travel": travel, **path,
                                "explanation": _words("ground", path, mean_leg)}
    v_belt = float(np.median(np.concatenate(samples)))
    if abs(v_belt) < 0.3 * mean_leg:
        return np.zeros(dims), {"mode": "in_place_still", "travel": travel, **path,
                                "explanation": _words("in_place_still", path, mean_leg)}
    return v_belt * forward, {"mode": "detected", "belt_speed": abs(v_belt), "travel": travel,
                              **path, "explanation": _words("detected", path, mean_leg, v_belt)}


def _path(centre: np.ndarray, ground: PlaneGround) -> dict:
    """The girdle centre's path over the ground: its net displacement (first to last known
    sample), the farthest it got from its start (extent) and its length (on samples 0.1 s
    apart or coarser, so that jitter does not add up)."""
    known = np.flatnonzero(np.isfinite(centre).all(axis=1))
    if len(known) < 2:
        return {"net": 0.0, "extent": 0.0, "path_length": 0.0}
    g = ground.along(centre[known] - centre[known[0]])
    g = g.reshape(len(known), -1)
    dist = np.linalg.norm(g, axis=1)
    step = max(1, len(g) // 2000)
    length = float(np.linalg.norm(np.diff(g[::step], axis=0), axis=1).sum())
    return {"net": float(dist[-1]), "extent": float(dist.max()), "path_length": length}


def _words(mode, path, leg, belt=None) -> str:
    e, n, p = path["extent"] / leg, path["net"] / leg, path["path_length"] / leg
    if mode == "ground":
        return (f"moving over the ground: the girdles got {e:.1f} leg lengths from their start "
                f"(path {p:.1f}, ending {n:.1f} from it)")
    where = f"the girdles stayed within {e:.2f} leg lengths of their start over the whole clip"
    if mode == "in_place_still":
        return where + " and the stance feet do not slide back: stepping on the spot"
    return where + f" while the stance feet slide back at {abs(belt) / leg:.2f} leg lengths/s: a treadmill"


def body_speed(points, centre, ground, belt, params) -> np.ndarray:
    """Speed of the girdles' centre over the ground (relative to the belt), smoothed over about a
    stride, in the data's units per second; NaN where it cannot be measured."""
    v = velocity_rows(centre.T, points.fps, params.smooth_s)  # (dims, F) rows
    v -= belt[:, None]
    along = ground.horizontal @ v  # (dims - 1, F)
    speed = np.abs(along[0]) if points.dims == 2 else norm(along)
    window = max(1, int(round(params.body_speed_window_s * points.fps)))
    if window > 1 and np.isfinite(speed).any():
        if not np.isfinite(speed.sum()):  # (a NaN-propagating sum)
            speed = np.where(np.isfinite(speed), speed, np.nanmedian(speed))
        speed = moving_mean(speed, window)
    return speed


def moving_mean(x: np.ndarray, window: int) -> np.ndarray:
    """The mean of ``x`` over ``window`` samples around each one, the ends held: the numbers of
    ``scipy.ndimage.uniform_filter1d(x, window, mode="nearest")`` (window // 2 samples before,
    the rest after), by a running sum — without importing scipy.ndimage (~0.7 s of CPU)."""
    left, right = window // 2, (window - 1) // 2
    padded = np.concatenate([np.full(left, x[0]), x, np.full(right, x[-1])])
    run = np.concatenate([[0.0], np.cumsum(padded)])
    return (run[window:] - run[:-window]) / window


def mark_locomotion(limbs, runs, points, foot_idx, belt, params) -> dict:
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
